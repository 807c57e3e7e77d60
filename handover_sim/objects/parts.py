"""Catalogue part tables → convex ``PartSpec`` parts (a tube → wall boxes and a disc).

A part table gives ``name``, ``type``, ``mass_fraction``, a placement (``pos_m`` with
``quat`` or ``axis``, or a capsule's ``from_m`` / ``to_m``) and the fields of its type
(schema at the top of ``objects/catalog.toml``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from handover_sim.config import relocate
from handover_sim.errors import ConfigError
from handover_sim.objects.quaternion import AXIS_QUATS, IDENTITY, Quat, direction_quat, normalised, quat_multiply, quat_to_matrix
from handover_sim.objects.mesh import MeshAsset, asset_from_table
from handover_sim.objects.spec import CATALOGUE_PART_TYPES, PartSpec

__all__ = ["build_parts", "mesh_asset_parts", "tube_parts"]

#: Every field a part table may hold, and whether every part needs it.
PART_KEYS = {
    "name": True, "type": True, "mass_fraction": True, "pos_m": False, "quat": False, "axis": False,
    "size_m": False, "radius_m": False, "length_m": False, "radii_m": False, "vertices_m": False,
    "from_m": False, "to_m": False, "wall_m": False, "bottom_m": False,
    **{key: False for key in ("file", "scale", "collision", "com_m", "inertia_kg_m2")},  # mesh file
}  # fmt: skip


def check_keys(table: Any, allowed: dict[str, bool], *, prefix: str = "") -> None:
    """Unknown keys and missing required keys of one table (each named once, as the field)."""
    if not isinstance(table, dict):
        raise ConfigError(f"must be a table, got {table!r}", field=prefix.rstrip(".") or None)
    for key in table:
        if key not in allowed:
            raise ConfigError(f"unknown field; allowed: {', '.join(allowed)}", field=f"{prefix}{key}")
    for key, required in allowed.items():
        if required and key not in table:
            raise ConfigError("missing required field", field=f"{prefix}{key}")


def number(table: dict[str, Any], key: str, prefix: str = "") -> float:
    """A finite number (ints accepted, booleans refused)."""
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"must be a number, got {type(value).__name__} {value!r}", field=f"{prefix}{key}")
    if not math.isfinite(value):
        raise ConfigError(f"must be a finite number, got {value}", field=f"{prefix}{key}")
    return float(value)


def integer(table: dict[str, Any], key: str, prefix: str = "") -> int:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"must be an integer, got {type(value).__name__} {value!r}", field=f"{prefix}{key}")
    return value


def string(table: dict[str, Any], key: str, prefix: str = "", default: str | None = None) -> str:
    if key not in table and default is not None:
        return default
    value = table[key]
    if not isinstance(value, str):
        raise ConfigError(f"must be a string, got {type(value).__name__} {value!r}", field=f"{prefix}{key}")
    return value


def vector(table: dict[str, Any], key: str, length: int, prefix: str = "") -> tuple[float, ...]:
    """A list of `length` finite numbers."""
    value = table[key]
    if (
        not isinstance(value, list)
        or len(value) != length
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
    ):
        raise ConfigError(f"must be a list of {length} numbers, got {value!r}", field=f"{prefix}{key}")
    if not all(math.isfinite(v) for v in value):
        raise ConfigError(f"must be finite numbers, got {value}", field=f"{prefix}{key}")
    return tuple(float(v) for v in value)


def strings(table: dict[str, Any], key: str, prefix: str = "") -> tuple[str, ...]:
    value = table[key]
    if not isinstance(value, list) or any(not isinstance(v, str) for v in value):
        raise ConfigError(f"must be a list of strings, got {value!r}", field=f"{prefix}{key}")
    return tuple(value)


def build_parts(raw: Any, tube_segments: int, *, label: str, base_dir: Path) -> list[PartSpec]:
    """One catalogue part → PartSpecs, errors located under ``part[<label>]``; a mesh
    file is found relative to ``base_dir`` (the object file's folder)."""
    try:
        return _build_parts(raw, tube_segments, base_dir)
    except ConfigError as err:
        raise relocate(err, prefix=f"part[{label}]") from None


def _build_parts(raw: Any, tube_segments: int, base_dir: Path) -> list[PartSpec]:
    check_keys(raw, PART_KEYS)
    name = string(raw, "name")
    kind = string(raw, "type")
    if kind not in CATALOGUE_PART_TYPES:
        raise ConfigError(f"unknown part type {kind!r}; allowed: {', '.join(CATALOGUE_PART_TYPES)}", field="type")
    fraction = number(raw, "mass_fraction")
    has = set(raw) - {"name", "type", "mass_fraction"}

    def allow(*keys: str) -> None:
        extra = sorted(has - set(keys))
        if extra:
            raise ConfigError(f"not a field of a {kind}; a {kind} takes {', '.join(keys)}", field=extra[0])

    def need(*keys: str) -> None:
        for key in keys:
            if key not in raw:
                raise ConfigError(f"required for a {kind}", field=key)

    pos = vector(raw, "pos_m", 3) if "pos_m" in raw else (0.0, 0.0, 0.0)
    quat = IDENTITY
    if "quat" in raw:
        quat = normalised(vector(raw, "quat", 4))
        if quat is None:
            raise ConfigError("must not be zero", field="quat")
    if "axis" in raw:
        if "quat" in raw:
            raise ConfigError("give either axis or quat, not both", field="axis")
        axis = string(raw, "axis")
        if axis not in AXIS_QUATS:
            raise ConfigError(f"must be x, y or z, got {axis!r}", field="axis")
        quat = AXIS_QUATS[axis]
    common = dict(name=name, group=name, mass_fraction=fraction, pos_m=pos, quat=quat)

    if kind == "box":
        allow("size_m", "pos_m", "quat")
        need("size_m", "pos_m")
        return [PartSpec(type="box", size_m=vector(raw, "size_m", 3), **common)]
    if kind == "ellipsoid":
        allow("radii_m", "pos_m", "quat")
        need("radii_m", "pos_m")
        return [PartSpec(type="ellipsoid", radii_m=vector(raw, "radii_m", 3), **common)]
    if kind == "mesh" and "file" in raw:  # a mesh file: convex pieces cut from it (objects/mesh.py)
        allow("file", "scale", "collision", "com_m", "inertia_kg_m2", "pos_m", "quat")
        return mesh_asset_parts(asset_from_table(raw, base_dir), **common)
    if kind == "mesh":
        if "vertices_m" not in raw:
            raise ConfigError("required for a mesh, unless it names a mesh file: file = \"part.obj\"",
                              field="vertices_m")
        allow("vertices_m", "pos_m", "quat")
        vertices = raw["vertices_m"]
        if not isinstance(vertices, list):
            raise ConfigError("must be a list of [x, y, z] points", field="vertices_m")
        points = tuple(vector({"vertices_m": v}, "vertices_m", 3) for v in vertices)
        return [PartSpec(type="mesh", vertices_m=points, **common)]
    if kind == "cylinder":
        allow("radius_m", "length_m", "axis", "pos_m", "quat")
        need("radius_m", "length_m", "pos_m")
        return [PartSpec(type="cylinder", radius_m=number(raw, "radius_m"), length_m=number(raw, "length_m"), **common)]
    if kind == "capsule":
        if "from_m" in raw or "to_m" in raw:
            allow("radius_m", "from_m", "to_m")
            need("radius_m", "from_m", "to_m")
            start, end = np.array(vector(raw, "from_m", 3)), np.array(vector(raw, "to_m", 3))
            length = float(np.linalg.norm(end - start))
            if length == 0:
                raise ConfigError("from_m and to_m coincide; use an ellipsoid for a sphere", field="to_m")
            common.update(pos_m=tuple((start + end) / 2), quat=direction_quat((end - start) / length))
        else:
            allow("radius_m", "length_m", "axis", "pos_m", "quat")
            need("radius_m", "length_m", "pos_m")
            length = number(raw, "length_m")
        return [PartSpec(type="capsule", radius_m=number(raw, "radius_m"), length_m=length, **common)]
    # tube: an open cylinder shell, concave, so expanded into convex parts
    allow("radius_m", "wall_m", "length_m", "bottom_m", "axis", "pos_m", "quat")
    need("radius_m", "wall_m", "length_m", "pos_m")
    radius, wall, length = number(raw, "radius_m"), number(raw, "wall_m"), number(raw, "length_m")
    bottom = number(raw, "bottom_m") if "bottom_m" in raw else 0.0
    if radius <= 0:
        raise ConfigError(f"must be > 0, got {radius}", field="radius_m")
    if not 0 < wall < radius:
        raise ConfigError(f"must be in (0, radius_m = {radius}), got {wall}", field="wall_m")
    if length <= 0:
        raise ConfigError(f"must be > 0, got {length}", field="length_m")
    if not 0 <= bottom < length:
        raise ConfigError(f"must be in [0, length_m = {length}), got {bottom}", field="bottom_m")
    if tube_segments < 8 or tube_segments % 4:
        raise ConfigError(f"must be a multiple of 4, ≥ 8 (faces on ±x and ±y), got {tube_segments}",
                          field="tube_segments")
    return tube_parts(name, fraction, np.array(pos), quat, radius, wall, length, bottom, tube_segments)


def mesh_asset_parts(
    asset: MeshAsset, *, name: str, mass_fraction: float, pos_m: tuple[float, float, float], quat: Quat = IDENTITY,
    group: str = "", groups: tuple[str, ...] | None = None,
) -> list[PartSpec]:
    """One convex part per collision piece of ``asset`` (``<name>`` alone, else ``<name>_00`` …),
    placed by ``pos_m`` / ``quat``, the mass fraction split by piece volume. Every piece is
    in group ``group`` (default ``name``) unless ``groups`` gives one per piece."""
    volumes = asset.piece_volumes_m3()
    single = len(asset.pieces) == 1
    return [
        PartSpec(
            name=name if single else f"{name}_{k:02d}",
            group=groups[k] if groups is not None else (group or name),
            type="mesh",
            vertices_m=tuple(tuple(float(c) for c in v) for v in piece),
            pos_m=pos_m,
            quat=quat,
            mass_fraction=mass_fraction * float(volumes[k] / volumes.sum()),
            source=asset,
        )
        for k, piece in enumerate(asset.pieces)
    ]


def tube_parts(
    name: str, fraction: float, centre: np.ndarray, quat: Quat,
    radius: float, wall: float, length: float, bottom: float, segments: int,
) -> list[PartSpec]:  # fmt: skip
    """Wall boxes whose outer faces form a regular polygon with apothem ``radius`` (so the
    tube's extent along its frame's x and y is exactly ±radius), plus a bottom disc that
    overlaps the inner half of the wall. Mass fraction split by volume."""
    rot = quat_to_matrix(quat)
    width = 2.0 * radius * math.tan(math.pi / segments)
    centre_radius = radius - wall / 2
    wall_volume = wall * width * length
    disc_radius = radius - wall / 2
    disc_volume = math.pi * disc_radius**2 * bottom
    total = segments * wall_volume + disc_volume
    parts = []
    for k in range(segments):
        angle = 2.0 * math.pi * k / segments
        local = np.array([centre_radius * math.cos(angle), centre_radius * math.sin(angle), 0.0])
        parts.append(
            PartSpec(
                name=f"{name}_{k:02d}",
                group=name,
                type="box",
                size_m=(wall, width, length),
                pos_m=tuple(centre + rot @ local),
                quat=quat_multiply(quat, (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))),
                mass_fraction=fraction * wall_volume / total,
            )
        )
    if bottom > 0:
        parts.append(
            PartSpec(
                name=f"{name}_bottom",
                group=name,
                type="cylinder",
                radius_m=disc_radius,
                length_m=bottom,
                pos_m=tuple(centre + rot @ np.array([0.0, 0.0, (bottom - length) / 2])),
                quat=quat,
                mass_fraction=fraction * disc_volume / total,
            )
        )
    return parts
