"""Sensitivity sweeps: one base experiment run at every point of a grid (or a zip) of
axes, all trials into one store, each row carrying its point's axis values.

A sweep file:

    name = "demo"
    experiment = "smoke"          # base experiment: a name in experiments/ or a path
                                  # (relative paths: from the sweep file's folder, else
                                  # from the project root)
    combine = "grid"              # every combination; "zip": the i-th value of each axis;
                                  # "each": one axis at a time, the others at the base
                                  # experiment's values (axes with `cross = true` are
                                  # crossed with every point instead)
    population_model = "scenarios/population.toml"   # optional (this is the default)
    # cohort_seed = 5             # the seed of population.* axes' cohorts (needed with
                                  # such axes unless a cohort_seed axis gives the seeds)
    limit = 6                     # optional: the first N trials of each point's plan (the
                                  # plan is participant by participant: for quick checks;
                                  # reduce a protocol with [set] participants/objects)
    [set]                         # optional: --set keys applied to every point
    "trial.max_duration_s" = 20.0
    [[axis]]
    key = "policy.force_thr.release_force_n"      # any --set key of the experiment
    values = [1.0, 2.0]
    [[axis]]
    key = "cohort_seed"           # participants redrawn from the population model
    values = [1, 2, 3]
    [[axis]]
    key = "population.lateral_push.force_n.centre.low"   # a key into the model
    values = [1.0, 2.0]

Arrays of tables of the population model are addressed by their `name`:
`population.exploration_style.direct.weight`. A redrawn cohort has the count and id
prefix of the base experiment's population and is written to `DIR/cohorts/`; every
point's resolved experiment is written to `DIR/points/<point>.toml`, so one point can
be rerun alone with `handover-sim protocol DIR/points/<point>.toml` (its whole plan). Every point is
built and validated (experiment, cohort, names, assignment) before the first trial. A
trial two points plan with the same content runs once (`sweep_share.py`).
"""

from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from handover_sim import paths
from handover_sim.config import read_toml
from handover_sim.errors import ConfigError
from handover_sim.experiment.overrides import apply_overrides
from handover_sim.experiment.plan import plan
from handover_sim.experiment.protocol import ExperimentConfig, experiment_path, resolve_names
from handover_sim.trial.spec import TrialSpec
from handover_sim.experiment.protocol import experiment_from_table as table_experiment
from handover_sim.experiment.sweep_cohort import check_unchanged, draw_cohort
from handover_sim.experiment.toml_text import dumps

SWEEP_FILE = "sweep.json"
COHORT_SEED = "cohort_seed"
POPULATION_PREFIX = "population."
_KEYS = {"name", "experiment", "combine", "population_model", "cohort_seed", "limit", "set", "axis"}
_AXIS_KEYS = {"key", "values", "cross"}
_DOTTED = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*(\.[A-Za-z_][A-Za-z0-9_-]*)*$")


@dataclass(frozen=True)
class Axis:
    key: str
    values: tuple[Any, ...]
    #: With combine = "each": crossed with every point (e.g. cohort seeds).
    cross: bool = False

    @property
    def kind(self) -> str:
        if self.key == COHORT_SEED:
            return "cohort_seed"
        return "population" if self.key.startswith(POPULATION_PREFIX) else "experiment"


@dataclass(frozen=True)
class SweepConfig:
    name: str
    source: Path
    experiment: Path
    combine: str
    axes: tuple[Axis, ...]
    population_model: Path
    cohort_seed: int | None = None
    limit: int | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "experiment": str(self.experiment), "combine": self.combine,
                "axes": [{"key": a.key, "values": list(a.values), "cross": a.cross} for a in self.axes],
                "population_model": str(self.population_model), "cohort_seed": self.cohort_seed,
                "limit": self.limit, "set": dict(self.overrides)}


@dataclass(frozen=True)
class Point:
    id: str
    index: int
    #: axis key → value, in the sweep file's axis order.
    axes: Mapping[str, Any]


@dataclass(frozen=True)
class PreparedPoint:
    point: Point
    config: ExperimentConfig
    specs: tuple[TrialSpec, ...]
    experiment_file: Path
    cohort_file: Path | None


# ------------------------------------------------------------------------- parsing


def _flatten(table: Mapping[str, Any], prefix: str = "", *, file: Path | None = None) -> dict[str, Any]:
    """`{"trial": {"max_duration_s": 1}}` → `{"trial.max_duration_s": 1}` (quoted dotted keys
    too); a key given both ways (`"trial.max_duration_s"` and `[set.trial]`) is an error."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        full = f"{prefix}.{key}" if prefix else key
        flat = _flatten(value, full, file=file) if isinstance(value, dict) else {full: value}
        for k, v in flat.items():
            if k in out:
                raise ConfigError(f"gives {k!r} twice (as a quoted dotted key and in a sub-table: "
                                  f"{json.dumps(out[k])} and {json.dumps(v)}); give it once", file=file,
                                  field=f"set.{k}")
            out[k] = v
    return out


def _same_value(value: Any) -> str:
    """A value as the experiment sees it: 1 and 1.0 are one number (TOML floats and ints
    build the same float setting)."""
    def normal(v: Any) -> Any:
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
        return [normal(x) for x in v] if isinstance(v, list) else v

    return json.dumps(normal(value), sort_keys=True)


def _kind_of(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    return "list" if isinstance(value, list) else type(value).__name__


def _parse_axis(i: int, table: Any, *, file: Path) -> Axis:
    where = f"axis[{i}]"
    if not isinstance(table, dict):
        raise ConfigError("expected a table [[axis]] with key and values", file=file, field=where)
    unknown = sorted(set(table) - _AXIS_KEYS)
    if unknown:
        raise ConfigError(f"unknown field(s) {unknown}; allowed: {sorted(_AXIS_KEYS)}", file=file, field=where)
    key = table.get("key")
    if not isinstance(key, str) or not _DOTTED.match(key):
        raise ConfigError(f"expected a dotted key (a --set key, 'cohort_seed' or 'population.<key>'), got {key!r}",
                          file=file, field=f"{where}.key")
    values = table.get("values")
    if not isinstance(values, list) or not values:
        raise ConfigError("expected a non-empty list of values", file=file, entry=key, field=f"{where}.values")
    texts = [_same_value(v) for v in values]
    dup = next(((v, texts.index(t)) for i, (v, t) in enumerate(zip(values, texts)) if texts.index(t) != i), None)
    if dup is not None:
        raise ConfigError(f"lists the value {dup[0]!r} twice (the same as {values[dup[1]]!r})", file=file, entry=key,
                          field=f"{where}.values")
    kinds = {_kind_of(v) for v in values}
    if len(kinds) > 1 or kinds & {"dict"}:
        raise ConfigError(f"values must all be numbers, all strings, all booleans or all lists, got {values!r}",
                          file=file, entry=key, field=f"{where}.values")
    if key == COHORT_SEED and not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in values):
        raise ConfigError(f"cohort seeds must be non-negative integers, got {values!r}", file=file, entry=key,
                          field=f"{where}.values")
    cross = table.get("cross", False)
    if not isinstance(cross, bool):
        raise ConfigError(f"expected true or false, got {cross!r}", file=file, entry=key, field=f"{where}.cross")
    return Axis(key=key, values=tuple(values), cross=cross)


def _resolve(text: str, *, base: Path, file: Path, field_name: str) -> Path:
    """A path from the sweep file: absolute, or relative to the sweep file's folder,
    else to the project root (so `scenarios/population.toml` works from experiments/)."""
    path = Path(text)
    candidates = [path] if path.is_absolute() else [(base / path).resolve(), (paths.ROOT / path).resolve()]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ConfigError(f"file not found (looked for {' and '.join(map(str, candidates))})", file=file,
                      field=field_name)


def load_sweep(path: str | Path) -> SweepConfig:
    """Parse and validate a sweep file (the points are checked by `prepare_points`)."""
    file = Path(path)
    data = read_toml(file)
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ConfigError(f"unknown field(s) {unknown}; allowed: {sorted(_KEYS)}", file=file, field=unknown[0])
    for key in ("name", "experiment", "axis"):
        if key not in data:
            raise ConfigError("missing field", file=file, field=key)
    if not isinstance(data["name"], str) or not data["name"]:
        raise ConfigError("must be a non-empty string", file=file, field="name")
    experiment = data["experiment"]
    if not isinstance(experiment, str) or not experiment:
        raise ConfigError("must be an experiment name (e.g. smoke) or a path", file=file, field="experiment")
    is_path = experiment.endswith(".toml") or "/" in experiment
    experiment_file = (_resolve(experiment, base=file.parent, file=file, field_name="experiment") if is_path
                       else experiment_path(experiment))
    if not experiment_file.is_file():
        known = ", ".join(sorted(p.stem for p in paths.EXPERIMENTS.glob("*.toml")))
        raise ConfigError(f"experiment not found: {experiment_file} (known experiments: {known})", file=file,
                          field="experiment")
    combine = data.get("combine", "grid")
    if combine not in ("grid", "zip", "each"):
        raise ConfigError(f"expected one of ['grid', 'zip', 'each'], got {combine!r}", file=file, field="combine")
    raw_axes = data["axis"]
    if not isinstance(raw_axes, list) or not raw_axes:
        raise ConfigError("expected at least one [[axis]] table", file=file, field="axis")
    axes = tuple(_parse_axis(i, t, file=file) for i, t in enumerate(raw_axes))
    keys = [a.key for a in axes]
    dup = next((k for k in keys if keys.count(k) > 1), None)
    if dup:
        raise ConfigError(f"two axes have the key {dup!r}", file=file, field="axis")
    crossed = next((a.key for a in axes if a.cross), None)
    if crossed and combine != "each":
        raise ConfigError(f"cross = true is for combine = \"each\" (a {combine} already combines every axis)",
                          file=file, entry=crossed, field="axis")
    if combine == "zip" and len({len(a.values) for a in axes}) > 1:
        lengths = ", ".join(f"{a.key}: {len(a.values)}" for a in axes)
        raise ConfigError(f"combine = \"zip\" needs axes of the same length, got {lengths}", file=file, field="axis")
    overrides = data.get("set", {})
    if not isinstance(overrides, dict):
        raise ConfigError("expected a table of --set keys", file=file, field="set")
    overrides = _flatten(overrides, file=file)
    for key in overrides:
        if key in keys:
            raise ConfigError(f"{key!r} is both an axis and set for every point", file=file, field=f"set.{key}")
        if key == COHORT_SEED or key.startswith(POPULATION_PREFIX):
            raise ConfigError(f"{key!r} cannot be set for every point (use an axis, or 'cohort_seed' at the top)",
                              file=file, field=f"set.{key}")
    cohort_axes = [a for a in axes if a.kind != "experiment"]
    if cohort_axes and ("population" in keys or "population" in overrides):
        raise ConfigError("a redrawn cohort replaces the experiment's population: do not also set 'population'",
                          file=file, field="axis")
    seed = data.get("cohort_seed")
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"must be a non-negative integer, got {seed!r}", file=file, field="cohort_seed")
        if not any(a.kind == "population" for a in axes) or COHORT_SEED in keys:
            raise ConfigError("is the seed of population.* axes' cohorts: give it only with such axes and no "
                              "cohort_seed axis", file=file, field="cohort_seed")
    elif any(a.kind == "population" for a in axes) and COHORT_SEED not in keys:
        raise ConfigError("population.* axes redraw the cohort: give its seed (cohort_seed = N at the top, or a "
                          "cohort_seed axis)", file=file, field="cohort_seed")
    limit = data.get("limit")
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        raise ConfigError(f"must be a positive integer (trials per point), got {limit!r}", file=file, field="limit")
    model = data.get("population_model")
    if model is not None and (not isinstance(model, str) or not model):
        raise ConfigError("must be a path to a population model TOML", file=file, field="population_model")
    model_file = (_resolve(model, base=file.parent, file=file, field_name="population_model") if model
                  else paths.SCENARIOS / "population.toml")
    return SweepConfig(name=data["name"], source=file, experiment=experiment_file, combine=combine, axes=axes,
                       population_model=model_file, cohort_seed=seed, limit=limit, overrides=overrides)


def point_count(sweep: SweepConfig) -> int:
    """How many points `expand` gives, without making them."""
    sizes = [len(a.values) for a in sweep.axes]
    if sweep.combine == "zip":
        return sizes[0]
    if sweep.combine == "grid":
        return math.prod(sizes)
    crossed = math.prod(len(a.values) for a in sweep.axes if a.cross)
    return max(sum(len(a.values) for a in sweep.axes if not a.cross), 1) * crossed


def expand(sweep: SweepConfig) -> list[Point]:
    """The sweep's points in order: a grid varies the last axis fastest; "each" runs the
    axes one after another (crossed axes fastest)."""
    keys = [a.key for a in sweep.axes]
    if sweep.combine == "zip":
        combos = [dict(zip(keys, c)) for c in zip(*(a.values for a in sweep.axes))]
    elif sweep.combine == "grid":
        combos = [dict(zip(keys, c)) for c in itertools.product(*(a.values for a in sweep.axes))]
    else:
        crossed = [a for a in sweep.axes if a.cross]
        tails = [dict(zip([a.key for a in crossed], c)) for c in itertools.product(*(a.values for a in crossed))]
        single = [a for a in sweep.axes if not a.cross]
        combos = [{a.key: v, **t} for a in single for v in a.values for t in tails] if single else tails
    width = max(3, len(str(len(combos) - 1)))
    return [Point(id=f"p{i:0{width}d}", index=i, axes=combo) for i, combo in enumerate(combos)]


# ----------------------------------------------------------------- building points


def experiment_from_table(table: Mapping[str, Any], file: str | Path, *,
                          source: str | Path | None = None) -> ExperimentConfig:
    """A point's experiment from its TOML table: the table is written to `file` (the
    point's record, rerunnable with `handover-sim protocol FILE`) and validated by the
    experiment loader as if read from `source` (the base experiment file, default
    `file`), so relative paths in it are found from that file's folder."""
    file = Path(file)
    file.parent.mkdir(parents=True, exist_ok=True)
    file.write_text(dumps(table), encoding="utf-8")
    return table_experiment(table, source or file)


def _prepare_point(sweep: SweepConfig, base: dict[str, Any], point: Point, directory: Path, resume: bool) -> tuple[
        ExperimentConfig, list[TrialSpec], Path, Path | None]:
    exp_axes = {k: v for k, v in point.axes.items() if k != COHORT_SEED and not k.startswith(POPULATION_PREFIX)}
    table = apply_overrides(base, {**sweep.overrides, **exp_axes}, file=str(sweep.source))
    cohort = None
    seed = point.axes.get(COHORT_SEED, sweep.cohort_seed)
    model_overrides = {k[len(POPULATION_PREFIX):]: v for k, v in point.axes.items() if k.startswith(POPULATION_PREFIX)}
    if seed is not None or model_overrides:
        cohort = draw_cohort(sweep_name=sweep.name, point_id=point.id, population=str(table.get("population", "")),
                             experiment_file=sweep.experiment, model_file=sweep.population_model, seed=int(seed),
                             model_overrides=model_overrides, directory=directory, resume=resume)
        table["population"] = str(cohort)
    experiment_file = directory / "points" / f"{point.id}.toml"
    check_unchanged(experiment_file, dumps(table), resume=resume)
    config = experiment_from_table(table, experiment_file, source=sweep.experiment)
    specs = plan(config, resolve_names(config))
    return config, specs[: sweep.limit] if sweep.limit else specs, experiment_file, cohort


def prepare_points(sweep: SweepConfig, directory: str | Path, *, resume: bool = False) -> list[PreparedPoint]:
    """Build and validate every point (files under `directory`), before any trial runs.

    Trial ids become `<point>/<participant>/<object>/<method>` and plan indices run on
    across points, so the trials of all points form one plan. With `resume`, a point
    file that exists with other content is refused (the folder's trials came from it).
    """
    directory = Path(directory)
    base = read_toml(sweep.experiment)
    prepared: list[PreparedPoint] = []
    offset = 0
    for point in expand(sweep):
        try:
            config, specs, experiment_file, cohort = _prepare_point(sweep, base, point, directory, resume)
        except ConfigError as err:
            where = ", ".join(f"{k} = {json.dumps(v)}" for k, v in point.axes.items())
            field_name = err.field
            if err.file and "cohorts" in Path(err.file).parts and field_name:
                field_name = f"population.{field_name}"
            raise ConfigError(f"{err.message} (in {err.file})" if err.file else err.message, file=sweep.source,
                              entry=f"point {point.id} ({where})", field=field_name) from None
        specs = [replace(s, trial_id=f"{point.id}/{s.trial_id}", plan_index=offset + i) for i, s in enumerate(specs)]
        offset += len(specs)
        prepared.append(PreparedPoint(point, config, tuple(specs), experiment_file, cohort))
    return prepared


# ------------------------------------------------------------------- the folder


def axis_column(key: str) -> str:
    """The results-table column of an axis."""
    return f"axis.{key}"


def is_sweep_folder(directory: str | Path) -> bool:
    return (Path(directory) / SWEEP_FILE).is_file()


def read_sweep_metadata(directory: str | Path) -> dict[str, Any]:
    return json.loads((Path(directory) / SWEEP_FILE).read_text())


__all__ = ["Axis", "Point", "PreparedPoint", "SweepConfig", "axis_column", "expand", "experiment_from_table",
           "is_sweep_folder", "load_sweep", "point_count", "prepare_points", "read_sweep_metadata"]
