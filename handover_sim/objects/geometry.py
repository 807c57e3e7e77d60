"""Part meshes and mass properties of catalogue objects, generated with trimesh.

Each convex part becomes a watertight trimesh mesh in the object frame. Its mass is the
catalogue mass times its mass fraction; trimesh computes its centre of mass and inertia
at the density that gives that mass, and the parts are combined with the parallel-axis
theorem. Cylinders and capsules are faceted (``ObjectSpec.mesh_sections`` facets), so
their inertia is that of the inscribed prism: 64 facets give 0.2 % less than the exact
solid.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh

from handover_sim import paths
from handover_sim.objects.spec import ObjectSpec, PartSpec

#: Icosphere subdivisions of an ellipsoid mesh (642 vertices).
_ELLIPSOID_SUBDIVISIONS = 3


@dataclass(frozen=True, kw_only=True)
class MassProperties:
    """Mass properties of a whole object, object frame."""

    #: Total mass (kg): the catalogue mass.
    mass_kg: float
    #: Centre of mass (m).
    com_m: tuple[float, float, float]
    #: Inertia tensor about the centre of mass, object axes (kg m²), row-major 3×3.
    inertia_kg_m2: tuple[tuple[float, float, float], ...]
    #: Mass of each part (kg), in ``ObjectSpec.parts`` order.
    part_masses_kg: tuple[float, ...]

    @property
    def com(self) -> np.ndarray:
        """Centre of mass as an array (m)."""
        return np.array(self.com_m)

    @property
    def inertia(self) -> np.ndarray:
        """3×3 inertia tensor about the centre of mass, object axes (kg m²)."""
        return np.array(self.inertia_kg_m2)

    @property
    def principal_moments_kg_m2(self) -> np.ndarray:
        """Eigenvalues of the inertia tensor, ascending (kg m²)."""
        return np.linalg.eigvalsh(np.array(self.inertia_kg_m2))


def part_mesh(part: PartSpec, sections: int = 64) -> trimesh.Trimesh:
    """Watertight mesh of one part, in the object frame."""
    transform = np.eye(4)
    transform[:3, :3] = part.rotation
    transform[:3, 3] = part.pos_m
    if part.type == "box":
        mesh = trimesh.creation.box(extents=part.size_m)
    elif part.type in ("cylinder", "capsule"):
        # built at unit radius, then scaled: trimesh merges the near-pole vertices of a
        # millimetre-sized capsule at creation, which leaves holes
        if part.type == "cylinder":
            mesh = trimesh.creation.cylinder(radius=1.0, height=part.length_m / part.radius_m, sections=sections)
        else:
            mesh = trimesh.creation.capsule(height=part.length_m / part.radius_m, radius=1.0, count=[sections, sections])
        mesh.apply_scale(part.radius_m)
    elif part.type == "ellipsoid":
        mesh = trimesh.creation.icosphere(subdivisions=_ELLIPSOID_SUBDIVISIONS)
        mesh.apply_scale(part.radii_m)
    else:
        mesh = trimesh.convex.convex_hull(np.asarray(part.vertices_m))
    mesh.apply_transform(transform)
    return mesh


def part_meshes(obj: ObjectSpec) -> list[trimesh.Trimesh]:
    """One watertight mesh per part of ``obj``, object frame."""
    return [part_mesh(p, obj.mesh_sections) for p in obj.parts]


def visual_mesh(obj: ObjectSpec) -> trimesh.Trimesh:
    """All parts in one mesh for the viewer (overlapping shells, not a boolean union);
    the pieces cut from a mesh file are drawn as that mesh, once."""
    meshes, drawn = [], set()
    for part, mesh in zip(obj.parts, part_meshes(obj)):
        if part.source is None:
            meshes.append(mesh)
        elif _source_key(part) not in drawn:
            drawn.add(_source_key(part))
            meshes.append(part.source.mesh().apply_transform(_part_transform(part)))
    return trimesh.util.concatenate(meshes)


def _source_key(part: PartSpec) -> tuple:
    """Pieces of one placed mesh file share this key."""
    return (part.source, part.pos_m, part.quat)


def _part_transform(part: PartSpec) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, :3] = part.rotation
    transform[:3, 3] = part.pos_m
    return transform


@lru_cache(maxsize=128)
def mass_properties(obj: ObjectSpec) -> MassProperties:
    """Catalogue mass split by the parts' fractions; COM and inertia from trimesh.

    The pieces cut from one mesh file count as one body: their summed mass with the COM
    and inertia of the mesh itself (``MeshAsset``), not of the pieces' hulls."""
    part_masses = [obj.mass_kg * part.mass_fraction for part in obj.parts]
    masses, coms, inertias = [], [], []
    sources: dict[tuple, float] = {}
    for part, mass in zip(obj.parts, part_masses):
        if part.source is not None:
            sources[_source_key(part)] = sources.get(_source_key(part), 0.0) + mass
    for part, mass, mesh in zip(obj.parts, part_masses, part_meshes(obj)):
        if part.source is not None:
            if _source_key(part) in sources:  # the first piece stands for the whole mesh
                mass = sources.pop(_source_key(part))
                rot = part.rotation
                masses.append(mass)
                coms.append(rot @ np.asarray(part.source.com_m) + np.asarray(part.pos_m))
                inertias.append(rot @ part.source.inertia_kg_m2(mass) @ rot.T)
            continue
        mesh.density = mass / mesh.volume
        masses.append(mass)
        coms.append(np.asarray(mesh.center_mass))
        inertias.append(np.asarray(mesh.moment_inertia))  # about the part's COM, object axes
    masses_arr = np.array(masses)
    total = float(masses_arr.sum())
    com = (masses_arr[:, None] * np.array(coms)).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for mass, c, part_inertia in zip(masses, coms, inertias):
        d = c - com
        inertia += part_inertia + mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    inertia = (inertia + inertia.T) / 2
    return MassProperties(
        mass_kg=total,
        com_m=tuple(float(v) for v in com),
        inertia_kg_m2=tuple(tuple(float(v) for v in row) for row in inertia),
        part_masses_kg=tuple(part_masses),
    )


def human_grasp_box(obj: ObjectSpec) -> tuple[np.ndarray, np.ndarray]:
    """(centre, half-extents) of the receiver's region, object frame (m).

    The axis-aligned box around the ``human_grasp.parts`` (all parts if none named)
    clipped to the band ``z_min_m … z_max_m``: where the simulated hand should aim.
    """
    centre, half = _human_grasp_box(obj)
    return np.array(centre), np.array(half)


@lru_cache(maxsize=64)
def _human_grasp_box(obj: ObjectSpec) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """`human_grasp_box` once per object (it meshes every part)."""
    band = obj.human_grasp
    chosen = [
        mesh
        for part, mesh in zip(obj.parts, part_meshes(obj))
        if not band.parts or part.group in band.parts
    ]
    points = [_clip_to_band(mesh, band.z_min_m, band.z_max_m) for mesh in chosen]
    points = [p for p in points if len(p)]
    if not points:
        raise ValueError(f"{obj.name}: no part of the human grasp region lies in z {band.z_min_m}…{band.z_max_m}")
    allpts = np.vstack(points)
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    return tuple(((lo + hi) / 2).tolist()), tuple(((hi - lo) / 2).tolist())


def _clip_to_band(mesh: trimesh.Trimesh, z_lo: float, z_hi: float) -> np.ndarray:
    """Vertices of a convex mesh cut to ``z_lo ≤ z ≤ z_hi``: the vertices inside plus the
    points where edges cross the two planes (their bounds are the clipped part's bounds)."""
    vertices = mesh.vertices
    inside = vertices[(vertices[:, 2] >= z_lo) & (vertices[:, 2] <= z_hi)]
    a, b = vertices[mesh.edges_unique[:, 0]], vertices[mesh.edges_unique[:, 1]]
    cuts = [inside]
    for z in (z_lo, z_hi):
        crossing = (a[:, 2] - z) * (b[:, 2] - z) < 0
        t = (z - a[crossing, 2]) / (b[crossing, 2] - a[crossing, 2])
        cuts.append(a[crossing] + t[:, None] * (b[crossing] - a[crossing]))
    return np.vstack(cuts)


def chord_m(obj: ObjectSpec, point: np.ndarray, axis: np.ndarray) -> tuple[float, float]:
    """Extent (t_lo, t_hi) of the solid along ``point + t·axis`` through ``point``.

    Uses the parts' convex hulls: the union of the intervals each part cuts from the line,
    joined where they touch or overlap, and returns the interval holding ``point``
    (t_lo ≤ 0 ≤ t_hi). Raises ``ValueError`` if ``point`` is not inside the object.
    """
    point = np.asarray(point, dtype=float)
    for lo, hi in line_intervals_m(obj, point, axis):
        if lo <= 1e-9 and hi >= -1e-9:
            return lo, hi
    raise ValueError(f"{obj.name}: point {point.tolist()} is not inside the object")


def line_intervals_m(obj: ObjectSpec, point: np.ndarray, axis: np.ndarray) -> list[tuple[float, float]]:
    """Where the line ``point + t·axis`` runs inside the parts' convex hulls: the
    intervals of t (m along the unit axis), sorted, joined where they touch or overlap."""
    point = np.asarray(point, dtype=float)
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    intervals = []
    for part in obj.parts:
        if not _line_meets_box(point, axis, *part.aabb_m()):
            continue  # its interval would be empty: skip building its mesh
        mesh = part_mesh(part, obj.mesh_sections)
        hull = mesh.convex_hull  # parts are convex: the hull's face planes bound the part
        offsets = np.einsum("ij,ij->i", hull.face_normals, hull.triangles[:, 0])
        lo, hi = -np.inf, np.inf
        for n, d in zip(hull.face_normals, offsets):
            rate = float(n @ axis)
            gap = float(d - n @ point)
            if abs(rate) < 1e-12:
                if gap < -1e-9:
                    lo, hi = 1.0, 0.0
                    break
                continue
            t = gap / rate
            if rate > 0:
                hi = min(hi, t)
            else:
                lo = max(lo, t)
        if lo <= hi:
            intervals.append((lo, hi))
    intervals.sort()
    merged: list[list[float]] = []
    for lo, hi in intervals:
        if merged and lo <= merged[-1][1] + 1e-6:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return [(lo, hi) for lo, hi in merged]


def _line_meets_box(point: np.ndarray, axis: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether the line ``point + t·axis`` passes through the box [lo, hi] (slab test)."""
    t_lo, t_hi = -np.inf, np.inf
    for k in range(3):
        if abs(axis[k]) < 1e-12:
            if not lo[k] - 1e-9 <= point[k] <= hi[k] + 1e-9:
                return False
            continue
        a, b = sorted(((lo[k] - point[k]) / axis[k], (hi[k] - point[k]) / axis[k]))
        t_lo, t_hi = max(t_lo, a), min(t_hi, b)
    return t_lo <= t_hi + 1e-9


def grasp_width_from_geometry_m(obj: ObjectSpec) -> float:
    """Distance between the object's surfaces along x through the TCP (m): what the pads span."""
    lo, hi = chord_m(obj, np.asarray(obj.grasp.tcp_in_object_m), np.array([1.0, 0.0, 0.0]))
    return hi - lo


def export_visual_mesh(obj: ObjectSpec, directory: Path | None = None) -> Path:
    """Write ``<directory>/<name>.stl`` (default ``.cache/objects``) and return its path."""
    directory = paths.CACHE / "objects" if directory is None else Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / f"{obj.name}.stl"
    visual_mesh(obj).export(target)
    return target
