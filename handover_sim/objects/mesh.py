"""Object parts from mesh files: loading, collision pieces, a disk cache, mass properties.

A catalogue part ``type = "mesh"`` with ``file = "cup.obj"`` (any format trimesh loads:
OBJ, STL, PLY, GLB/glTF, OFF) becomes a ``MeshAsset``: the mesh itself for the viewer,
convex collision pieces for MuJoCo, and its mass properties. The asset carries every
array the MJCF needs, so a resolved ``ObjectSpec`` can be shipped to a worker process
that has neither the mesh file nor the cache.

Collision geometry is the mesh's convex hull (``collision = "hull"``) or a convex
decomposition by CoACD (``"decompose"``). The default follows the concavity
``1 − V_mesh / V_hull``: above ``CONCAVITY_THRESHOLD`` the mesh is decomposed. A
decomposition is cached under ``paths.CACHE / "meshes"`` by a hash of the mesh file's
bytes, the scale, the CoACD parameters and the CoACD version, so a protocol decomposes
each mesh once per machine, whatever the number of trials and processes.

Mass properties come from the mesh (trimesh: centre of mass, inertia at unit density,
scaled to the part's mass). A mesh that does not bound a volume (not watertight) has no
such properties: it is refused unless the part gives ``com_m`` and ``inertia_kg_m2``.
This module knows nothing of the catalogue; ``catalog.py`` turns an asset into parts.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from handover_sim import paths
from handover_sim.errors import ConfigError

COLLISION_MODES: tuple[str, ...] = ("hull", "decompose")

#: Default collision geometry: decompose when more than 5 % of the convex hull's volume
#: lies outside the mesh (1 − V_mesh / V_hull > 0.05). Below that the hull adds at most
#: 5 % spurious volume and a hand or pad meets it within a few mm of the real surface.
#: Examples: a box 0, a can with a rim ≈ 0.01, a cup or a mug with a handle ≈ 0.3–0.65.
#: A mesh without a volume (not watertight) has no ratio and takes its hull unless the part
#: asks for ``collision = "decompose"``: CoACD must first remesh an open surface, which
#: takes minutes (a 12-triangle open box: 4 min on a busy 2-core machine).
CONCAVITY_THRESHOLD = 0.05

#: CoACD parameters (``coacd.run_coacd`` keywords). Threshold 0.05 is CoACD's default
#: concavity (share of the bounding-box diagonal); at most 32 pieces bounds the number of
#: collision geoms per part; preprocessing "auto" remeshes only a non-manifold input;
#: seed 0 makes a decomposition repeatable. The rest are CoACD's defaults.
COACD_PARAMS: dict[str, Any] = {
    "threshold": 0.05,
    "max_convex_hull": 32,
    "preprocess_mode": "auto",
    "preprocess_resolution": 50,
    "resolution": 2000,
    "mcts_nodes": 20,
    "mcts_iterations": 150,
    "mcts_max_depth": 3,
    "max_ch_vertex": 256,
    "seed": 0,
}

#: Pieces below this share of the hull volume are dropped: CoACD can return slivers, and
#: MuJoCo refuses a mesh geom with (near) zero volume.
_MIN_PIECE_FRACTION = 1e-4


def cache_dir() -> Path:
    """Where decompositions are cached (outside git, rebuilt on demand)."""
    return paths.CACHE / "meshes"


def _error(message: str, field: str) -> ConfigError:
    err = ConfigError(message, field=field)
    err.detail = message  # the catalogue re-locates errors by this (see catalog._relocate)
    return err


@dataclass(frozen=True, eq=False)
class MeshAsset:
    """A mesh file resolved for simulation, in its part frame (file units × scale, m).

    Equality and hash go by ``digest`` (the arrays are large); the arrays are read-only.
    """

    #: Hash of everything that defines the asset (file bytes, scale, collision, CoACD
    #: parameters and version, given mass properties).
    digest: str
    #: The mesh file (for messages; nothing reads it after loading).
    file: Path
    #: Visual mesh: vertices (n × 3, m) and triangles (k × 3).
    vertices: np.ndarray
    faces: np.ndarray
    #: Convex collision pieces: the vertices of each piece's hull (m).
    pieces: tuple[np.ndarray, ...]
    #: "hull" or "decompose".
    collision: str
    #: 1 − V_mesh / V_hull, or None for a mesh without a volume.
    concavity: float | None
    #: Centre of mass in the part frame (m).
    com_m: tuple[float, float, float]
    #: Inertia about the centre of mass, part axes: per kg of the part's mass (from the
    #: mesh) or in kg m² for the part's mass (given in the file), see ``inertia_given``.
    inertia: tuple[tuple[float, float, float], ...]
    inertia_given: bool

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MeshAsset) and other.digest == self.digest

    def __hash__(self) -> int:
        return hash(self.digest)

    def inertia_kg_m2(self, mass_kg: float) -> np.ndarray:
        """Inertia about the centre of mass, part axes, for a part of ``mass_kg`` (kg m²)."""
        inertia = np.array(self.inertia)
        return inertia if self.inertia_given else inertia * mass_kg

    def piece_volumes_m3(self) -> np.ndarray:
        """Volume of each collision piece's hull (m³)."""
        return np.array([trimesh.convex.convex_hull(p).volume for p in self.pieces])

    def mesh(self) -> trimesh.Trimesh:
        """The visual mesh in the part frame (a copy)."""
        return trimesh.Trimesh(vertices=self.vertices.copy(), faces=self.faces.copy(), process=False)


def load_mesh(file: Path, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> trimesh.Trimesh:
    """The geometry of a mesh file, scaled, duplicate vertices merged (texture seams
    split them), normals made consistent; raises ``ConfigError`` on field ``file``."""
    file = Path(file)
    suffix = file.suffix.lower().lstrip(".")
    if not file.is_file():
        raise _error(f"no such mesh file {file}", "file")
    if suffix not in trimesh.available_formats():
        raise _error(f"{file.name}: unknown mesh format; allowed: {', '.join(sorted(trimesh.available_formats()))}",
                     "file")
    try:
        # geometry only: textures are not simulated, and a YCB texture map is megabytes
        loaded = trimesh.load(file, force="mesh", skip_materials=True)
    except Exception as err:  # trimesh raises many types for a broken file
        raise _error(f"cannot read mesh {file}: {type(err).__name__}: {err}", "file") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise _error(f"mesh {file} holds no triangles", "file")
    _refuse_non_finite(file)
    mesh = trimesh.Trimesh(vertices=np.asarray(loaded.vertices, dtype=float), faces=np.asarray(loaded.faces))
    mesh.merge_vertices()
    mesh.apply_scale(np.asarray(scale, dtype=float))
    if mesh.is_watertight and mesh.is_winding_consistent:
        mesh.fix_normals()  # only turns an inside-out mesh outwards (no graph search needed)
    return mesh


def _refuse_non_finite(file: Path) -> None:
    """A vertex with a NaN or infinite coordinate is an error (trimesh's processing drops
    it silently, leaving a hole or a different shape)."""
    raw = trimesh.load(file, force="mesh", skip_materials=True, process=False)
    vertices = np.asarray(getattr(raw, "vertices", np.zeros((0, 3))), dtype=float)
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        raise _error(f"mesh {file} has {len(bad)} vertex(es) with a non-finite coordinate (NaN or inf), e.g. "
                     f"vertex {bad[0]} = {vertices[bad[0]].tolist()}; repair the mesh file", "file")


def bounds_volume(mesh: trimesh.Trimesh) -> bool:
    """Whether the mesh is a closed, consistently wound surface around a positive volume."""
    return bool(mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0)


def load_mesh_part(
    file: Path, *, scale: tuple[float, float, float] = (1.0, 1.0, 1.0), collision: str | None = None,
    com_m: tuple[float, float, float] | None = None, inertia_kg_m2: tuple[float, ...] | None = None,
) -> MeshAsset:
    """Load ``file`` and resolve it: collision pieces (cached), mass properties.

    ``inertia_kg_m2`` is (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) about ``com_m``, part axes, for
    the part's mass; give both or neither. Without them the mesh must bound a volume.
    """
    mesh = load_mesh(file, scale)
    return mesh_asset(mesh, Path(file), scale=scale, collision=collision, com_m=com_m, inertia_kg_m2=inertia_kg_m2)


def mesh_asset(
    mesh: trimesh.Trimesh, file: Path, *, scale: tuple[float, float, float] = (1.0, 1.0, 1.0),
    collision: str | None = None, com_m: tuple[float, float, float] | None = None,
    inertia_kg_m2: tuple[float, ...] | None = None,
) -> MeshAsset:
    """Resolve an already loaded (and scaled) mesh of ``file``; see ``load_mesh_part``."""
    if collision is not None and collision not in COLLISION_MODES:
        raise _error(f"must be one of {', '.join(COLLISION_MODES)}, got {collision!r}", "collision")
    if (com_m is None) != (inertia_kg_m2 is None):
        raise _error("give both com_m and inertia_kg_m2, or neither (then they come from the mesh)",
                     "com_m" if com_m is None else "inertia_kg_m2")
    solid = bounds_volume(mesh)
    if not solid and com_m is None:
        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        raise _error(
            f"mesh {file} does not bound a volume (not watertight: {open_edges} open edges, winding "
            f"{'consistent' if mesh.is_winding_consistent else 'inconsistent'}), so its mass properties are "
            "undefined; repair the mesh, or give com_m = [x, y, z] and inertia_kg_m2 = [Ixx, Iyy, Izz, Ixy, Ixz, "
            "Iyz] (about com_m, part axes, for the part's mass) in the part",
            "file",
        )
    points = np.asarray(mesh.vertices)
    if np.linalg.matrix_rank(points - points.mean(axis=0), tol=1e-9) < 3:
        raise _error(f"mesh {file} is flat: its convex hull has no volume, so it cannot collide", "file")
    hull = mesh.convex_hull
    concavity = float(1.0 - mesh.volume / hull.volume) if solid else None
    mode = collision or ("decompose" if concavity is not None and concavity > CONCAVITY_THRESHOLD else "hull")
    data = Path(file).read_bytes()
    key = _cache_key(data, scale)
    if mode == "hull":
        pieces = (np.asarray(hull.vertices, dtype=float),)
    else:
        pieces = cached_decomposition(mesh, key)
    pieces = _drop_slivers(pieces, hull.volume)
    if com_m is None:
        com = tuple(float(v) for v in mesh.center_mass)
        inertia = np.asarray(mesh.moment_inertia) / mesh.volume  # trimesh: density 1 → per kg
        given = False
    else:
        com = tuple(float(v) for v in com_m)
        inertia = _full_inertia(inertia_kg_m2)
        given = True
    digest = hashlib.sha256(
        json.dumps([key, mode, com if given else None, inertia.tolist() if given else None]).encode()
    ).hexdigest()
    return MeshAsset(
        digest=digest, file=Path(file), vertices=_frozen(mesh.vertices, float), faces=_frozen(mesh.faces, np.int32),
        pieces=tuple(_frozen(p, float) for p in pieces), collision=mode, concavity=concavity, com_m=com,
        inertia=tuple(tuple(float(v) for v in row) for row in inertia), inertia_given=given,
    )


def decompose(mesh: trimesh.Trimesh) -> list[np.ndarray]:
    """Convex pieces of ``mesh`` by CoACD (``COACD_PARAMS``): each piece's hull vertices."""
    try:
        import coacd
    except ImportError:
        raise _error("convex decomposition needs the coacd package (pip install coacd), or use "
                     "collision = \"hull\"", "collision") from None
    coacd.set_log_level("error")
    result = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)), **COACD_PARAMS)
    return [np.asarray(trimesh.convex.convex_hull(v).vertices, dtype=float) for v, _ in result]


def cached_decomposition(mesh: trimesh.Trimesh, key: str) -> tuple[np.ndarray, ...]:
    """``decompose(mesh)``, read from the cache if this key was decomposed before.

    The file is written to a temporary name and renamed, so parallel workers never read
    half a file; an unreadable cache file is recomputed.
    """
    target = cache_dir() / f"{key}.npz"
    if target.is_file():
        try:
            with np.load(target) as stored:
                return tuple(np.split(stored["vertices"], np.cumsum(stored["counts"])[:-1]))
        except (OSError, ValueError, KeyError):
            pass
    pieces = decompose(mesh)
    if not pieces:
        raise _error(f"CoACD returned no pieces for the mesh ({len(mesh.faces)} triangles)", "collision")
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(dir=target.parent, suffix=".npz.tmp")
    try:
        with os.fdopen(handle, "wb") as out:
            np.savez(out, vertices=np.vstack(pieces), counts=np.array([len(p) for p in pieces]))
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return tuple(pieces)


def _cache_key(data: bytes, scale: tuple[float, float, float]) -> str:
    try:
        version = metadata.version("coacd")
    except metadata.PackageNotFoundError:
        version = "none"
    header = json.dumps({"scale": [float(s) for s in scale], "coacd": COACD_PARAMS, "version": version},
                        sort_keys=True)
    return hashlib.sha256(header.encode() + b"\0" + data).hexdigest()


def _drop_slivers(pieces: tuple[np.ndarray, ...], hull_volume: float) -> tuple[np.ndarray, ...]:
    kept = []
    for piece in pieces:
        if len(piece) < 4 or np.linalg.matrix_rank(piece - piece.mean(axis=0), tol=1e-9) < 3:
            continue
        if trimesh.convex.convex_hull(piece).volume >= _MIN_PIECE_FRACTION * hull_volume:
            kept.append(piece)
    return tuple(kept)


def _full_inertia(values: tuple[float, ...]) -> np.ndarray:
    """3×3 tensor from MuJoCo's fullinertia order (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)."""
    xx, yy, zz, xy, xz, yz = values
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)
    moments = np.linalg.eigvalsh(tensor)
    if moments[0] <= 0 or moments[2] > moments[0] + moments[1] + 1e-12:
        raise _error(f"must be positive definite and obey the triangle inequality, principal moments "
                     f"{moments.tolist()}", "inertia_kg_m2")
    return tensor


def _frozen(array: Any, dtype: Any) -> np.ndarray:
    out = np.array(array, dtype=dtype)
    out.flags.writeable = False
    return out


def asset_from_table(raw: dict[str, Any], base_dir: Path) -> MeshAsset:
    """The ``MeshAsset`` of a catalogue part table with ``file`` (relative to ``base_dir``,
    the object file's folder): ``scale`` (a number or [sx, sy, sz], default 1),
    ``collision`` ("hull" | "decompose", default by concavity), ``com_m`` and
    ``inertia_kg_m2`` (optional, both or neither)."""
    name = raw["file"]
    if not isinstance(name, str) or not name:
        raise _error(f"must be a mesh file name (relative to the object file), got {name!r}", "file")
    scale = raw.get("scale", 1.0)
    if _is_number(scale):
        scale = (float(scale),) * 3
    elif isinstance(scale, list) and len(scale) == 3 and all(_is_number(s) for s in scale):
        scale = tuple(float(s) for s in scale)
    else:
        raise _error(f"must be a number or a list of 3 numbers, got {scale!r}", "scale")
    if min(scale) <= 0:
        raise _error(f"must be > 0 (a mirror would turn the mesh inside out), got {list(scale)}", "scale")
    collision = raw.get("collision")
    if collision is not None and collision not in COLLISION_MODES:
        raise _error(f"must be one of {', '.join(COLLISION_MODES)}, got {collision!r}", "collision")
    com = _numbers(raw, "com_m", 3)
    inertia = _numbers(raw, "inertia_kg_m2", 6)
    try:
        path = (base_dir / name).resolve()
    except (RuntimeError, OSError) as err:  # a symlink loop
        raise _error(f"cannot resolve {name!r} ({err}); is it a symlink loop?", "file") from None
    return load_mesh_part(path, scale=scale, collision=collision, com_m=com, inertia_kg_m2=inertia)


def _is_number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and np.isfinite(value)


def _numbers(raw: dict[str, Any], key: str, length: int) -> tuple[float, ...] | None:
    if key not in raw:
        return None
    value = raw[key]
    if not isinstance(value, list) or len(value) != length or not all(_is_number(v) for v in value):
        raise _error(f"must be a list of {length} numbers, got {value!r}", key)
    return tuple(float(v) for v in value)
