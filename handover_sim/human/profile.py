"""Participants: explicit per-person profiles (``scenarios/pilot.toml``,
``scenarios/study.toml`` or a user's file), drawn from the population model
(`handover_sim.human.population`) and committed, so a participant is a fixed, readable
set of numbers. Schema of a participant file::

    [P01]                          exploration_style, pull_style (labels, informative)
    [P01.arm]                      stiffness_n_per_m, damping_ratio, rot_stiffness_nm_per_rad
    [P01.placement]                shoulder_offset_m (from the handover point), rest_offset_m
    [P01.tendencies]               p_touch_from_below, p_lateral_push, p_explore_again, p_pull
    [P01.reach] … [P01.give_up]    one [lo, hi] range per primitive parameter (one section
                                   per registered primitive, handover_sim/human/primitives/)

Every range must lie inside the behaviour library's bounds
(`handover_sim.human.behaviours`); errors name the file, the participant and the field.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from handover_sim import paths
from handover_sim.config import build_config, check, read_toml
from handover_sim.errors import ConfigError
from handover_sim.human.behaviours import (
    BehaviourLibrary,
    Sections,
    _Sections,
    check_within,
    load_behaviours,
    param_sections,
    parse_sections,
    require_keys,
)

#: Names of the committed participant files under ``scenarios/``.
POPULATIONS: tuple[str, ...] = ("pilot", "study")

#: Farthest a participant's shoulder may be from the handover point (m). The hand's
#: slides reach 0.9 m toward the robot from a rest 0.2 m in front of the shoulder
#: (assets/human_hand.xml), and a person seated or standing at the robot sits within an
#: arm's length (≈ 0.7 m) of where they take the object; 1 m leaves room for the reach
#: and refuses a shoulder meters away (the hand could never get to the object).
MAX_SHOULDER_DISTANCE_M = 1.0

#: A participant id: starts with a letter; letters, digits, ``_`` and ``-`` (a TOML bare
#: key, a file and a result-row name without quoting).
PARTICIPANT_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")


@dataclass(frozen=True, kw_only=True)
class ArmParams:
    """A participant's arm impedance."""

    #: Translational stiffness K_h (N/m).
    stiffness_n_per_m: float
    #: Damping over critical (dimensionless).
    damping_ratio: float
    #: Wrist stiffness (N·m/rad).
    rot_stiffness_nm_per_rad: float


@dataclass(frozen=True, kw_only=True)
class Placement:
    """Where the participant sits/stands, relative to the handover point (world axes)."""

    #: Shoulder (arm base) minus the handover point (m); the robot is on the −x side.
    shoulder_offset_m: tuple[float, float, float]
    #: Hand rest position minus the shoulder (m).
    rest_offset_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        check(self.shoulder_offset_m[0] > 0.0, "shoulder_offset_m",
              "the participant must sit on the +x side of the handover point (facing the robot)")
        distance = math.dist(self.shoulder_offset_m, (0.0, 0.0, 0.0))
        check(distance <= MAX_SHOULDER_DISTANCE_M, "shoulder_offset_m",
              f"the shoulder is {distance:.3g} m from the handover point; allowed ≤ {MAX_SHOULDER_DISTANCE_M} m "
              "(the hand must reach the object)")
        rest = math.dist(self.rest_offset_m, (0.0, 0.0, 0.0))
        check(rest <= MAX_SHOULDER_DISTANCE_M, "rest_offset_m",
              f"puts the resting hand {rest:.3g} m from the shoulder; allowed ≤ {MAX_SHOULDER_DISTANCE_M} m (an arm's "
              "length: the hand starts from there)")


@dataclass(frozen=True, kw_only=True)
class Tendencies:
    """Behaviour probabilities of a participant."""

    #: P(first exploration is a touch from below) before grasping.
    p_touch_from_below: float
    #: P(first exploration is a lateral push); 1 − both = grasp directly.
    p_lateral_push: float
    #: P(another exploration after one), up to three in a trial.
    p_explore_again: float
    #: P(pull up) at the end of each still hold in a grasp.
    p_pull: float

    def __post_init__(self) -> None:
        for f in fields(self):
            p = getattr(self, f.name)
            check(0.0 <= p <= 1.0, f.name, f"probability {p} is outside [0, 1]")
        check(self.p_touch_from_below + self.p_lateral_push <= 1.0 + 1e-9, "p_lateral_push",
              "p_touch_from_below + p_lateral_push must be ≤ 1")


@dataclass(frozen=True, kw_only=True)
class ParticipantProfile(_Sections):
    """One synthetic participant: arm, placement, tendencies and the person's range of
    every primitive parameter (``profile.firm_grasp`` …, or ``profile.params[name]``)."""

    id: str
    #: Informative label of the exploration style drawn ("direct", "from_below", "from_side").
    exploration_style: str
    #: Informative label of the pull style drawn ("never", "gentle", "strong").
    pull_style: str
    arm: ArmParams
    placement: Placement
    tendencies: Tendencies
    #: Primitive name → this person's Params, in registry order.
    params: Sections
    #: The file this profile was loaded from.
    source: str = ""

    def with_params(self, **sections: Any) -> "ParticipantProfile":
        """This profile with some primitive sections replaced (``reach=ReachParams(…)``)."""
        unknown = sorted(set(sections) - set(self.params))
        if unknown:
            raise ValueError(f"unknown primitive section(s) {unknown}")
        return replace(self, params=Sections({**self.params, **sections}))


def participants_file(name_or_path: str | Path) -> Path:
    """``"pilot"``/``"study"`` → ``scenarios/<name>.toml``; anything else is a path."""
    if isinstance(name_or_path, str) and name_or_path in POPULATIONS:
        return paths.SCENARIOS / f"{name_or_path}.toml"
    return Path(name_or_path)


def load_participants(
    name_or_path: str | Path = "study", *, library: BehaviourLibrary | None = None
) -> dict[str, ParticipantProfile]:
    """All profiles of a participant file (``study``, ``pilot`` or a path), by id.

    Every profile is validated against the behaviour library (ranges inside the
    library's bounds); errors name the file, the participant and the field.
    """
    path = participants_file(name_or_path)
    library = library if library is not None else load_behaviours()
    data = read_toml(path)
    if not data:
        raise ConfigError("no participants", file=path)
    return {pid: parse_profile(pid, table, file=str(path), library=library) for pid, table in data.items()}


def get_participant(
    participant_id: str, *, population: str | Path = "study", library: BehaviourLibrary | None = None
) -> ParticipantProfile:
    """One profile by id; an unknown id raises with the list of valid ids."""
    profiles = load_participants(population, library=library)
    if participant_id not in profiles:
        raise ConfigError(
            f"unknown participant {participant_id!r}; valid: {sorted(profiles)}",
            file=participants_file(population),
        )
    return profiles[participant_id]


_FIXED_KEYS = ("exploration_style", "pull_style", "arm", "placement", "tendencies")


def parse_profile(pid: str, table: Any, *, file: str, library: BehaviourLibrary) -> ParticipantProfile:
    """One participant's table → `ParticipantProfile`, checked against ``library``."""
    if not PARTICIPANT_ID.match(pid):
        raise ConfigError("participant id must start with a letter (letters, digits, _ -)", file=file, entry=pid)
    if not isinstance(table, dict):
        raise ConfigError("expected a table", file=file, entry=pid)
    sections = param_sections()
    allowed = {*_FIXED_KEYS, *sections}
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown}; allowed: {sorted(allowed)}", file=file, entry=pid, field=unknown[0])
    for key in _FIXED_KEYS:
        if key not in table:
            raise ConfigError("missing", file=file, entry=pid, field=key)
    for key in ("exploration_style", "pull_style"):
        if not isinstance(table[key], str):
            raise ConfigError(f"expected a string, got {table[key]!r}", file=file, entry=pid, field=key)

    def build(cls: type, section: str) -> Any:
        require_keys(cls, table[section], file=file, entry=pid, section=section)
        return build_config(cls, table[section], file=file, entry=pid, prefix=section)

    arm = build(ArmParams, "arm")
    for f in fields(arm):
        bounds = getattr(library.arm, f.name)
        value = getattr(arm, f.name)
        if not bounds.lo <= value <= bounds.hi:
            raise ConfigError(
                f"{value} is outside the allowed {bounds.as_list()} (from {library.source})",
                file=file, entry=pid, field=f"arm.{f.name}",
            )
    placement = build(Placement, "placement")
    tendencies = build(Tendencies, "tendencies")
    params = parse_sections(table, file=file, entry=pid)
    for name, p in params.items():
        check_within(p, library.params[name], file=file, entry=pid, section=name, bounds_file=library.source)
    return ParticipantProfile(
        id=pid,
        exploration_style=table["exploration_style"],
        pull_style=table["pull_style"],
        arm=arm,
        placement=placement,
        tendencies=tendencies,
        params=params,
        source=file,
    )
