"""The behaviour library of the synthetic human receiver, as data (docs/human.md §2).

``scenarios/behaviours.toml`` is the *library*: for every primitive (registered in
`handover_sim.human.primitives`, one file each with its parameters dataclass) the
bounds of its parameters, plus the arm's bounds and the agent's fixed constants. A
participant profile (`handover_sim.human.profile`) gives its own sub-range of every
parameter with the same dataclasses, and each trial draws one value per parameter from
the person's range (uniformly), so `Range` is the one value type of both files.

Schema::

    [arm]                     stiffness_n_per_m, damping_ratio, rot_stiffness_nm_per_rad: [lo, hi]
    [agent]                   AgentConstants below: one number ≥ 0 each
    [<primitive>]             one [lo, hi] (or a bare number v = [v, v]) per field of its
                              Params (reach, firm_grasp, … in handover_sim/human/primitives/)

Primitive names (``BEHAVIOURS``) and the ones that can be forced for a whole trial
(``HumanAgent(..., behaviour=NAME)``, ``OVERRIDES``) come from the registry.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any, Mapping, TypeVar

from handover_sim import paths
from handover_sim.config import build_config, check, read_toml
from handover_sim.errors import ConfigError
from handover_sim.physics import STEP_RATE_HZ, steps_per_period
import handover_sim.human.primitives as _registry
from handover_sim.human.primitives import param_sections
from handover_sim.human.range import Range

__all__ = ["BEHAVIOURS", "OVERRIDES", "AgentConstants", "ArmBounds", "BehaviourLibrary", "Range",
           "behaviours_file", "load_behaviours", "param_sections"]


def __getattr__(name: str):
    # BEHAVIOURS, OVERRIDES and PARAM_SECTIONS follow the primitive registry.
    if name in ("BEHAVIOURS", "OVERRIDES"):
        return getattr(_registry, name)
    if name == "PARAM_SECTIONS":
        return param_sections()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def behaviours_file() -> Path:
    """The project's behaviour library."""
    return paths.SCENARIOS / "behaviours.toml"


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
    #: How often the person senses and re-plans (Hz): the agent's command (impedance
    #: target, pad forces) is held between updates while the hand's impedance acts at
    #: the physics rate. Must divide the physics rate. A file without it gets 200 Hz.
    update_rate_hz: float = 200.0

    def __post_init__(self) -> None:
        for f in fields(self):
            check(getattr(self, f.name) >= 0.0, f.name, f"expected a finite number ≥ 0, got {getattr(self, f.name)!r}")
        check(self.grip_min_n <= self.grip_max_n, "grip_min_n", "grip_min_n > grip_max_n")
        check(self.weight_estimate_error < 1.0, "weight_estimate_error", "must be < 1")
        check(steps_per_period(self.update_rate_hz) is not None, "update_rate_hz",
              f"must divide the {STEP_RATE_HZ:g} Hz physics rate (e.g. 1000, 500, 200, 100 Hz), "
              f"got {self.update_rate_hz!r}")

    @property
    def update_period_steps(self) -> int:
        """Physics steps per update of the agent."""
        return steps_per_period(self.update_rate_hz)


class Sections(Mapping):
    """An immutable, hashable mapping primitive name → its Params (registry order)."""

    def __init__(self, items: Any = ()) -> None:
        self._items = dict(items)

    def __getitem__(self, name: str) -> Any:
        return self._items[name]

    def __iter__(self):
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(tuple(self._items.items()))

    def __repr__(self) -> str:
        return f"Sections({self._items!r})"


class _Sections:
    """Attribute access to the per-primitive parameter sections (``x.firm_grasp``)."""

    params: Sections

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name == "params":
            raise AttributeError(name)
        try:
            return self.params[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no attribute or primitive section {name!r}") from None


@dataclass(frozen=True, kw_only=True)
class BehaviourLibrary(_Sections):
    """The bounds of every primitive's parameters (``library.firm_grasp`` …, or
    ``library.params[name]``), the arm's bounds and the agent constants."""

    arm: ArmBounds
    agent: AgentConstants
    #: Primitive name → its Params with the allowed bounds, in registry order.
    params: Sections
    #: The file this library was loaded from.
    source: str = ""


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


def require_keys(cls: type, table: Any, *, file: str, entry: str | None, section: str) -> None:
    """``table`` is a table with only ``cls``'s fields and every required one
    (``build_config`` then converts it; this names a missing field exactly)."""
    table_fields(cls, table, file=file, entry=entry, section=section)
    for f in fields(cls):
        if f.name not in table and f.default is MISSING and f.default_factory is MISSING:
            raise ConfigError("missing", file=file, entry=entry, field=f"{section}.{f.name}")


def section_optional(cls: type) -> bool:
    """A section may be left out when every field of its dataclass has a default."""
    return all(f.default is not MISSING or f.default_factory is not MISSING for f in fields(cls))


def parse_section(cls: type[T], table: Any, *, file: str, entry: str | None, section: str) -> T:
    """Build the dataclass ``cls`` whose fields are all ``Range`` from a TOML table."""
    require_keys(cls, table, file=file, entry=entry, section=section)
    values = {}
    for name in (f.name for f in fields(cls)):
        if name not in table:
            continue  # a field with a default
        key = f"{section}.{name}"
        values[name] = parse_range(table[name], file=file, entry=entry, field=key)
        if values[name].lo < 0.0:
            raise ConfigError(f"must be ≥ 0, got {table[name]!r}", file=file, entry=entry, field=key)
    return cls(**values)


def parse_sections(data: dict[str, Any], *, file: str, entry: str | None) -> Sections:
    """Every registered primitive's section of ``data`` (a library or a profile table),
    in registry order; an optional section left out takes its defaults."""
    out = {}
    for name, cls in param_sections().items():
        if name not in data:
            if not section_optional(cls):
                raise ConfigError("missing section", file=file, entry=entry, field=name)
            out[name] = cls()
            continue
        out[name] = parse_section(cls, data[name], file=file, entry=entry, section=name)
    return Sections(out)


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


def load_behaviours(path: str | Path | None = None) -> BehaviourLibrary:
    """Load the behaviour library (default ``scenarios/behaviours.toml``)."""
    path = Path(path) if path is not None else behaviours_file()
    file = str(path)
    data = read_toml(path)
    sections = param_sections()
    expected = {"arm", "agent", *sections}
    unknown = sorted(set(data) - expected)
    if unknown:
        raise ConfigError(f"unknown section(s) {unknown}; allowed: {sorted(expected)}", file=file, field=unknown[0])
    for section in sorted({"arm", "agent"} | {n for n, c in sections.items() if not section_optional(c)}):
        if section not in data:
            raise ConfigError("missing section", file=file, field=section)
    params = parse_sections(data, file=file, entry=None)
    arm = parse_section(ArmBounds, data["arm"], file=file, entry=None, section="arm")
    if arm.stiffness_n_per_m.lo <= 0 or arm.rot_stiffness_nm_per_rad.lo <= 0 or arm.damping_ratio.lo <= 0:
        raise ConfigError("arm stiffness and damping bounds must be > 0", file=file, field="arm")
    require_keys(AgentConstants, data["agent"], file=file, entry=None, section="agent")
    agent = build_config(AgentConstants, data["agent"], file=file, prefix="agent")
    return BehaviourLibrary(arm=arm, agent=agent, params=params, source=file)
