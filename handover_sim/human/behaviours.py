"""Behaviour primitives of the synthetic human receiver, as data (DESIGN.md §5).

``scenarios/behaviours.toml`` is the *library*: for every primitive the bounds of its
parameters, plus the agent's fixed constants. A participant profile
(:mod:`handover_sim.human.population`) gives its own sub-range of every parameter with
the same dataclasses, and each trial draws one value per parameter from the person's
range (uniformly), so ``Range`` is the one value type of both files.

Primitive names (``BEHAVIOURS``): ``reach``, ``firm_grasp``, ``touch_from_below``,
``lateral_push``, ``upward_pull``, ``hold``, ``give_up``. The four that can be forced for
a whole trial (``HumanAgent(..., behaviour=NAME)``) are ``OVERRIDES``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np

from handover_sim import paths
from handover_sim.config import read_toml
from handover_sim.errors import ConfigError

BehaviourName = Literal[
    "reach", "firm_grasp", "touch_from_below", "lateral_push", "upward_pull", "hold", "give_up"
]
BEHAVIOURS: tuple[str, ...] = (
    "reach",
    "firm_grasp",
    "touch_from_below",
    "lateral_push",
    "upward_pull",
    "hold",
    "give_up",
)
#: Behaviours a trial can be restricted to (``behaviour=NAME``).
OVERRIDES: tuple[str, ...] = ("firm_grasp", "touch_from_below", "lateral_push", "upward_pull")


def behaviours_file() -> Path:
    """The project's behaviour library."""
    return paths.SCENARIOS / "behaviours.toml"


@dataclass(frozen=True, kw_only=True)
class Range:
    """A closed interval [lo, hi] of one parameter (its unit is in the field name)."""

    lo: float
    hi: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lo) and math.isfinite(self.hi)) or self.lo > self.hi:
            raise ConfigError(f"invalid range [{self.lo}, {self.hi}] (need finite lo ≤ hi)")

    def draw(self, rng: np.random.Generator) -> float:
        """One uniform draw (consumes one number from ``rng`` even when lo == hi)."""
        u = rng.random()
        return self.lo + (self.hi - self.lo) * u

    def contains(self, other: "Range") -> bool:
        return self.lo <= other.lo and other.hi <= self.hi

    def as_list(self) -> list[float]:
        return [self.lo, self.hi]


@dataclass(frozen=True, kw_only=True)
class ReachParams:
    """Blindfolded reach toward the announced object location, corrected by touch."""

    #: Per-axis standard deviation of the aim error (m).
    error_sigma_m: Range
    #: Speed of the transport movement to the pre-grasp pose (m/s).
    speed_m_per_s: Range
    #: Speed of the final approach and of groping (m/s).
    approach_speed_m_per_s: Range


@dataclass(frozen=True, kw_only=True)
class FirmGraspParams:
    """Close thumb against fingers with a grip that follows the load, then hold still."""

    #: Grip force per side over the slip limit W / (2 µ) (dimensionless).
    grip_load_ratio: Range
    #: Free closing speed of the pads before they touch (m/s).
    grip_speed_m_per_s: Range
    #: Ramp from touch to the full grip (s).
    squeeze_time_s: Range
    #: Still time after the grip is formed, before the next behaviour (s).
    dwell_s: Range
    #: Pre-shaped gap between each pad and the object's side while reaching (m).
    aperture_margin_m: Range
    #: Delay from the first touch of the object to the fingers starting to close (s).
    reaction_s: Range
    #: Damping ratio of the arm while it holds the object in a grip (co-contraction),
    #: replacing the relaxed ``arm.damping_ratio`` (dimensionless).
    hold_damping_ratio: Range


@dataclass(frozen=True, kw_only=True)
class TouchFromBelowParams:
    """Palm up under the object, pushing up with a small preload."""

    #: Upward preload once in contact (N).
    preload_n: Range
    #: Time spent touching before moving on (s).
    duration_s: Range
    #: Palm tilt from level, raising its edge toward the person (rad): the object's
    #: flat bottom rests on that edge, as on fingertips, not on a level palm.
    palm_tilt_rad: Range
    #: Horizontal distance of that edge from the object's axis, toward the person (m).
    contact_offset_m: Range


@dataclass(frozen=True, kw_only=True)
class LateralPushParams:
    """Flat palm pressing horizontally on the object's side facing the human."""

    #: Horizontal push once in contact (N).
    force_n: Range
    #: Time spent pushing before moving on (s).
    duration_s: Range


@dataclass(frozen=True, kw_only=True)
class UpwardPullParams:
    """After a grasp, move the target up: by ``lift_m`` or to pull with
    max(``load_ratio`` × L, ``min_force_n``)."""

    #: Pull force as a multiple of the expected object weight L (dimensionless).
    load_ratio: Range
    #: Smallest pull force (N): a light object is lifted perceptibly, not by a ratio.
    min_force_n: Range
    #: Minimum target lift (m).
    lift_m: Range
    #: Time to raise (and later lower) the target (s).
    rise_time_s: Range
    #: Time the pull is held before relaxing (s).
    hold_s: Range


@dataclass(frozen=True, kw_only=True)
class HoldParams:
    """Holding still in a grasp, between pulls."""

    #: Still time before deciding whether to pull (again) (s).
    dwell_s: Range


@dataclass(frozen=True, kw_only=True)
class GiveUpParams:
    """Patience: not handed the object by then → the participant requests intervention."""

    #: Time from the trial start to the intervention request (s).
    patience_s: Range


@dataclass(frozen=True, kw_only=True)
class ArmBounds:
    """Allowed values of a participant's arm (the profile gives one value of each)."""

    #: Translational stiffness K_h (N/m) = kp of the slide actuators.
    stiffness_n_per_m: Range
    #: Damping over critical, kv = ζ · 2√(K m) (dimensionless).
    damping_ratio: Range
    #: Wrist stiffness (N·m/rad) = kp of the hinge actuators.
    rot_stiffness_nm_per_rad: Range


@dataclass(frozen=True, kw_only=True)
class AgentConstants:
    """Fixed constants of the agent's touch sensing and motion (not per participant)."""

    #: A hand part feels the object when its summed normal force exceeds this (N).
    contact_threshold_n: float
    #: Gap between the palm and the object's face at the pre-grasp pose (m).
    pregrasp_clearance_m: float
    #: Gap between the palm and the object's bottom at the pre-touch pose (m).
    below_clearance_m: float
    #: How far beyond the expected contact the hand gropes before re-aiming (m).
    search_depth_m: float
    #: Largest relative error of the weight the participant expects when told the object.
    weight_estimate_error: float
    #: Grip force per side never drops below this while grasping (N).
    grip_min_n: float
    #: Largest grip force per side (N); the pads' actuators saturate at 80 N.
    grip_max_n: float
    #: First-order lag of the grip behind the felt load (s).
    grip_time_constant_s: float
    #: Force holding the pads open (N, positive number; applied as opening force).
    open_force_n: float
    #: Longest wait for thumb and finger contact while closing (s).
    close_timeout_s: float
    #: Wrist rotation speed while re-orienting (rad/s).
    rotation_speed_rad_per_s: float
    #: Light palm touch kept on the object's face before the fingers close (N).
    palm_touch_force_n: float
    #: Time constant of the slow correction that keeps a pressing force (light touch,
    #: preload, push, pull) at its intended value while the robot yields or moves (s).
    force_regulation_time_s: float
    #: The same for a horizontal press on a face (palm touch, lateral push), whose
    #: direction no probe moves along (s).
    face_regulation_time_s: float
    #: Largest correction of the pressing target by that regulation (m).
    force_regulation_range_m: float
    #: Still time after an unexpected touch before the intended motion continues (s).
    touch_pause_s: float
    #: A touch is new only after the part felt nothing for this long (s).
    touch_debounce_s: float
    #: Sideways re-aim after a pad bumps into the object; lower after a bump into the robot (m).
    grope_step_m: float
    #: Distance before a transport's goal over which the hand slows to the approach speed (m).
    slowdown_distance_m: float
    #: Largest target lift of an upward pull (m).
    pull_lift_max_m: float
    #: Gain of the pads' pre-shaping position loop (N per m of aperture error).
    preshape_gain_n_per_m: float
    #: Largest pad force of the pre-shaping loop (N, either way).
    preshape_force_n: float
    #: A touch farther than this outside the grasp band (m) first slides the hand into
    #: it; closer touches close at once, moving into the band while closing.
    close_in_place_m: float


@dataclass(frozen=True, kw_only=True)
class BehaviourLibrary:
    """The bounds of every primitive's parameters and the agent constants."""

    arm: ArmBounds
    reach: ReachParams
    firm_grasp: FirmGraspParams
    touch_from_below: TouchFromBelowParams
    lateral_push: LateralPushParams
    upward_pull: UpwardPullParams
    hold: HoldParams
    give_up: GiveUpParams
    agent: AgentConstants
    #: The file this library was loaded from.
    source: str = ""


#: Primitive section → its parameter dataclass (sections of both file kinds).
PARAM_SECTIONS: dict[str, type] = {
    "reach": ReachParams,
    "firm_grasp": FirmGraspParams,
    "touch_from_below": TouchFromBelowParams,
    "lateral_push": LateralPushParams,
    "upward_pull": UpwardPullParams,
    "hold": HoldParams,
    "give_up": GiveUpParams,
}

T = TypeVar("T")


def parse_range(value: Any, *, file: str, entry: str | None, field: str) -> Range:
    """``[lo, hi]`` (two finite numbers, lo ≤ hi) → Range; a bare number is [v, v]."""
    if isinstance(value, bool):
        raise ConfigError(f"expected [lo, hi], got {value!r}", file=file, entry=entry, field=field)
    if isinstance(value, (int, float)):
        value = [value, value]
    if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
        raise ConfigError(
            f"expected a range [lo, hi] of two numbers, got {value!r}", file=file, entry=entry, field=field
        )
    lo, hi = float(value[0]), float(value[1])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ConfigError(f"range {value!r} is not finite", file=file, entry=entry, field=field)
    if lo > hi:
        raise ConfigError(f"range [{lo}, {hi}] has lo > hi", file=file, entry=entry, field=field)
    return Range(lo=lo, hi=hi)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def table_fields(cls: type, table: Any, *, file: str, entry: str | None, section: str) -> list[str]:
    """The field names of dataclass ``cls``, once ``table`` is checked to be a TOML table
    with no keys other than those (errors name the file, entry and ``section.key``)."""
    if not isinstance(table, dict):
        raise ConfigError(f"expected a table, got {table!r}", file=file, entry=entry, field=section)
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ConfigError(
            f"unknown key(s) {unknown}; allowed: {names}", file=file, entry=entry, field=f"{section}.{unknown[0]}"
        )
    return names


def parse_section(cls: type[T], table: Any, *, file: str, entry: str | None, section: str) -> T:
    """Build the dataclass ``cls`` whose fields are all ``Range`` from a TOML table."""
    names = table_fields(cls, table, file=file, entry=entry, section=section)
    values = {}
    for name in names:
        key = f"{section}.{name}"
        if name not in table:
            raise ConfigError("missing", file=file, entry=entry, field=key)
        values[name] = parse_range(table[name], file=file, entry=entry, field=key)
        if values[name].lo < 0.0:
            raise ConfigError(f"must be ≥ 0, got {table[name]!r}", file=file, entry=entry, field=key)
    return cls(**values)


def check_within(params: Any, bounds: Any, *, file: str, entry: str | None, section: str, bounds_file: str) -> None:
    """Every range of ``params`` must lie inside the library's range of the same field."""
    for f in fields(params):
        mine, allowed = getattr(params, f.name), getattr(bounds, f.name)
        if not allowed.contains(mine):
            raise ConfigError(
                f"range {mine.as_list()} is outside the allowed {allowed.as_list()} (from {bounds_file})",
                file=file,
                entry=entry,
                field=f"{section}.{f.name}",
            )


def _parse_constants(table: Any, *, file: str) -> AgentConstants:
    names = table_fields(AgentConstants, table, file=file, entry=None, section="agent")
    values = {}
    for name in names:
        if name not in table:
            raise ConfigError("missing", file=file, field=f"agent.{name}")
        v = table[name]
        if not _is_number(v) or not math.isfinite(v) or v < 0:
            raise ConfigError(f"expected a finite number ≥ 0, got {v!r}", file=file, field=f"agent.{name}")
        values[name] = float(v)
    if values["grip_min_n"] > values["grip_max_n"]:
        raise ConfigError("grip_min_n > grip_max_n", file=file, field="agent.grip_min_n")
    if values["weight_estimate_error"] >= 1.0:
        raise ConfigError("must be < 1", file=file, field="agent.weight_estimate_error")
    return AgentConstants(**values)


def load_behaviours(path: str | Path | None = None) -> BehaviourLibrary:
    """Load the behaviour library (default ``scenarios/behaviours.toml``)."""
    path = Path(path) if path is not None else behaviours_file()
    file = str(path)
    data = read_toml(path)
    expected = {"arm", "agent", *PARAM_SECTIONS}
    unknown = sorted(set(data) - expected)
    if unknown:
        raise ConfigError(f"unknown section(s) {unknown}; allowed: {sorted(expected)}", file=file, field=unknown[0])
    for section in sorted(expected):
        if section not in data:
            raise ConfigError("missing section", file=file, field=section)
    sections = {
        name: parse_section(cls, data[name], file=file, entry=None, section=name) for name, cls in PARAM_SECTIONS.items()
    }
    arm = parse_section(ArmBounds, data["arm"], file=file, entry=None, section="arm")
    if arm.stiffness_n_per_m.lo <= 0 or arm.rot_stiffness_nm_per_rad.lo <= 0 or arm.damping_ratio.lo <= 0:
        raise ConfigError("arm stiffness and damping bounds must be > 0", file=file, field="arm")
    return BehaviourLibrary(arm=arm, agent=_parse_constants(data["agent"], file=file), source=file, **sections)

