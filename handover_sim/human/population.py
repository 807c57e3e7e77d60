"""Participants: explicit per-person profiles, and the population model they are drawn from.

``scenarios/population.toml`` is the population model (distributions of behaviour
tendencies and parameters); ``handover-sim participants draw`` samples it with a seed
into an explicit profile file (``scenarios/pilot.toml``, ``scenarios/study.toml``) that
is committed, so a participant is a fixed, readable set of numbers:

    [P01]                          exploration_style, pull_style (labels, informative)
    [P01.arm]                      stiffness_n_per_m, damping_ratio, rot_stiffness_nm_per_rad
    [P01.placement]                shoulder_offset_m (from the handover point), rest_offset_m
    [P01.tendencies]               p_touch_from_below, p_lateral_push, p_explore_again, p_pull
    [P01.reach] … [P01.give_up]    one [lo, hi] range per primitive parameter

Population model sampling (``draw_participants``): exploration and pull styles are
assigned by quota (largest remainder of count × weight, then shuffled) so that even a
4-person pilot contains the different kinds of people; within a style, every number is
drawn independently from its distribution. A parameter's person range is
``centre ± half_width`` (centre drawn per person), clipped into the library bounds.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from handover_sim import paths
from handover_sim.config import read_toml
from handover_sim.errors import ConfigError
from handover_sim.human.behaviours import (
    PARAM_SECTIONS,
    BehaviourLibrary,
    FirmGraspParams,
    GiveUpParams,
    HoldParams,
    LateralPushParams,
    Range,
    ReachParams,
    TouchFromBelowParams,
    UpwardPullParams,
    check_within,
    load_behaviours,
    table_fields,
    parse_section,
)

#: Names of the committed participant files under ``scenarios/``.
POPULATIONS: tuple[str, ...] = ("pilot", "study")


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


@dataclass(frozen=True, kw_only=True)
class ParticipantProfile:
    """One synthetic participant: arm, placement, tendencies and parameter ranges."""

    id: str
    #: Informative label of the exploration style drawn ("direct", "from_below", "from_side").
    exploration_style: str
    #: Informative label of the pull style drawn ("never", "gentle", "strong").
    pull_style: str
    arm: ArmParams
    placement: Placement
    tendencies: Tendencies
    reach: ReachParams
    firm_grasp: FirmGraspParams
    touch_from_below: TouchFromBelowParams
    lateral_push: LateralPushParams
    upward_pull: UpwardPullParams
    hold: HoldParams
    give_up: GiveUpParams
    #: The file this profile was loaded from.
    source: str = ""


# --------------------------------------------------------------------------- loading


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
    return {pid: _parse_profile(pid, table, file=str(path), library=library) for pid, table in data.items()}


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


_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
_TOP_KEYS = {"exploration_style", "pull_style", "arm", "placement", "tendencies", *PARAM_SECTIONS}


def _parse_profile(pid: str, table: Any, *, file: str, library: BehaviourLibrary) -> ParticipantProfile:
    if not _ID.match(pid):
        raise ConfigError("participant id must start with a letter (letters, digits, _ -)", file=file, entry=pid)
    if not isinstance(table, dict):
        raise ConfigError("expected a table", file=file, entry=pid)
    unknown = sorted(set(table) - _TOP_KEYS)
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown}; allowed: {sorted(_TOP_KEYS)}", file=file, entry=pid, field=unknown[0])
    for key in sorted(_TOP_KEYS):
        if key not in table:
            raise ConfigError("missing", file=file, entry=pid, field=key)
    for key in ("exploration_style", "pull_style"):
        if not isinstance(table[key], str):
            raise ConfigError(f"expected a string, got {table[key]!r}", file=file, entry=pid, field=key)

    arm = _parse_scalars(ArmParams, table["arm"], file=file, entry=pid, section="arm")
    for f in fields(arm):
        bounds: Range = getattr(library.arm, f.name)
        value = getattr(arm, f.name)
        if not bounds.lo <= value <= bounds.hi:
            raise ConfigError(
                f"{value} is outside the allowed {bounds.as_list()} (from {library.source})",
                file=file, entry=pid, field=f"arm.{f.name}",
            )
    placement = _parse_placement(table["placement"], file=file, entry=pid)
    tendencies = _parse_scalars(Tendencies, table["tendencies"], file=file, entry=pid, section="tendencies")
    for f in fields(tendencies):
        p = getattr(tendencies, f.name)
        if not 0.0 <= p <= 1.0:
            raise ConfigError(f"probability {p} is outside [0, 1]", file=file, entry=pid, field=f"tendencies.{f.name}")
    if tendencies.p_touch_from_below + tendencies.p_lateral_push > 1.0 + 1e-9:
        raise ConfigError(
            "p_touch_from_below + p_lateral_push must be ≤ 1",
            file=file, entry=pid, field="tendencies.p_lateral_push",
        )
    sections = {}
    for name, cls in PARAM_SECTIONS.items():
        params = parse_section(cls, table[name], file=file, entry=pid, section=name)
        check_within(params, getattr(library, name), file=file, entry=pid, section=name, bounds_file=library.source)
        sections[name] = params
    return ParticipantProfile(
        id=pid,
        exploration_style=table["exploration_style"],
        pull_style=table["pull_style"],
        arm=arm,
        placement=placement,
        tendencies=tendencies,
        source=file,
        **sections,
    )


def _parse_scalars(cls: type, table: Any, *, file: str, entry: str, section: str):
    names = table_fields(cls, table, file=file, entry=entry, section=section)
    values = {}
    for name in names:
        key = f"{section}.{name}"
        if name not in table:
            raise ConfigError("missing", file=file, entry=entry, field=key)
        v = table[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"expected a finite number, got {v!r}", file=file, entry=entry, field=key)
        values[name] = float(v)
    return cls(**values)


def _parse_placement(table: Any, *, file: str, entry: str) -> Placement:
    names = table_fields(Placement, table, file=file, entry=entry, section="placement")
    values = {}
    for name in names:
        key = f"placement.{name}"
        v = table.get(name)
        if not (
            isinstance(v, list) and len(v) == 3
            and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in v)
        ):
            raise ConfigError(f"expected [x, y, z] in m, got {v!r}", file=file, entry=entry, field=key)
        values[name] = tuple(float(c) for c in v)
    if values["shoulder_offset_m"][0] <= 0.0:
        raise ConfigError(
            "the participant must sit on the +x side of the handover point (facing the robot)",
            file=file, entry=entry, field="placement.shoulder_offset_m",
        )
    return Placement(**values)


# ------------------------------------------------------------------ population model


def population_file() -> Path:
    """The project's population model."""
    return paths.SCENARIOS / "population.toml"


def _check_dist(spec: Any, *, file: str, field: str) -> None:
    if not isinstance(spec, dict) or spec.get("dist") not in ("uniform", "normal", "fixed"):
        raise ConfigError(
            f"expected a distribution {{dist = 'uniform'|'normal'|'fixed', …}}, got {spec!r}", file=file, field=field
        )
    need = {"uniform": ("low", "high"), "normal": ("mean", "sd", "low", "high"), "fixed": ("value",)}[spec["dist"]]
    for key in need:
        v = spec.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"distribution needs a finite number '{key}', got {v!r}", file=file, field=field)
    extra = sorted(set(spec) - {"dist", *need})
    if extra:
        raise ConfigError(f"unknown key(s) {extra} for dist '{spec['dist']}'", file=file, field=field)
    if "low" in need and spec["low"] > spec["high"]:
        raise ConfigError("low > high", file=file, field=field)


def _sample(spec: dict[str, Any], rng: np.random.Generator) -> float:
    """One draw, rounded to the 4 decimals the profile file stores (so a drawn profile
    equals the profile read back from its file)."""
    kind = spec["dist"]
    if kind == "fixed":
        return _r(spec["value"])
    if kind == "uniform":
        return _r(rng.uniform(spec["low"], spec["high"]))
    return _r(np.clip(rng.normal(spec["mean"], spec["sd"]), spec["low"], spec["high"]))


def _r(v: float) -> float:
    return round(float(v), 4) + 0.0


@dataclass(frozen=True, kw_only=True)
class PopulationModel:
    """The parsed population model (kept as validated TOML tables: it is sampled, not used)."""

    source: str
    arm: dict[str, dict[str, Any]]
    placement: dict[str, Any]
    exploration_styles: list[dict[str, Any]]
    pull_styles: list[dict[str, Any]]
    #: section → field → {"centre": dist, "half_width": float}
    params: dict[str, dict[str, dict[str, Any]]]


def load_population(path: str | Path | None = None, *, library: BehaviourLibrary | None = None) -> PopulationModel:
    """Load and validate a population model (default ``scenarios/population.toml``)."""
    path = Path(path) if path is not None else population_file()
    file = str(path)
    library = library if library is not None else load_behaviours()
    data = read_toml(path)
    allowed = {"arm", "placement", "exploration_style", "pull_style", *PARAM_SECTIONS}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"unknown section(s) {unknown}; allowed: {sorted(allowed)}", file=file, field=unknown[0])
    for key in sorted(allowed):
        if key not in data:
            raise ConfigError("missing section", file=file, field=key)

    for f in fields(ArmParams):
        _check_dist(data["arm"].get(f.name), file=file, field=f"arm.{f.name}")
    placement = data["placement"]
    for name in ("shoulder_offset_m",):
        dists = placement.get(name)
        if not (isinstance(dists, list) and len(dists) == 3):
            raise ConfigError("expected three distributions [x, y, z]", file=file, field=f"placement.{name}")
        for i, d in enumerate(dists):
            _check_dist(d, file=file, field=f"placement.{name}[{i}]")
    rest = placement.get("rest_offset_m")
    if not (isinstance(rest, list) and len(rest) == 3 and all(isinstance(c, (int, float)) for c in rest)):
        raise ConfigError("expected [x, y, z] in m", file=file, field="placement.rest_offset_m")

    tendency_names = {f.name for f in fields(Tendencies)}
    styles = {}
    for kind, owned in (("exploration_style", {"p_touch_from_below", "p_lateral_push", "p_explore_again"}),
                        ("pull_style", {"p_pull"})):
        entries = data[kind]
        if not isinstance(entries, list) or not entries:
            raise ConfigError("expected an array of tables [[…]]", file=file, field=kind)
        for i, entry in enumerate(entries):
            where = f"{kind}[{i}]"
            if not isinstance(entry.get("name"), str):
                raise ConfigError("missing 'name'", file=file, field=where)
            w = entry.get("weight")
            if isinstance(w, bool) or not isinstance(w, (int, float)) or w <= 0:
                raise ConfigError(f"weight must be > 0, got {w!r}", file=file, entry=entry["name"], field=f"{where}.weight")
            for key in owned:
                _check_dist(entry.get(key), file=file, field=f"{where}.{key}")
            for key, value in entry.items():
                if key in ("name", "weight") or key in owned:
                    continue
                if key in tendency_names:
                    raise ConfigError(f"'{key}' belongs to the other style kind", file=file, field=f"{where}.{key}")
                section, _, param = key.partition(".")
                if section not in PARAM_SECTIONS or param not in {f.name for f in fields(PARAM_SECTIONS[section])}:
                    raise ConfigError(f"unknown override '{key}' (use 'section.field')", file=file, field=f"{where}.{key}")
                _check_dist(value, file=file, field=f"{where}.{key}")
        styles[kind] = entries

    params: dict[str, dict[str, dict[str, Any]]] = {}
    for section, cls in PARAM_SECTIONS.items():
        table = data[section]
        params[section] = {}
        for f in fields(cls):
            where = f"{section}.{f.name}"
            spec = table.get(f.name)
            if not isinstance(spec, dict) or "centre" not in spec or "half_width" not in spec:
                raise ConfigError("expected {centre = <distribution>, half_width = <number>}", file=file, field=where)
            _check_dist(spec["centre"], file=file, field=f"{where}.centre")
            hw = spec["half_width"]
            if isinstance(hw, bool) or not isinstance(hw, (int, float)) or hw < 0:
                raise ConfigError(f"half_width must be ≥ 0, got {hw!r}", file=file, field=f"{where}.half_width")
            params[section][f.name] = spec
        extra = sorted(set(table) - {f.name for f in fields(cls)})
        if extra:
            raise ConfigError(f"unknown key(s) {extra}", file=file, field=f"{section}.{extra[0]}")
    return PopulationModel(
        source=file,
        arm=data["arm"],
        placement=placement,
        exploration_styles=styles["exploration_style"],
        pull_styles=styles["pull_style"],
        params=params,
    )


def _quota(styles: list[dict[str, Any]], count: int, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Style per person: count × weight by largest remainder, then shuffled."""
    weights = np.array([s["weight"] for s in styles], dtype=float)
    exact = count * weights / weights.sum()
    n = np.floor(exact).astype(int)
    order = np.argsort(-(exact - n), kind="stable")
    for i in order[: count - int(n.sum())]:
        n[i] += 1
    assigned = [styles[i] for i in range(len(styles)) for _ in range(n[i])]
    return [assigned[i] for i in rng.permutation(count)]


def draw_participants(
    model: PopulationModel, *, count: int, prefix: str, seed: int, library: BehaviourLibrary | None = None
) -> dict[str, ParticipantProfile]:
    """Sample ``count`` explicit profiles ``<prefix>01`` … from the population model."""
    if count < 1:
        raise ConfigError(f"count must be ≥ 1, got {count}")
    library = library if library is not None else load_behaviours()
    rng = np.random.default_rng(seed)
    explore = _quota(model.exploration_styles, count, rng)
    pull = _quota(model.pull_styles, count, rng)
    width = max(2, len(str(count)))
    profiles = {}
    for i in range(count):
        pid = f"{prefix}{i + 1:0{width}d}"
        overrides = {k: v for style in (explore[i], pull[i]) for k, v in style.items() if "." in k}
        arm = ArmParams(**{f.name: _sample(model.arm[f.name], rng) for f in fields(ArmParams)})
        arm = ArmParams(**{
            f.name: float(np.clip(getattr(arm, f.name), getattr(library.arm, f.name).lo, getattr(library.arm, f.name).hi))
            for f in fields(ArmParams)
        })
        placement = Placement(
            shoulder_offset_m=tuple(_sample(d, rng) for d in model.placement["shoulder_offset_m"]),
            rest_offset_m=tuple(float(c) for c in model.placement["rest_offset_m"]),
        )
        p_tfb = _sample(explore[i]["p_touch_from_below"], rng)
        p_lat = _sample(explore[i]["p_lateral_push"], rng)
        total = p_tfb + p_lat
        if total > 1.0:
            p_tfb, p_lat = _r(p_tfb / total), _r(p_lat / total)
        tendencies = Tendencies(
            p_touch_from_below=p_tfb,
            p_lateral_push=p_lat,
            p_explore_again=float(np.clip(_sample(explore[i]["p_explore_again"], rng), 0, 1)),
            p_pull=float(np.clip(_sample(pull[i]["p_pull"], rng), 0, 1)),
        )
        sections = {}
        for section, cls in PARAM_SECTIONS.items():
            values = {}
            for f in fields(cls):
                spec = model.params[section][f.name]
                centre_dist = overrides.get(f"{section}.{f.name}", spec["centre"])
                centre = _sample(centre_dist, rng)
                bounds: Range = getattr(getattr(library, section), f.name)
                lo = _r(np.clip(centre - spec["half_width"], bounds.lo, bounds.hi))
                hi = _r(np.clip(centre + spec["half_width"], bounds.lo, bounds.hi))
                values[f.name] = Range(lo=lo, hi=hi)
            sections[section] = cls(**values)
        profiles[pid] = ParticipantProfile(
            id=pid,
            exploration_style=explore[i]["name"],
            pull_style=pull[i]["name"],
            arm=arm,
            placement=placement,
            tendencies=tendencies,
            **sections,
        )
    return profiles


# ------------------------------------------------------------------------- writing


def _num(v: float) -> str:
    return repr(_r(v))


def profiles_to_toml(profiles: dict[str, ParticipantProfile], *, header: str) -> str:
    """Explicit profile file text (read back by ``load_participants``)."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    for pid, p in profiles.items():
        lines += ["", "", f"[{pid}]", f'exploration_style = "{p.exploration_style}"', f'pull_style = "{p.pull_style}"']
        lines += ["", f"[{pid}.arm]"] + [f"{f.name} = {_num(getattr(p.arm, f.name))}" for f in fields(p.arm)]
        lines += ["", f"[{pid}.placement]"] + [
            f"{f.name} = [{', '.join(_num(c) for c in getattr(p.placement, f.name))}]" for f in fields(p.placement)
        ]
        lines += ["", f"[{pid}.tendencies]"] + [
            f"{f.name} = {_num(getattr(p.tendencies, f.name))}" for f in fields(p.tendencies)
        ]
        for section in PARAM_SECTIONS:
            params = getattr(p, section)
            lines += ["", f"[{pid}.{section}]"] + [
                f"{f.name} = [{_num(getattr(params, f.name).lo)}, {_num(getattr(params, f.name).hi)}]"
                for f in fields(params)
            ]
    return "\n".join(lines) + "\n"
