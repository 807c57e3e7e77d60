"""The object schema: frozen, validated dataclasses of one rigid object.

Object frame (every length below): origin at the object's lowest point, z up (the long
axis as presented), x the axis the gripper fingers close along at the grasp, y the
remaining axis. Every number must be finite; each dataclass checks its own fields
(the physical plausibility of a whole object is `objects.plausibility`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np

from handover_sim.errors import ConfigError
if TYPE_CHECKING:
    from handover_sim.objects.mesh import MeshAsset
from handover_sim.objects.quaternion import IDENTITY, Quat, quat_to_matrix, side_vector
from handover_sim.physics import GRAVITY_M_PER_S2

Vec3 = tuple[float, float, float]
Side = Literal["+x", "-x", "+y", "-y", "+z", "-z"]
PartType = Literal["box", "cylinder", "capsule", "ellipsoid", "mesh"]
WeightClass = Literal["light", "medium", "heavy"]

SIDES: tuple[str, ...] = get_args(Side)
PART_TYPES: tuple[str, ...] = get_args(PartType)
#: Catalogue part types: the convex ones plus ``tube``, which expands into convex parts.
CATALOGUE_PART_TYPES: tuple[str, ...] = (*PART_TYPES, "tube")
WEIGHT_CLASSES: tuple[str, ...] = get_args(WeightClass)

#: Tolerances of the load-time consistency checks.
FRACTION_SUM_TOL = 1e-6
#: Lengths (bounding box, TCP inside it, grasp width vs geometry) agree within 1 mm.
LENGTH_TOL_M = 1e-3


def _fail(message: str, *, field: str | None = None) -> ConfigError:
    return ConfigError(message, field=field)


def _require_finite(spec: object, *names: str) -> None:
    """Every number of the named fields (scalars, vectors, lists of vectors) is finite."""
    for name in names:
        value = getattr(spec, name)
        if value is None:
            continue
        flat = np.asarray(value, dtype=float).ravel()
        if not np.all(np.isfinite(flat)):
            shown = list(value) if isinstance(value, tuple) and len(value) <= 5 else value
            raise _fail(f"must be finite numbers, got {shown}" if flat.size > 1 else f"must be a finite number, got {value}",
                        field=name)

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
        _require_finite(self, "torsional_friction_m", "rolling_friction_m", "solref", "solimp")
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
    quat: Quat = IDENTITY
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
    source: "MeshAsset | None" = field(default=None, repr=False)

    def __post_init__(self) -> None:
        _require_finite(self, "pos_m", "quat", "mass_fraction", "size_m", "radius_m", "length_m", "radii_m", "vertices_m")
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
        return quat_to_matrix(self.quat)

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
        _require_finite(self, "width_m", "z_min_m", "z_max_m", "tcp_in_object_m", "yaw_deg")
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
        return side_vector(self.approach)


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
        for name in ("z_min_m", "z_max_m"):
            if not math.isfinite(getattr(self, name)):
                raise _fail(f"must be finite numbers, got [{self.z_min_m}, {self.z_max_m}]", field="z_m")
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
        _require_finite(self, "mass_kg", "size_m", "friction")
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
        if abs(total - 1.0) > FRACTION_SUM_TOL:
            raise _fail(f"part mass fractions must sum to 1, they sum to {total:.6g}", field="mass_fraction")
        lo, hi = self.aabb_m()
        if abs(lo[2]) > LENGTH_TOL_M:
            raise _fail(f"the origin must be at the lowest point; the parts' lowest z is {lo[2]:.4f} m", field="part")
        if np.max(np.abs((hi - lo) - np.asarray(self.size_m))) > LENGTH_TOL_M:
            raise _fail(
                f"{list(self.size_m)} differs from the parts' bounding box {np.round(hi - lo, 4).tolist()} "
                f"by more than {LENGTH_TOL_M * 1e3:.0f} mm",
                field="size_m",
            )
        if self.grasp.z_max_m > hi[2] + LENGTH_TOL_M:
            raise _fail(f"above the object's top {hi[2]:.4f} m", field="grasp.z_max_m")
        if not np.all((lo - LENGTH_TOL_M <= self.grasp.tcp_in_object_m) & (self.grasp.tcp_in_object_m <= hi + LENGTH_TOL_M)):
            raise _fail("outside the object's bounding box", field="grasp.tcp_in_object_m")
        if self.human_grasp.z_max_m > hi[2] + LENGTH_TOL_M:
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

    def min_grip_force_n(self, gravity_m_s2: float = GRAVITY_M_PER_S2) -> float:
        """Normal force per pad that holds the weight by friction alone: m g / (2 µ) (N)."""
        return self.mass_kg * gravity_m_s2 / (2.0 * self.friction)

