"""The object catalogue: TOML → validated, frozen ``ObjectSpec`` dataclasses.

Object frame (every length below): origin at the object's lowest point, z up (the long
axis as presented), x the axis the gripper fingers close along at the grasp, y the
remaining axis. The schema is documented at the top of ``objects/catalog.toml``; a
user's own file uses the same schema and may hold one or more objects.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np

from handover_sim import paths
from handover_sim.config import read_toml
from handover_sim.errors import ConfigError

if TYPE_CHECKING:
    from handover_sim.objects.geometry import MassProperties
    from handover_sim.objects.mesh import MeshAsset

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Side = Literal["+x", "-x", "+y", "-y", "+z", "-z"]
PartType = Literal["box", "cylinder", "capsule", "ellipsoid", "mesh"]
WeightClass = Literal["light", "medium", "heavy"]

SIDES: tuple[str, ...] = get_args(Side)
PART_TYPES: tuple[str, ...] = get_args(PartType)
#: Catalogue part types: the convex ones plus ``tube``, which expands into convex parts.
CATALOGUE_PART_TYPES: tuple[str, ...] = (*PART_TYPES, "tube")
WEIGHT_CLASSES: tuple[str, ...] = get_args(WeightClass)

_IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)
#: Tolerances of the load-time consistency checks.
_FRACTION_SUM_TOL = 1e-6
_LENGTH_TOL_M = 1e-3


def _fail(message: str, *, entry: str | None = None, field: str | None = None) -> ConfigError:
    err = ConfigError(message, entry=entry, field=field)
    err.detail = message  # the message without its location prefix, for re-raising with one
    return err


def _relocate(err: ConfigError, *, file: Path | None, entry: str | None, field_prefix: str = "") -> ConfigError:
    """The same error, located in ``file`` / ``entry`` (and under ``field_prefix``)."""
    detail = getattr(err, "detail", str(err))
    fld = err.field
    if field_prefix:
        fld = f"{field_prefix}.{fld}" if fld else field_prefix
    new = ConfigError(detail, file=file if err.file is None else err.file, entry=err.entry or entry, field=fld)
    new.detail = detail
    return new


# --------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True, kw_only=True)
class ContactSpec:
    """Contact parameters of the object's collision geoms (MuJoCo semantics)."""

    #: Contact dimensionality: 3 (sliding), 4 (+ torsional) or 6 (+ rolling).
    condim: Literal[3, 4, 6]
    #: Torsional friction coefficient (m): ≈ µ × contact patch radius.
    torsional_friction_m: float
    #: Rolling friction coefficient (m); used only with condim 6.
    rolling_friction_m: float
    #: Geom priority: higher than the pads' so the object's own friction is used.
    priority: int
    #: Contact solver reference (time constant s, damping ratio).
    solref: tuple[float, float]
    #: Contact solver impedance (dmin, dmax, width m, midpoint, power).
    solimp: tuple[float, float, float, float, float]

    def __post_init__(self) -> None:
        if self.condim not in (3, 4, 6):
            raise _fail(f"must be 3, 4 or 6, got {self.condim!r}", field="condim")
        for name in ("torsional_friction_m", "rolling_friction_m"):
            if getattr(self, name) < 0:
                raise _fail(f"must be ≥ 0, got {getattr(self, name)}", field=name)
        if self.solref[0] <= 0 or self.solref[1] <= 0:
            raise _fail(f"time constant and damping ratio must be > 0, got {list(self.solref)}", field="solref")
        if not (0 < self.solimp[0] <= self.solimp[1] < 1):
            raise _fail(f"need 0 < dmin ≤ dmax < 1, got {list(self.solimp)}", field="solimp")


@dataclass(frozen=True, kw_only=True)
class PartSpec:
    """One convex part, placed in the object frame; it becomes one MuJoCo geom."""

    #: Name, unique within the object (the geom is ``<prefix>_<name>``).
    name: str
    #: Primitive type; a cylinder's or capsule's axis is the part frame's z.
    type: PartType
    #: Centre of the part frame in the object frame (m).
    pos_m: Vec3
    #: Orientation of the part frame in the object frame (w, x, y, z).
    quat: Quat = _IDENTITY
    #: Share of the object's mass carried by this part.
    mass_fraction: float
    #: Box: full edge lengths along the part axes (m).
    size_m: Vec3 | None = None
    #: Cylinder, capsule: radius (m).
    radius_m: float | None = None
    #: Cylinder: full length; capsule: distance between the end-cap centres (m).
    length_m: float | None = None
    #: Ellipsoid: semi-axes along the part axes (m).
    radii_m: Vec3 | None = None
    #: Mesh: vertices in the part frame (m); the part is their convex hull.
    vertices_m: tuple[Vec3, ...] | None = None
    #: Catalogue entry the part came from (the wall boxes of a tube share its name).
    group: str = ""
    #: Mesh-file part: the mesh this convex piece was cut from (visual geometry and mass
    #: properties come from it, see ``objects/mesh.py``); None for every other part.
    source: MeshAsset | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.type not in PART_TYPES:
            raise _fail(f"unknown part type {self.type!r}; allowed: {', '.join(CATALOGUE_PART_TYPES)}", field="type")
        if not (0.0 < self.mass_fraction <= 1.0):
            raise _fail(f"must be in (0, 1], got {self.mass_fraction}", field="mass_fraction")
        if abs(np.linalg.norm(self.quat) - 1.0) > 1e-6:
            raise _fail(f"must be a unit quaternion (w, x, y, z), got {list(self.quat)}", field="quat")
        needs = {
            "box": ("size_m",),
            "cylinder": ("radius_m", "length_m"),
            "capsule": ("radius_m", "length_m"),
            "ellipsoid": ("radii_m",),
            "mesh": ("vertices_m",),
        }[self.type]
        for name in ("size_m", "radius_m", "length_m", "radii_m", "vertices_m"):
            value = getattr(self, name)
            if name in needs and value is None:
                raise _fail(f"required for a {self.type}", field=name)
            if name not in needs and value is not None:
                raise _fail(f"not a field of a {self.type}", field=name)
        for name in ("size_m", "radius_m", "radii_m"):
            value = getattr(self, name)
            if value is not None and min(np.atleast_1d(value)) <= 0:
                raise _fail(f"must be > 0, got {value}", field=name)
        if self.length_m is not None and (self.length_m < 0 or (self.type == "cylinder" and self.length_m == 0)):
            raise _fail(f"must be > 0 (capsule: ≥ 0), got {self.length_m}", field="length_m")
        if self.vertices_m is not None:
            v = np.asarray(self.vertices_m)
            if len(v) < 4 or np.linalg.matrix_rank(v - v.mean(axis=0), tol=1e-9) < 3:
                raise _fail("needs at least 4 vertices spanning a volume", field="vertices_m")
        if not self.group:
            object.__setattr__(self, "group", self.name)

    @property
    def rotation(self) -> np.ndarray:
        """3×3 rotation from the part frame to the object frame."""
        return _quat_to_matrix(self.quat)

    def aabb_m(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi) of the exact primitive in the object frame."""
        rot = self.rotation
        centre = np.asarray(self.pos_m)
        if self.type == "mesh":
            pts = np.asarray(self.vertices_m) @ rot.T + centre
            return pts.min(axis=0), pts.max(axis=0)
        if self.type == "box":
            half = np.abs(rot) @ (np.asarray(self.size_m) / 2)
        elif self.type == "ellipsoid":
            half = np.sqrt((rot * np.asarray(self.radii_m)) ** 2 @ np.ones(3))
        else:
            axis = rot[:, 2]
            half_len = self.length_m / 2
            if self.type == "cylinder":
                half = self.radius_m * np.sqrt(np.clip(1 - axis**2, 0, None)) + half_len * np.abs(axis)
            else:
                half = self.radius_m + half_len * np.abs(axis)
        return centre - half, centre + half


@dataclass(frozen=True, kw_only=True)
class GraspSpec:
    """Where the robot holds the object: fingers close along the object's x axis."""

    #: What the pads hold, in words.
    feature: str
    #: Distance between the pads at the grasp (m); below the hand's opening.
    width_m: float
    #: Lowest height of the pads' band (m).
    z_min_m: float
    #: Highest height of the pads' band (m).
    z_max_m: float
    #: Where the TCP (midpoint between the pads) sits in the object frame (m).
    tcp_in_object_m: Vec3
    #: Side the gripper comes from (the hand sits on that side of the object).
    approach: Side
    #: Turn of the whole grasp (object and gripper) about world z from the approach's
    #: standard presentation (deg): which side of the object faces the person.
    yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        if not self.width_m > 0:
            raise _fail(f"must be > 0, got {self.width_m}", field="width_m")
        if not self.z_min_m < self.z_max_m:
            raise _fail(f"z_min_m {self.z_min_m} must be below z_max_m {self.z_max_m}", field="z_max_m")
        if not self.z_min_m <= self.tcp_in_object_m[2] <= self.z_max_m:
            raise _fail(
                f"TCP height {self.tcp_in_object_m[2]} lies outside the band [{self.z_min_m}, {self.z_max_m}]",
                field="tcp_in_object_m",
            )
        if self.approach not in SIDES:
            raise _fail(f"must be one of {', '.join(SIDES)}, got {self.approach!r}", field="approach")

    @property
    def approach_direction(self) -> np.ndarray:
        """Unit vector (object frame) from the object towards the approaching hand."""
        return _side_vector(self.approach)


@dataclass(frozen=True, kw_only=True)
class HumanGraspSpec:
    """What is left for the receiver: a height band of some parts, reachable from some sides."""

    #: The region in words (from the reference).
    region: str
    #: Lowest height of the receiver's band (m).
    z_min_m: float
    #: Highest height of the receiver's band (m).
    z_max_m: float
    #: Part groups the receiver grasps; all parts of the object in the band if empty.
    parts: tuple[str, ...] = ()
    #: Sides (object frame) the receiver's hand may approach from.
    sides: tuple[Side, ...]

    def __post_init__(self) -> None:
        if not 0 <= self.z_min_m < self.z_max_m:
            raise _fail(f"need 0 ≤ lo < hi, got [{self.z_min_m}, {self.z_max_m}]", field="z_m")
        if not self.sides:
            raise _fail("needs at least one side", field="sides")
        for side in self.sides:
            if side not in SIDES:
                raise _fail(f"must be among {', '.join(SIDES)}, got {side!r}", field="sides")


@dataclass(frozen=True, kw_only=True)
class ObjectSpec:
    """One rigid object: geometry, mass, friction, the robot's grasp and the receiver's."""

    #: Catalogue name (lower_snake_case).
    name: str
    #: Where the object comes from ("YCB", "ALS list", …).
    source: str
    #: Identifier within the source (YCB id, list rank …).
    source_ref: str
    #: Weight class used in the protocol's tables.
    weight_class: WeightClass
    #: Too large to be held comfortably in one human hand.
    bulky: bool
    #: Total mass (kg).
    mass_kg: float
    #: Bounding box of the parts along x, y, z (m).
    size_m: Vec3
    #: Surface material, in words.
    material: str
    #: Sliding friction coefficient µ of the object's surface.
    friction: float
    #: The robot's grasp.
    grasp: GraspSpec
    #: The receiver's grasp region.
    human_grasp: HumanGraspSpec
    #: Contact parameters of the collision geoms.
    contact: ContactSpec
    #: Convex parts (tubes already expanded).
    parts: tuple[PartSpec, ...]
    #: Facets around a cylinder or capsule in the trimesh meshes.
    mesh_sections: int = 64
    #: File the object was loaded from.
    file: Path | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum() or self.name != self.name.lower():
            raise _fail(f"must be lower_snake_case, got {self.name!r}", field="name")
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise _fail(f"must be > 0, got {self.mass_kg}", field="mass_kg")
        if not self.friction > 0:
            raise _fail(f"must be > 0, got {self.friction}", field="friction")
        if self.weight_class not in WEIGHT_CLASSES:
            raise _fail(f"must be one of {', '.join(WEIGHT_CLASSES)}, got {self.weight_class!r}", field="weight_class")
        if not self.parts:
            raise _fail("needs at least one part", field="part")
        names = [p.name for p in self.parts]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise _fail(f"part names must be unique, repeated: {', '.join(duplicates)}", field="part")
        total = sum(p.mass_fraction for p in self.parts)
        if abs(total - 1.0) > _FRACTION_SUM_TOL:
            raise _fail(f"part mass fractions must sum to 1, they sum to {total:.6g}", field="mass_fraction")
        lo, hi = self.aabb_m()
        if abs(lo[2]) > _LENGTH_TOL_M:
            raise _fail(f"the origin must be at the lowest point; the parts' lowest z is {lo[2]:.4f} m", field="part")
        if np.max(np.abs((hi - lo) - np.asarray(self.size_m))) > _LENGTH_TOL_M:
            raise _fail(
                f"{list(self.size_m)} differs from the parts' bounding box {np.round(hi - lo, 4).tolist()} "
                f"by more than {_LENGTH_TOL_M * 1e3:.0f} mm",
                field="size_m",
            )
        if self.grasp.z_max_m > hi[2] + _LENGTH_TOL_M:
            raise _fail(f"above the object's top {hi[2]:.4f} m", field="grasp.z_max_m")
        if not np.all((lo - _LENGTH_TOL_M <= self.grasp.tcp_in_object_m) & (self.grasp.tcp_in_object_m <= hi + _LENGTH_TOL_M)):
            raise _fail("outside the object's bounding box", field="grasp.tcp_in_object_m")
        if self.human_grasp.z_max_m > hi[2] + _LENGTH_TOL_M:
            raise _fail(f"above the object's top {hi[2]:.4f} m", field="human_grasp.z_m")
        groups = {p.group for p in self.parts}
        unknown = [g for g in self.human_grasp.parts if g not in groups]
        if unknown:
            raise _fail(f"unknown parts {unknown}; parts: {', '.join(sorted(groups))}", field="human_grasp.parts")
        if self.mesh_sections < 8:
            raise _fail(f"must be ≥ 8, got {self.mesh_sections}", field="mesh_sections")

    def aabb_m(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi) of all parts in the object frame (m)."""
        boxes = [p.aabb_m() for p in self.parts]
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    @property
    def mujoco_friction(self) -> tuple[float, float, float]:
        """MuJoCo geom friction: (sliding µ, torsional m, rolling m)."""
        return (self.friction, self.contact.torsional_friction_m, self.contact.rolling_friction_m)

    @property
    def mass_properties(self) -> MassProperties:
        """Mass, centre of mass and inertia computed by trimesh from the parts."""
        from handover_sim.objects.geometry import mass_properties

        return mass_properties(self)

    @property
    def com_m(self) -> np.ndarray:
        """Centre of mass in the object frame (m)."""
        return np.array(self.mass_properties.com_m)

    @property
    def inertia(self) -> np.ndarray:
        """3×3 inertia tensor about the centre of mass, object axes (kg m²)."""
        return np.array(self.mass_properties.inertia_kg_m2)

    def min_grip_force_n(self, gravity_m_s2: float = 9.81) -> float:
        """Normal force per pad that holds the weight by friction alone: m g / (2 µ) (N)."""
        return self.mass_kg * gravity_m_s2 / (2.0 * self.friction)


# --------------------------------------------------------------------------- loading


def load_catalog(path: str | Path | None = None) -> dict[str, ObjectSpec]:
    """All objects of a catalogue file (default ``objects/catalog.toml``), by name.

    A file other than the main catalogue inherits the main catalogue's ``[defaults]``,
    overridden key by key by its own ``[defaults]`` table.
    """
    file = Path(path) if path is not None else paths.object_catalog()
    file = file.expanduser().resolve()
    if not file.is_file():
        raise ConfigError("no such object file", file=file)
    return dict(_load_cached(file, file.stat().st_mtime_ns))


def get_object(name_or_path: str | Path, *, catalog: str | Path | None = None) -> ObjectSpec:
    """An object by catalogue name, or from a user's TOML file.

    ``name_or_path`` is a name in ``catalog`` (default: the main catalogue), a path to a
    ``.toml`` file holding exactly one object, or ``FILE.toml:NAME`` to pick one object
    of a file that holds several.
    """
    text = str(name_or_path)
    file, name = _split_object_ref(text)
    if file is None:
        objects = load_catalog(catalog)
        if text not in objects:
            raise ConfigError(
                f"unknown object {text!r}; valid names: {', '.join(objects)}",
                file=catalog if catalog is not None else paths.object_catalog(),
            )
        return objects[text]
    objects = load_catalog(file)
    if name is None:
        if len(objects) != 1:
            raise ConfigError(
                f"holds {len(objects)} objects; pick one as '{file}:NAME' with NAME in {', '.join(objects)}",
                file=file,
            )
        return next(iter(objects.values()))
    if name not in objects:
        raise ConfigError(f"unknown object {name!r}; valid names: {', '.join(objects)}", file=file)
    return objects[name]


def _split_object_ref(text: str) -> tuple[Path | None, str | None]:
    """(file, name) of a ``FILE.toml[:NAME]`` reference, (None, None) for a plain name."""
    lowered = text.lower()
    marker = lowered.rfind(".toml:")
    if marker >= 0:
        return Path(text[: marker + 5]), text[marker + 6 :]
    if lowered.endswith(".toml") or os.sep in text or "/" in text:
        return Path(text), None
    return None, None


@lru_cache(maxsize=16)
def _load_cached(file: Path, mtime_ns: int) -> tuple[tuple[str, ObjectSpec], ...]:
    raw = read_toml(file)
    main = paths.object_catalog().resolve()
    defaults: dict[str, Any] = {}
    if file != main and main.is_file():
        defaults.update(read_toml(main).get("defaults", {}))
    own_defaults = raw.get("defaults", {})
    if not isinstance(own_defaults, dict):
        raise ConfigError("must be a table", file=file, field="defaults")
    defaults.update(own_defaults)
    _check_keys(defaults, _DEFAULT_KEYS, file=file, entry="defaults")
    unknown = sorted(set(raw) - {"defaults", "object"})
    if unknown:
        raise ConfigError(f"unknown top-level tables {unknown}; allowed: defaults, object", file=file)
    entries = raw.get("object")
    if not isinstance(entries, list) or not entries:
        raise ConfigError("holds no [[object]] entries", file=file, field="object")
    objects: dict[str, ObjectSpec] = {}
    for index, entry in enumerate(entries):
        label = entry.get("name") if isinstance(entry.get("name"), str) else f"object #{index + 1}"
        try:
            obj = _build_object(entry, defaults, file)
        except ConfigError as err:
            raise _relocate(err, file=file, entry=label) from None
        if obj.name in objects:
            raise ConfigError("name used twice", file=file, entry=obj.name, field="name")
        objects[obj.name] = obj
    return tuple(objects.items())


_DEFAULT_KEYS = {
    "condim": True,
    "torsional_friction_m": True,
    "rolling_friction_m": True,
    "priority": True,
    "solref": True,
    "solimp": True,
    "max_grasp_width_m": True,
    "human_grasp_sides": True,
    "weight_class_kg": True,
    "tube_segments": True,
    "mesh_sections": True,
}
_OBJECT_KEYS = {
    "name": True, "source": True, "source_ref": False, "weight_class": True, "bulky": False,
    "mass_kg": True, "size_m": True, "material": False, "friction": True,
    "grasp": True, "human_grasp": True, "contact": False, "part": True,
}  # fmt: skip
_GRASP_KEYS = {"feature": False, "width_m": True, "z_min_m": True, "z_max_m": True, "tcp_in_object_m": True, "approach": True,
               "yaw_deg": False}
_HUMAN_KEYS = {"region": False, "z_m": True, "parts": False, "sides": False}
_CONTACT_KEYS = {k: False for k in ("condim", "torsional_friction_m", "rolling_friction_m", "priority", "solref", "solimp")}
_PART_KEYS = {
    "name": True, "type": True, "mass_fraction": True, "pos_m": False, "quat": False, "axis": False,
    "size_m": False, "radius_m": False, "length_m": False, "radii_m": False, "vertices_m": False,
    "from_m": False, "to_m": False, "wall_m": False, "bottom_m": False,
    **{key: False for key in ("file", "scale", "collision", "com_m", "inertia_kg_m2")},  # mesh file
}  # fmt: skip


def _check_keys(table: Any, allowed: dict[str, bool], *, file: Path | None = None, entry: str | None = None, prefix: str = "") -> None:
    """Unknown keys and missing required keys of one table."""
    where = prefix.rstrip(".") or None
    if not isinstance(table, dict):
        raise ConfigError("must be a table", file=file, entry=entry, field=where)
    for key in table:
        if key not in allowed:
            raise ConfigError(
                f"unknown field; allowed: {', '.join(allowed)}", file=file, entry=entry, field=f"{prefix}{key}"
            )
    for key, required in allowed.items():
        if required and key not in table:
            raise ConfigError("missing required field", file=file, entry=entry, field=f"{prefix}{key}")


def _number(table: dict[str, Any], key: str, prefix: str = "") -> float:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(f"must be a number, got {type(value).__name__} {value!r}", field=f"{prefix}{key}")
    return float(value)


def _integer(table: dict[str, Any], key: str, prefix: str = "") -> int:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(f"must be an integer, got {type(value).__name__} {value!r}", field=f"{prefix}{key}")
    return value


def _string(table: dict[str, Any], key: str, prefix: str = "", default: str | None = None) -> str:
    if key not in table and default is not None:
        return default
    value = table[key]
    if not isinstance(value, str):
        raise _fail(f"must be a string, got {type(value).__name__} {value!r}", field=f"{prefix}{key}")
    return value


def _vector(table: dict[str, Any], key: str, length: int, prefix: str = "") -> tuple[float, ...]:
    value = table[key]
    if (
        not isinstance(value, list)
        or len(value) != length
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
    ):
        raise _fail(f"must be a list of {length} numbers, got {value!r}", field=f"{prefix}{key}")
    return tuple(float(v) for v in value)


def _strings(table: dict[str, Any], key: str, prefix: str = "") -> tuple[str, ...]:
    value = table[key]
    if not isinstance(value, list) or any(not isinstance(v, str) for v in value):
        raise _fail(f"must be a list of strings, got {value!r}", field=f"{prefix}{key}")
    return tuple(value)


def _build_object(entry: Any, defaults: dict[str, Any], file: Path) -> ObjectSpec:
    _check_keys(entry, _OBJECT_KEYS)
    name = _string(entry, "name")
    mass_kg = _number(entry, "mass_kg")
    if not (math.isfinite(mass_kg) and mass_kg > 0):
        raise _fail(f"must be > 0, got {mass_kg}", field="mass_kg")
    weight_class = _string(entry, "weight_class")
    limits = defaults.get("weight_class_kg", {})
    if weight_class in limits:
        lo, hi = limits[weight_class]
        if not lo <= mass_kg < hi:
            raise _fail(f"{weight_class!r} needs {lo} ≤ mass_kg < {hi}, mass_kg is {mass_kg}", field="weight_class")
    if "bulky" in entry and not isinstance(entry["bulky"], bool):
        raise _fail(f"must be true or false, got {entry['bulky']!r}", field="bulky")

    grasp_raw = entry["grasp"]
    _check_keys(grasp_raw, _GRASP_KEYS, prefix="grasp.")
    grasp = GraspSpec(
        feature=_string(grasp_raw, "feature", "grasp.", default=""),
        width_m=_number(grasp_raw, "width_m", "grasp."),
        z_min_m=_number(grasp_raw, "z_min_m", "grasp."),
        z_max_m=_number(grasp_raw, "z_max_m", "grasp."),
        tcp_in_object_m=_vector(grasp_raw, "tcp_in_object_m", 3, "grasp."),
        approach=_string(grasp_raw, "approach", "grasp."),
        yaw_deg=_number(grasp_raw, "yaw_deg", "grasp.") if "yaw_deg" in grasp_raw else 0.0,
    )
    max_width = float(defaults["max_grasp_width_m"])
    if grasp.width_m >= max_width:
        raise _fail(
            f"{grasp.width_m} m does not fit the gripper: must be < the hand's opening {max_width} m",
            field="grasp.width_m",
        )

    human_raw = entry["human_grasp"]
    _check_keys(human_raw, _HUMAN_KEYS, prefix="human_grasp.")
    z_band = _vector(human_raw, "z_m", 2, "human_grasp.")
    sides_source = human_raw if "sides" in human_raw else {"sides": defaults["human_grasp_sides"]}
    human = HumanGraspSpec(
        region=_string(human_raw, "region", "human_grasp.", default=""),
        z_min_m=z_band[0],
        z_max_m=z_band[1],
        parts=_strings(human_raw, "parts", "human_grasp.") if "parts" in human_raw else (),
        sides=_strings(sides_source, "sides", "human_grasp."),
    )

    contact_raw = {k: defaults[k] for k in _CONTACT_KEYS}
    if "contact" in entry:
        _check_keys(entry["contact"], _CONTACT_KEYS, prefix="contact.")
        contact_raw.update(entry["contact"])
    contact = ContactSpec(
        condim=_integer(contact_raw, "condim", "contact."),
        torsional_friction_m=_number(contact_raw, "torsional_friction_m", "contact."),
        rolling_friction_m=_number(contact_raw, "rolling_friction_m", "contact."),
        priority=_integer(contact_raw, "priority", "contact."),
        solref=_vector(contact_raw, "solref", 2, "contact."),
        solimp=_vector(contact_raw, "solimp", 5, "contact."),
    )

    part_entries = entry["part"]
    if not isinstance(part_entries, list) or not part_entries:
        raise _fail("needs at least one [[object.part]]", field="part")
    parts: list[PartSpec] = []
    segments = int(defaults["tube_segments"])
    for index, part_raw in enumerate(part_entries):
        label = part_raw.get("name") if isinstance(part_raw, dict) and isinstance(part_raw.get("name"), str) else str(index)
        try:
            parts.extend(_build_parts(part_raw, segments, file.parent))
        except ConfigError as err:
            raise _relocate(err, file=None, entry=None, field_prefix=f"part[{label}]") from None

    return ObjectSpec(
        name=name,
        source=_string(entry, "source"),
        source_ref=_string(entry, "source_ref", default=""),
        weight_class=weight_class,
        bulky=bool(entry.get("bulky", False)),
        mass_kg=mass_kg,
        size_m=_vector(entry, "size_m", 3),
        material=_string(entry, "material", default=""),
        friction=_number(entry, "friction"),
        grasp=grasp,
        human_grasp=human,
        contact=contact,
        parts=tuple(parts),
        mesh_sections=int(defaults["mesh_sections"]),
        file=file,
    )


def _build_parts(raw: Any, tube_segments: int, base_dir: Path) -> list[PartSpec]:
    """One catalogue part → PartSpecs (a tube → wall boxes and a bottom disc)."""
    _check_keys(raw, _PART_KEYS)
    name = _string(raw, "name")
    kind = _string(raw, "type")
    if kind not in CATALOGUE_PART_TYPES:
        raise _fail(f"unknown part type {kind!r}; allowed: {', '.join(CATALOGUE_PART_TYPES)}", field="type")
    fraction = _number(raw, "mass_fraction")
    has = set(raw) - {"name", "type", "mass_fraction"}

    def allow(*keys: str) -> None:
        extra = sorted(has - set(keys))
        if extra:
            raise _fail(f"not a field of a {kind}; a {kind} takes {', '.join(keys)}", field=extra[0])

    def need(*keys: str) -> None:
        for key in keys:
            if key not in raw:
                raise _fail(f"required for a {kind}", field=key)

    pos = _vector(raw, "pos_m", 3) if "pos_m" in raw else (0.0, 0.0, 0.0)
    quat = _normalised_quat(_vector(raw, "quat", 4)) if "quat" in raw else _IDENTITY
    if "axis" in raw:
        if "quat" in raw:
            raise _fail("give either axis or quat, not both", field="axis")
        quat = _axis_quat(_string(raw, "axis"))
    common = dict(name=name, group=name, mass_fraction=fraction, pos_m=pos, quat=quat)

    if kind == "box":
        allow("size_m", "pos_m", "quat")
        need("size_m", "pos_m")
        return [PartSpec(type="box", size_m=_vector(raw, "size_m", 3), **common)]
    if kind == "ellipsoid":
        allow("radii_m", "pos_m", "quat")
        need("radii_m", "pos_m")
        return [PartSpec(type="ellipsoid", radii_m=_vector(raw, "radii_m", 3), **common)]
    if kind == "mesh" and "file" in raw:  # a mesh file: convex pieces cut from it (objects/mesh.py)
        from handover_sim.objects.mesh import asset_from_table  # trimesh is loaded only when needed

        allow("file", "scale", "collision", "com_m", "inertia_kg_m2", "pos_m", "quat")
        return mesh_asset_parts(asset_from_table(raw, base_dir), **common)
    if kind == "mesh":
        if "vertices_m" not in raw:
            raise _fail("required for a mesh, unless it names a mesh file: file = \"part.obj\"", field="vertices_m")
        allow("vertices_m", "pos_m", "quat")
        vertices = raw["vertices_m"]
        if not isinstance(vertices, list):
            raise _fail("must be a list of [x, y, z] points", field="vertices_m")
        points = tuple(_vector({"v": v}, "v", 3) for v in vertices)
        return [PartSpec(type="mesh", vertices_m=points, **common)]
    if kind == "cylinder":
        allow("radius_m", "length_m", "axis", "pos_m", "quat")
        need("radius_m", "length_m", "pos_m")
        return [PartSpec(type="cylinder", radius_m=_number(raw, "radius_m"), length_m=_number(raw, "length_m"), **common)]
    if kind == "capsule":
        if "from_m" in raw or "to_m" in raw:
            allow("radius_m", "from_m", "to_m")
            need("radius_m", "from_m", "to_m")
            start, end = np.array(_vector(raw, "from_m", 3)), np.array(_vector(raw, "to_m", 3))
            length = float(np.linalg.norm(end - start))
            if length == 0:
                raise _fail("from_m and to_m coincide; use an ellipsoid for a sphere", field="to_m")
            common.update(pos_m=tuple((start + end) / 2), quat=_direction_quat((end - start) / length))
        else:
            allow("radius_m", "length_m", "axis", "pos_m", "quat")
            need("radius_m", "length_m", "pos_m")
            length = _number(raw, "length_m")
        return [PartSpec(type="capsule", radius_m=_number(raw, "radius_m"), length_m=length, **common)]
    # tube: an open cylinder shell, concave, so expanded into convex parts
    allow("radius_m", "wall_m", "length_m", "bottom_m", "axis", "pos_m", "quat")
    need("radius_m", "wall_m", "length_m", "pos_m")
    radius, wall, length = _number(raw, "radius_m"), _number(raw, "wall_m"), _number(raw, "length_m")
    bottom = _number(raw, "bottom_m") if "bottom_m" in raw else 0.0
    if not 0 < wall < radius:
        raise _fail(f"must be in (0, radius_m = {radius}), got {wall}", field="wall_m")
    if length <= 0:
        raise _fail(f"must be > 0, got {length}", field="length_m")
    if not 0 <= bottom < length:
        raise _fail(f"must be in [0, length_m = {length}), got {bottom}", field="bottom_m")
    if tube_segments < 8 or tube_segments % 4:
        raise _fail(f"must be a multiple of 4, ≥ 8 (faces on ±x and ±y), got {tube_segments}", field="tube_segments")
    return _tube_parts(name, fraction, np.array(pos), quat, radius, wall, length, bottom, tube_segments)


def mesh_asset_parts(
    asset: MeshAsset, *, name: str, mass_fraction: float, pos_m: Vec3, quat: Quat = _IDENTITY,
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


def _tube_parts(
    name: str, fraction: float, centre: np.ndarray, quat: Quat,
    radius: float, wall: float, length: float, bottom: float, segments: int,
) -> list[PartSpec]:  # fmt: skip
    """Wall boxes whose outer faces form a regular polygon with apothem ``radius`` (so the
    tube's extent along its frame's x and y is exactly ±radius), plus a bottom disc that
    overlaps the inner half of the wall. Mass fraction split by volume."""
    rot = _quat_to_matrix(quat)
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
                quat=_quat_multiply(quat, (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))),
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


# --------------------------------------------------------------------------- small rotations


def _side_vector(side: str) -> np.ndarray:
    vector = np.zeros(3)
    vector["xyz".index(side[1])] = 1.0 if side[0] == "+" else -1.0
    return vector


def _quat_to_matrix(quat: Quat) -> np.ndarray:
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat_multiply(a: Quat, b: Quat) -> Quat:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    )


def _normalised_quat(quat: tuple[float, ...]) -> Quat:
    norm = float(np.linalg.norm(quat))
    if norm == 0:
        raise _fail("must not be zero", field="quat")
    return tuple(q / norm for q in quat)  # type: ignore[return-value]


def _axis_quat(axis: str) -> Quat:
    """Rotation taking the part's z axis onto the object's ``axis``."""
    half = math.sqrt(0.5)
    table = {"z": _IDENTITY, "x": (half, 0.0, half, 0.0), "y": (half, -half, 0.0, 0.0)}
    if axis not in table:
        raise _fail(f"must be x, y or z, got {axis!r}", field="axis")
    return table[axis]


def _direction_quat(direction: np.ndarray) -> Quat:
    """Shortest rotation taking +z onto the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    cross = np.cross(z, direction)
    dot = float(np.dot(z, direction))
    if dot < -1 + 1e-12:
        return (0.0, 1.0, 0.0, 0.0)
    quat = np.array([1.0 + dot, *cross])
    return tuple(quat / np.linalg.norm(quat))  # type: ignore[return-value]
