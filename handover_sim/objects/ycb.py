"""Real YCB scans for catalogue objects, where a user has the YCB object set.

With a YCB root (``--ycb-root DIR`` or the environment variable ``HANDOVER_SIM_YCB_ROOT``)
every object whose ``source = "YCB"`` takes its geometry from the scan
``DIR/<source_ref>/google_16k/textured.obj`` (else ``poisson/textured.obj``; the first
that bounds a volume wins), where ``source_ref`` is the YCB folder name, e.g.
``025_mug``. Nothing is downloaded and the project ships no mesh data: a missing model is
a ``ConfigError`` naming the paths looked for.

What the scan replaces: the parts (the scan's convex collision pieces, ``objects/mesh.py``),
the bounding box, and along the closing axis the grasp width and the TCP (midway between
the scan's surfaces on the line through the catalogue's TCP: the pads close on the real
surface). What the catalogue keeps: the mass, friction and contact, the grasp band,
approach and yaw, and the receiver's region (height band and sides; its part names map to
the scan's pieces, each piece taking the name of the catalogue part nearest to it, and a
name no piece took is dropped). Mass properties come from the scan; a scan that bounds no
volume (no watertight model in either layout) keeps the catalogue model's centre of mass
and inertia, and its concavity (hull or decomposition) is judged with the catalogue
model's volume in place of the scan's.

Placing the scan in the object frame: the YCB files have their own axes, so the scan is
turned by the one of the 24 axis-aligned rotations whose surface lies closest to the
catalogue model (mean distance between surface samples, both ways), centred on the
catalogue model in x and y, lowest point at z = 0. A scan whose size differs from the
catalogue's by more than ``SIZE_TOLERANCE`` is refused as not the same object.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from handover_sim import paths
from handover_sim.config import read_toml
from handover_sim.errors import ConfigError
from handover_sim.objects import catalog as catalogue
from handover_sim.objects import geometry
from handover_sim.objects import mesh as mesh_files
from handover_sim.objects.parts import mesh_asset_parts
from handover_sim.objects.spec import GraspSpec, ObjectSpec
from handover_sim.objects.ycb_root import current_root

#: Model files inside ``<root>/<id>_<name>/``, in order of preference.
LAYOUTS: tuple[str, ...] = ("google_16k/textured.obj", "poisson/textured.obj")
#: A scan's extent may differ from the catalogue's by this share, or by 10 mm if more:
#: the catalogue's sizes are YCB's own, so a larger gap means another object or a unit error.
SIZE_TOLERANCE = 0.25
_SIZE_TOLERANCE_M = 0.010
#: A stretch of the scan this close to the catalogue's TCP on the closing line is the one
#: the pads hold (scan and catalogue model differ by mm); farther, the TCP is in a cavity.
_GRASP_SNAP_M = 0.003
#: Surface samples per mesh for placing the scan (seeded: the placement is repeatable).
_ALIGN_SAMPLES = 2000


def _rotations() -> tuple[np.ndarray, ...]:
    """The 24 proper rotations that map axes onto axes (identity first)."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            matrix = np.zeros((3, 3))
            matrix[range(3), perm] = signs
            if np.linalg.det(matrix) > 0:
                out.append(matrix)
    return tuple(out)


_ROTATIONS = _rotations()


# --------------------------------------------------------------------------- the scans


def scan_paths(root: Path, source_ref: str, name: str | None = None) -> list[Path]:
    """The scan files present for ``source_ref`` under ``root``, in order of preference;
    a ``ConfigError`` naming the expected paths (and object ``name``) if there is none."""
    expected = [Path(root) / source_ref / layout for layout in LAYOUTS]
    found = [p for p in expected if p.is_file()]
    if not found:
        raise ConfigError(
            f"no YCB model for {source_ref!r}: expected {' or '.join(str(p) for p in expected)}",
            file=root, entry=name, field="--ycb-root",
        )
    return found


# --------------------------------------------------------------------------- lookups


def get_object(name_or_path: str | Path, *, catalog: str | Path | None = None,
               ycb_root: str | Path | None = None) -> ObjectSpec:
    """``catalog.get_object``, with the real scan for a YCB object when a YCB root is in
    force (``ycb_root``, else ``YCB_ROOT_ENV``)."""
    return with_scan(catalogue.get_object(name_or_path, catalog=catalog), ycb_root)


def load_catalog(path: str | Path | None = None, *, ycb_root: str | Path | None = None) -> dict[str, ObjectSpec]:
    """``catalog.load_catalog``, YCB objects with their real scans when a root is in force."""
    root = Path(ycb_root) if ycb_root is not None else current_root()
    return {name: with_scan(obj, root) for name, obj in catalogue.load_catalog(path).items()}


def with_scan(obj: ObjectSpec, root: str | Path | None = None) -> ObjectSpec:
    """``obj`` with the geometry of its YCB scan under ``root`` (default: the root in
    force); ``obj`` itself if it is not from YCB or no root is in force."""
    root = Path(root).expanduser().resolve() if root is not None else current_root()
    if root is None or obj.source != "YCB":
        return obj
    candidates = scan_paths(root, obj.source_ref, obj.name)
    return _scanned(obj, tuple((str(p), p.stat().st_mtime_ns) for p in candidates))


@lru_cache(maxsize=64)
def _scanned(obj: ObjectSpec, candidates: tuple[tuple[str, int], ...]) -> ObjectSpec:
    """``obj`` on the first scan of ``candidates`` (path, mtime) that bounds a volume, else
    the first; cached by the files' modification times."""
    meshes = [(Path(p), mesh_files.load_mesh(Path(p))) for p, _ in candidates]
    file, scan = next(((p, m) for p, m in meshes if mesh_files.bounds_volume(m)), meshes[0])
    try:
        return _build(obj, file, scan)
    except ConfigError as err:
        detail = getattr(err, "detail", err.message)
        raise ConfigError(f"YCB scan {file}: {detail}", file=obj.file, entry=obj.name, field=err.field) from None


def _build(obj: ObjectSpec, file: Path, scan: trimesh.Trimesh) -> ObjectSpec:
    rotation, shift = align(scan, obj)
    solid = mesh_files.bounds_volume(scan)
    collision = None if solid else _collision_of_open_scan(scan, obj)

    def resolve(shift: np.ndarray) -> mesh_files.MeshAsset:
        if solid:
            return mesh_files.mesh_asset(scan, file, collision=collision)
        props = geometry.mass_properties(obj)  # an open scan keeps the catalogue model's COM and inertia
        com = rotation.T @ (np.asarray(props.com_m) - shift)
        inertia = rotation.T @ np.asarray(props.inertia_kg_m2) @ rotation
        return mesh_files.mesh_asset(scan, file, collision=collision, com_m=tuple(com),
                                     inertia_kg_m2=tuple(inertia[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]))

    asset = resolve(shift)
    # stand the collision pieces on z = 0 (CoACD's remeshing may move the surface a little)
    low = min(float((piece @ rotation.T)[:, 2].min()) for piece in asset.pieces)
    if low + shift[2] != 0.0:
        shift = np.array([shift[0], shift[1], -low])
        asset = asset if solid else resolve(shift)  # the decomposition comes from the cache
    quat = tuple(float(q) for q in trimesh.transformations.quaternion_from_matrix(_homogeneous(rotation)))
    groups = _nearest_groups(obj, asset, rotation, shift)
    parts = mesh_asset_parts(asset, name="scan", mass_fraction=1.0, pos_m=tuple(float(v) for v in shift),
                                     quat=quat, groups=groups)
    lo = np.min([p.aabb_m()[0] for p in parts], axis=0)
    hi = np.max([p.aabb_m()[1] for p in parts], axis=0)
    size = hi - lo
    catalogue_size = np.asarray(obj.size_m)
    if np.any(np.abs(size - catalogue_size) > np.maximum(SIZE_TOLERANCE * catalogue_size, _SIZE_TOLERANCE_M)):
        raise ConfigError(f"measures {_mm(size)} mm (placed in the object frame), the catalogue says "
                          f"{_mm(catalogue_size)} mm: not the same object, or not in metres?", field="size_m")
    band = obj.human_grasp
    scanned = replace(obj, parts=tuple(parts), size_m=tuple(float(v) for v in size),
                      human_grasp=replace(band, parts=tuple(g for g in band.parts if g in set(groups))))
    return replace(scanned, grasp=_grasp_on_scan(scanned, obj))


def _collision_of_open_scan(scan: trimesh.Trimesh, obj: ObjectSpec) -> str:
    """An open scan has no volume: its concavity is estimated with the catalogue model's
    volume (sum of the parts) against the scan's hull, the threshold as for a closed mesh."""
    volume = sum(m.volume for m in geometry.part_meshes(obj))
    concavity = 1.0 - volume / scan.convex_hull.volume
    return "decompose" if concavity > mesh_files.CONCAVITY_THRESHOLD else "hull"


def align(scan: trimesh.Trimesh, obj: ObjectSpec) -> tuple[np.ndarray, np.ndarray]:
    """(rotation, shift) placing the scan in ``obj``'s frame: x = rotation @ v + shift."""
    lo, hi = obj.aabb_m()
    centre = (lo + hi) / 2
    reference = trimesh.sample.sample_surface(geometry.visual_mesh(obj), _ALIGN_SAMPLES, seed=0)[0]
    samples = trimesh.sample.sample_surface(scan, _ALIGN_SAMPLES, seed=0)[0]
    reference_tree = cKDTree(reference)
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for rotation in _ROTATIONS:
        turned = scan.vertices @ rotation.T
        vlo, vhi = turned.min(axis=0), turned.max(axis=0)
        shift = np.array([centre[0] - (vlo[0] + vhi[0]) / 2, centre[1] - (vlo[1] + vhi[1]) / 2, -vlo[2]])
        placed = samples @ rotation.T + shift
        score = reference_tree.query(placed)[0].mean() + cKDTree(placed).query(reference)[0].mean()
        if best is None or score < best[0] - 1e-9:
            best = (float(score), rotation, shift)
    return best[1], best[2]


def _nearest_groups(obj: ObjectSpec, asset: mesh_files.MeshAsset, rotation: np.ndarray,
                    shift: np.ndarray) -> tuple[str, ...]:
    """For each collision piece, the group of the catalogue part nearest its centroid
    (largest signed distance to the part's face planes: < 0 inside)."""
    hulls = [(part.group, mesh.convex_hull) for part, mesh in zip(obj.parts, geometry.part_meshes(obj))]
    planes = [(g, h.face_normals, np.einsum("ij,ij->i", h.face_normals, h.triangles[:, 0])) for g, h in hulls]
    groups = []
    for piece in asset.pieces:
        centroid = rotation @ trimesh.convex.convex_hull(piece).center_mass + shift
        distances = [float(np.max(normals @ centroid - offsets)) for _, normals, offsets in planes]
        groups.append(planes[int(np.argmin(distances))][0])
    return tuple(groups)


def _grasp_on_scan(scanned: ObjectSpec, obj: ObjectSpec) -> GraspSpec:
    """The catalogue grasp, its width and TCP along the closing axis x from the scan, on the
    line through the catalogue's TCP: the stretch of solid that holds the TCP (a wall, a
    handle), or lies within ``_GRASP_SNAP_M`` of it (the scan's surface is not the
    catalogue's); else the TCP is in a cavity and the pads close on the outermost surfaces."""
    tcp = np.asarray(obj.grasp.tcp_in_object_m)
    intervals = geometry.line_intervals_m(scanned, tcp, np.array([1.0, 0.0, 0.0]))
    if not intervals:
        raise ConfigError(f"the closing line through the TCP {tcp.tolist()} misses the scan", field="grasp.tcp_in_object_m")
    gaps = [max(lo, -hi, 0.0) for lo, hi in intervals]  # distance from the TCP (t = 0) to each stretch
    nearest = int(np.argmin(gaps))
    if gaps[nearest] <= _GRASP_SNAP_M:
        t_lo, t_hi = intervals[nearest]
    else:
        t_lo, t_hi = intervals[0][0], intervals[-1][1]
    width = t_hi - t_lo
    opening = float(read_toml(paths.object_catalog())["defaults"]["max_grasp_width_m"])
    if width >= opening:
        raise ConfigError(f"{width:.4f} m across at the grasp, wider than the hand's opening {opening} m",
                          field="grasp.width_m")
    return replace(obj.grasp, width_m=float(width),
                   tcp_in_object_m=(float(tcp[0] + (t_lo + t_hi) / 2), float(tcp[1]), float(tcp[2])))


def _homogeneous(rotation: np.ndarray) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    return matrix


def _mm(values: np.ndarray) -> str:
    return " × ".join(f"{v * 1e3:.0f}" for v in values)
