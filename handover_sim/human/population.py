"""The population model participants are drawn from, and the profile files it writes.

``scenarios/population.toml`` is the population model (distributions of behaviour
tendencies and parameters); ``handover-sim participants draw`` samples it with a seed
into an explicit profile file (`handover_sim.human.profile`: ``scenarios/pilot.toml``,
``scenarios/study.toml``) that is committed. Schema (also in the file's header)::

    [arm]                  one distribution per ArmParams field
    [placement]            shoulder_offset_m: three distributions (x, y, z), from the
                           handover point; rest_offset_m: fixed [x, y, z] from the shoulder
    [[exploration_style]]  name, weight, p_touch_from_below, p_lateral_push, p_explore_again
    [[pull_style]]         name, weight, p_pull, and optional overrides "section.field" of
                           a parameter's centre distribution
    [<primitive>]          per parameter {centre = <distribution>, half_width = <number>}
    distribution           {dist = "uniform", low, high} | {dist = "normal", mean, sd,
                           low, high} (truncated to [low, high]) | {dist = "fixed", value}

Every distribution must stay inside its parameter's allowed values (the arm and the
centres inside the behaviour library's bounds, probabilities in [0, 1], the shoulder on
the +x side within `MAX_SHOULDER_DISTANCE_M`): a model that could draw anything else is
refused at load, nothing is clipped at draw time.

Sampling (``draw_participants``): exploration and pull styles are assigned by quota
(largest remainder of count × weight, then shuffled) so that even a 4-person pilot
contains the different kinds of people; within a style, every number is drawn
independently from its distribution. A parameter's person range is
``centre ± half_width`` (centre drawn per person), its edges clipped into the library
bounds (a person near a bound has a narrower range).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np

from handover_sim import paths
from handover_sim.config import build_config, check, read_toml
from handover_sim.errors import ConfigError
from handover_sim.human.behaviours import BehaviourLibrary, Sections, load_behaviours, param_sections, section_optional
from handover_sim.human.profile import (
    MAX_SHOULDER_DISTANCE_M,
    PARTICIPANT_ID,
    ArmParams,
    ParticipantProfile,
    Placement,
    Tendencies,
)
from handover_sim.human.range import Range

_NEEDS = {"uniform": ("low", "high"), "normal": ("mean", "sd", "low", "high"), "fixed": ("value",)}


@dataclass(frozen=True, kw_only=True)
class Dist:
    """One distribution of the population model."""

    dist: Literal["uniform", "normal", "fixed"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    sd: float | None = None
    value: float | None = None

    def __post_init__(self) -> None:
        need = _NEEDS[self.dist]
        for key in need:
            check(getattr(self, key) is not None, key, f"distribution '{self.dist}' needs a finite number '{key}'")
        extra = [f.name for f in fields(self) if f.name != "dist" and f.name not in need and getattr(self, f.name) is not None]
        check(not extra, extra[0] if extra else "dist", f"unknown key(s) {extra} for dist '{self.dist}'; "
                                                       f"allowed: {['dist', *need]}")
        if "low" in need:
            check(self.low <= self.high, "low", f"low {self.low} > high {self.high}")
        if self.dist == "normal":
            check(self.sd >= 0.0, "sd", f"sd must be ≥ 0, got {self.sd}")

    @property
    def support(self) -> tuple[float, float]:
        """Smallest and largest value a draw can take."""
        return (self.value, self.value) if self.dist == "fixed" else (self.low, self.high)


def population_file() -> Path:
    """The project's population model."""
    return paths.SCENARIOS / "population.toml"


def check_prefix(prefix: Any) -> None:
    """A participant id prefix must make valid ids (``<prefix>01`` …)."""
    if not isinstance(prefix, str) or not PARTICIPANT_ID.match(f"{prefix}01"):
        raise ConfigError(f"prefix {prefix!r} does not make valid participant ids: an id starts with a letter "
                          "and has only letters, digits, _ and -", field="prefix")


def _dist(spec: Any, *, file: str, field: str, within: tuple[float, float] | None = None) -> Dist:
    """A validated distribution whose support lies in ``within`` (allowed [lo, hi])."""
    d = build_config(Dist, spec, file=file, prefix=field) if isinstance(spec, dict) else None
    if d is None:
        raise ConfigError(f"expected a distribution {{dist = 'uniform'|'normal'|'fixed', …}}, got {spec!r}",
                          file=file, field=field)
    lo, hi = d.support
    if within is not None and not (within[0] <= lo and hi <= within[1]):
        raise ConfigError(f"draws in [{lo}, {hi}], outside the allowed [{within[0]}, {within[1]}]",
                          file=file, field=field)
    return d


def _sample(spec: Dist, rng: np.random.Generator) -> float:
    """One draw, rounded to the 4 decimals the profile file stores (so a drawn profile
    equals the profile read back from its file)."""
    if spec.dist == "fixed":
        return _r(spec.value)
    if spec.dist == "uniform":
        return _r(rng.uniform(spec.low, spec.high))
    return _r(np.clip(rng.normal(spec.mean, spec.sd), spec.low, spec.high))


def _r(v: float) -> float:
    return round(float(v), 4) + 0.0


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True, kw_only=True)
class PopulationModel:
    """The parsed population model (validated; it is sampled, not used in trials)."""

    source: str
    arm: dict[str, Dist]
    #: shoulder_offset_m: three Dist; rest_offset_m: three numbers.
    placement: dict[str, Any]
    #: [{"name", "weight", tendency → Dist, "section.field" → Dist}, …]
    exploration_styles: list[dict[str, Any]]
    pull_styles: list[dict[str, Any]]
    #: section → field → {"centre": Dist, "half_width": float}
    params: dict[str, dict[str, dict[str, Any]]]


def _table(data: dict[str, Any], key: str, file: str) -> dict[str, Any]:
    if not isinstance(data[key], dict):
        raise ConfigError(f"expected a table, got {data[key]!r}", file=file, field=key)
    return data[key]


def load_population(path: str | Path | None = None, *, library: BehaviourLibrary | None = None) -> PopulationModel:
    """Load and validate a population model (default ``scenarios/population.toml``)."""
    path = Path(path) if path is not None else population_file()
    library = library if library is not None else load_behaviours()
    return parse_population(read_toml(path), file=str(path), library=library)


def parse_population(data: Any, *, file: str, library: BehaviourLibrary) -> PopulationModel:
    """A population model's TOML table → `PopulationModel` (errors name ``file``)."""
    if not isinstance(data, dict):
        raise ConfigError("expected a table", file=file)
    sections = param_sections()
    allowed = {"arm", "placement", "exploration_style", "pull_style", *sections}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"unknown section(s) {unknown}; allowed: {sorted(allowed)}", file=file, field=unknown[0])
    optional = {n for n, c in sections.items() if section_optional(c)}
    for key in sorted(allowed - optional):
        if key not in data:
            raise ConfigError("missing section", file=file, field=key)
    arm = _parse_arm(_table(data, "arm", file), file=file, library=library)
    placement = _parse_placement(_table(data, "placement", file), file=file)
    styles = {kind: _parse_styles(data[kind], kind, owned, file=file, library=library, sections=sections)
              for kind, owned in (("exploration_style", ("p_touch_from_below", "p_lateral_push", "p_explore_again")),
                                  ("pull_style", ("p_pull",)))}
    params = {section: _parse_params(_table(data, section, file), section, cls, file=file, library=library)
              for section, cls in sections.items() if section in data}  # absent: the primitive's defaults
    return PopulationModel(source=file, arm=arm, placement=placement, exploration_styles=styles["exploration_style"],
                           pull_styles=styles["pull_style"], params=params)


def _only_keys(table: dict[str, Any], names: list[str], *, file: str, prefix: str) -> None:
    """Refuse a key of ``table`` (the section ``prefix``) not among ``names``."""
    extra = sorted(set(table) - set(names))
    if extra:
        raise ConfigError(f"unknown key(s) {extra}; allowed: {names}", file=file, field=f"{prefix}.{extra[0]}")


def _parse_arm(table: dict[str, Any], *, file: str, library: BehaviourLibrary) -> dict[str, Any]:
    """``[arm]``: a distribution per `ArmParams` field, within the library's bounds."""
    names = [f.name for f in fields(ArmParams)]
    _only_keys(table, names, file=file, prefix="arm")
    return {name: _dist(table.get(name), file=file, field=f"arm.{name}",
                        within=tuple(getattr(library.arm, name).as_list())) for name in names}


def _parse_placement(table: dict[str, Any], *, file: str) -> dict[str, Any]:
    """``[placement]``: the shoulder's offset distributions (x > 0, within reach of the
    handover point) and the hand's rest offset."""
    _only_keys(table, [f.name for f in fields(Placement)], file=file, prefix="placement")
    dists = table.get("shoulder_offset_m")
    if not (isinstance(dists, list) and len(dists) == 3):
        raise ConfigError("expected three distributions [x, y, z]", file=file, field="placement.shoulder_offset_m")
    limit = MAX_SHOULDER_DISTANCE_M
    shoulder = [_dist(d, file=file, field=f"placement.shoulder_offset_m[{i}]", within=(-limit, limit))
                for i, d in enumerate(dists)]
    if shoulder[0].support[0] <= 0.0:
        raise ConfigError("x must be > 0: the participant sits on the +x side of the handover point",
                          file=file, field="placement.shoulder_offset_m[0]")
    farthest = math.sqrt(sum(max(abs(v) for v in d.support) ** 2 for d in shoulder))
    if farthest > limit:
        raise ConfigError(f"can place the shoulder {farthest:.3g} m from the handover point; allowed ≤ {limit} m",
                          file=file, field="placement.shoulder_offset_m")
    rest = table.get("rest_offset_m")
    if not (isinstance(rest, list) and len(rest) == 3 and all(_number(c) for c in rest)):
        raise ConfigError(f"expected [x, y, z] in m, got {rest!r}", file=file, field="placement.rest_offset_m")
    if math.dist(rest, (0.0, 0.0, 0.0)) > limit:
        raise ConfigError(f"puts the resting hand {math.dist(rest, (0.0, 0.0, 0.0)):.3g} m from the shoulder; "
                          f"allowed ≤ {limit} m (an arm's length: the hand starts from there)", file=file,
                          field="placement.rest_offset_m")
    return {"shoulder_offset_m": shoulder, "rest_offset_m": rest}


def _parse_styles(entries: Any, kind: str, owned: tuple[str, ...], *, file: str, library: BehaviourLibrary,
                  sections: dict[str, type]) -> list[dict[str, Any]]:
    """``[[exploration_style]]`` / ``[[pull_style]]``: named, weighted styles, each with
    the tendencies its kind ``owned`` and overrides ``section.field`` of the primitives'
    parameters."""
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise ConfigError("expected an array of tables [[…]]", file=file, field=kind)
    tendency_names = {f.name for f in fields(Tendencies)}
    parsed = []
    for i, entry in enumerate(entries):
        where = f"{kind}[{i}]"
        if not isinstance(entry.get("name"), str):
            raise ConfigError("missing 'name' (a string)", file=file, field=where)
        w = entry.get("weight")
        if not _number(w) or w <= 0:
            raise ConfigError(f"weight must be a number > 0, got {w!r}", file=file, entry=entry["name"],
                              field=f"{where}.weight")
        style = {"name": entry["name"], "weight": w}
        for key in owned:
            style[key] = _dist(entry.get(key), file=file, field=f"{where}.{key}", within=(0.0, 1.0))
        for key, value in entry.items():
            if key in ("name", "weight") or key in owned:
                continue
            if key in tendency_names:
                raise ConfigError(f"'{key}' belongs to the other style kind", file=file, field=f"{where}.{key}")
            section, _, param = key.partition(".")
            if section not in sections or param not in {f.name for f in fields(sections[section])}:
                raise ConfigError(f"unknown override '{key}' (use 'section.field')", file=file, field=f"{where}.{key}")
            bounds = getattr(library.params[section], param)
            style[key] = _dist(value, file=file, field=f"{where}.{key}", within=(bounds.lo, bounds.hi))
        parsed.append(style)
    return parsed


def _parse_params(table: dict[str, Any], section: str, cls: type, *, file: str,
                  library: BehaviourLibrary) -> dict[str, dict[str, Any]]:
    """One primitive's section: per field, a distribution of the person's sub-range
    centre (within the library's bounds) and its half width."""
    names = [f.name for f in fields(cls)]
    _only_keys(table, names, file=file, prefix=section)
    out = {}
    for name in names:
        where = f"{section}.{name}"
        spec = table.get(name)
        if not isinstance(spec, dict) or set(spec) != {"centre", "half_width"}:
            raise ConfigError(f"expected {{centre = <distribution>, half_width = <number>}}, got {spec!r}",
                              file=file, field=where)
        bounds = getattr(library.params[section], name)
        centre = _dist(spec["centre"], file=file, field=f"{where}.centre", within=(bounds.lo, bounds.hi))
        hw = spec["half_width"]
        if not _number(hw) or hw < 0:
            raise ConfigError(f"half_width must be a number ≥ 0, got {hw!r}", file=file, field=f"{where}.half_width")
        out[name] = {"centre": centre, "half_width": hw}
    return out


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
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ConfigError(f"count must be an integer ≥ 1, got {count!r}", field="count")
    check_prefix(prefix)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be an integer ≥ 0, got {seed!r}", field="seed")
    library = library if library is not None else load_behaviours()
    rng = np.random.default_rng(seed)
    explore = _quota(model.exploration_styles, count, rng)
    pull = _quota(model.pull_styles, count, rng)
    width = max(2, len(str(count)))
    profiles = {}
    for i in range(count):
        pid = f"{prefix}{i + 1:0{width}d}"
        overrides = {k: v for style in (explore[i], pull[i]) for k, v in style.items() if "." in k}
        # Every distribution's support lies inside the allowed values (checked at load):
        # nothing drawn is clipped but a person's range at the library's bounds.
        arm = ArmParams(**{f.name: _sample(model.arm[f.name], rng) for f in fields(ArmParams)})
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
            p_explore_again=_sample(explore[i]["p_explore_again"], rng),
            p_pull=_sample(pull[i]["p_pull"], rng),
        )
        sections = {}
        for section, cls in param_sections().items():
            if section not in model.params:
                sections[section] = cls()  # an optional section left out: the defaults
                continue
            values = {}
            for f in fields(cls):
                spec = model.params[section][f.name]
                centre_dist = overrides.get(f"{section}.{f.name}", spec["centre"])
                centre = _sample(centre_dist, rng)
                bounds: Range = getattr(library.params[section], f.name)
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
            params=Sections(sections),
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
        for section in p.params:
            params = getattr(p, section)
            lines += ["", f"[{pid}.{section}]"] + [
                f"{f.name} = [{_num(getattr(params, f.name).lo)}, {_num(getattr(params, f.name).hi)}]"
                for f in fields(params)
            ]
    return "\n".join(lines) + "\n"
