"""Experiment definitions (experiments/*.toml): the experiment and its settings. The
trial's own settings and identity (`TrialSettings`, `TrialSpec`) are the trial's
(`handover_sim.trial.spec`, re-exported here); the plan an experiment expands to
(assignment, seeds, trial jobs) is `handover_sim.experiment.plan`.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, Mapping

from handover_sim import paths
from handover_sim.config import build_config, check, read_toml
from handover_sim.errors import ConfigError
from handover_sim.experiment.overrides import apply_overrides
from handover_sim.robot.scene import grasp_rotations
from handover_sim.robot.settings import RobotSettings
from handover_sim.robot.start_pose import StartPoseRange, unreachable_points
from handover_sim.sensing.config import SensingConfig, sensing_from_table
from handover_sim.trial.spec import WALL_LIMIT_S, TrialSettings, TrialSpec

__all__ = ["ExperimentConfig", "Pairing", "ResolvedNames", "TrialSettings", "TrialSpec", "at_override",
           "check_start_pose", "experiment_path", "experiment_from_table", "load_experiment", "locate",
           "resolve_names"]

#: How the trials of different methods share their random draws: "common" — for a
#: participant × object every method meets the same human draw (behaviour plan and
#: every drawn parameter), robot start pose and sensor noise (paired comparisons);
#: "independent" — each trial's seed includes its method (the paper protocol's plan).
Pairing = Literal["common", "independent"]

@dataclass(frozen=True, kw_only=True)
class ExperimentConfig:
    """A protocol: participants × objects × methods, with a master seed."""

    name: str
    #: "study", "pilot" or a path to a participants file.
    population: str
    #: Participant ids, or empty for every participant of the population.
    participants: tuple[str, ...] = ()
    #: Object names/paths, or empty for the whole catalogue.
    objects: tuple[str, ...] = ()
    objects_per_participant: int
    participants_per_object: int
    methods: tuple[str, ...]
    master_seed: int
    #: Diagnostic release policies (e.g. "oracle", which reads the ground-truth label) run
    #: beside the methods, outside the design's method blocks, each under the draw of the
    #: methods' trials: one trial per participant × object with "common" pairing, one per
    #: method trial (its seed) with "independent". Adding one changes no method's trial.
    diagnostics: tuple[str, ...] = ()
    behaviour: str | None = None
    trial: TrialSettings = field(default_factory=TrialSettings)
    #: `[robot]`: gripper latency, wrist reach, operational box.
    robot: RobotSettings = field(default_factory=RobotSettings)
    #: `[sensing]`: F/T noise and faults, observer gain, camera.
    sensing: SensingConfig = field(default_factory=SensingConfig)
    #: `[policy.<method>]`: overrides of each method's policy file, by method as written.
    policy: Mapping[str, Any] = field(default_factory=dict)
    #: Default "common" (paired trials); experiments/paper.toml keeps "independent".
    pairing: Pairing = "common"
    #: The file it was loaded from (for error messages and the run folder).
    source: str | None = None

    def __post_init__(self) -> None:
        check(bool(self.name.strip()), "name", "must be a non-empty string")
        check(bool(self.population.strip()), "population", 'must be "study", "pilot" or a participants file path')
        for name in ("objects_per_participant", "participants_per_object"):
            check(getattr(self, name) >= 1, name, f"must be a positive integer, got {getattr(self, name)}")
        check(self.master_seed >= 0, "master_seed", f"must be a non-negative integer, got {self.master_seed}")
        check(bool(self.methods), "methods", "must be a non-empty list of policy names or paths")
        for name in ("participants", "objects", "methods", "diagnostics"):
            values = getattr(self, name)
            twice = sorted({v for v in values if values.count(v) > 1})
            check(not twice, name, f"lists {', '.join(repr(v) for v in twice)} twice; each may appear once")
            check(all(v.strip() for v in values), name, "holds an empty name")
        both = sorted(set(self.methods) & set(self.diagnostics))
        check(not both, "diagnostics", f"lists {', '.join(repr(v) for v in both)}, which `methods` lists too; "
              "a policy is either a compared method or a diagnostic")

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data.pop("source")
        if self.trial.wall_limit_s == WALL_LIMIT_S:  # the definitions of earlier runs had no such key
            data["trial"].pop("wall_limit_s")
        return data


def experiment_path(name_or_path: str | Path) -> Path:
    """`experiments/<name>.toml` for a bare name, else the path itself."""
    text = str(name_or_path)
    if text.endswith(".toml") or "/" in text:
        return Path(text)
    return paths.EXPERIMENTS / f"{text}.toml"


def _all_or_names(data: dict[str, Any], key: str, *, file: Path) -> None:
    """``"all"`` (or absent) → () = every one; an explicit empty list is refused."""
    value = data.get(key, "all")
    if value == "all":
        data[key] = ()
    elif isinstance(value, list) and not value:
        raise ConfigError(f'is an empty list; write "all" for every {key[:-1]}, or name at least one',
                          file=file, field=key)
    elif isinstance(value, str):
        raise ConfigError(f'must be "all" or a list of names, got {value!r}', file=file, field=key)


def load_experiment(name_or_path: str | Path, overrides: Mapping[str, Any] | None = None) -> ExperimentConfig:
    """Parse and validate an experiment file (names resolved later by `resolve_names`),
    with `overrides` (dotted keys, `--set KEY=VALUE`) applied onto its table first; an
    error in an overridden value is located as ``--set KEY``."""
    file = experiment_path(name_or_path)
    if not file.is_file():
        known = ", ".join(sorted(p.stem for p in paths.EXPERIMENTS.glob("*.toml")))
        what = "is not a file" if file.exists() else "experiment file not found"
        raise ConfigError(f"{what} (known experiments: {known})", file=file)
    return experiment_from_table(read_toml(file), file, overrides)


def at_override(err: ConfigError, overrides: Mapping[str, Any] | None) -> ConfigError:
    """`err` located as ``--set KEY`` when its field is (in) an overridden key."""
    field_name = err.field or ""
    for key in overrides or ():
        if field_name and (field_name == key or field_name.startswith(key + ".") or key.startswith(field_name + ".")):
            return ConfigError(err.message, entry=err.entry, field=f"--set {key}")
    table = field_name.rpartition(".")[0]
    for key in overrides or ():  # a check of two fields of one table, one of them set
        if table and key.rpartition(".")[0] == table:
            return ConfigError(f"{field_name}: {err.message}", entry=err.entry, field=f"--set {key}")
    return err


def experiment_from_table(table: Mapping[str, Any], file: str | Path,
                          overrides: Mapping[str, Any] | None = None) -> ExperimentConfig:
    """An experiment from its TOML table as if read from `file` (relative paths in it
    are found from that file's folder), `overrides` applied first."""
    file = Path(file)
    try:
        data = apply_overrides(table, overrides or {}, file=str(file))
        if "source" in data:
            raise ConfigError("unknown field; the file's own path is recorded by itself", file=file, field="source")
        for key in ("participants", "objects"):
            _all_or_names(data, key, file=file)
        trial = data.get("trial")
        if isinstance(trial, Mapping) and "workspace_half_extent_m" in trial:
            # Files written before [robot] existed keep working: the operational box is a
            # robot setting now, read from [trial] where [robot] does not give it.
            robot = data.get("robot", {})
            if isinstance(robot, Mapping) and "workspace_half_extent_m" in robot:
                raise ConfigError("given twice: write it once, as [robot] workspace_half_extent_m", file=file,
                                  field="trial.workspace_half_extent_m")
            trial = dict(trial)
            data["robot"] = {**(robot if isinstance(robot, Mapping) else {}),
                             "workspace_half_extent_m": trial.pop("workspace_half_extent_m")}
            data["trial"] = trial
        sensing = sensing_from_table(data.pop("sensing", {}), file=file)
        policy = data.pop("policy", {})
        config = build_config(ExperimentConfig, {**data, "source": str(file)}, file=file)
        config = replace(config, sensing=sensing, policy=_policy_overrides(policy, config, file=file))
    except ConfigError as err:
        raise at_override(err, overrides) from None
    return config


def _policy_overrides(policy: Any, config: ExperimentConfig, *, file: Path) -> dict[str, dict[str, Any]]:
    """`[policy.<method>]` tables: each for a method the experiment runs, validated by
    building that method's policy config with it."""
    from handover_sim.policy.loading import load_policy_config

    if not isinstance(policy, Mapping):
        raise ConfigError(f"expected [policy.<method>] tables, got {policy!r}", file=file, field="policy")
    out = {}
    for method, table in policy.items():
        if method not in (*config.methods, *config.diagnostics):
            raise ConfigError(f"sets method {method!r}, which this experiment does not run; it runs: "
                              f"{', '.join((*config.methods, *config.diagnostics))}", file=file, field=f"policy.{method}")
        if not isinstance(table, Mapping):
            raise ConfigError(f"expected a table of {method}'s policy fields, got {table!r}", file=file,
                              field=f"policy.{method}")
        load_policy_config(locate(method, str(file)), table, override_file=file, override_prefix=f"policy.{method}")
        out[method] = dict(table)
    return out


def _is_path(text: str) -> bool:
    return text.lower().endswith(".toml") or "/" in text or ".toml:" in text.lower()


def locate(text: str, source: str | None) -> str:
    """A path written in an experiment file, resolved from that file's folder (names,
    absolute paths and ``module:Class`` unchanged)."""
    if source is None or not _is_path(text) or Path(text).expanduser().is_absolute():
        return text
    return str(Path(source).resolve().parent / text)


@dataclass(frozen=True)
class ResolvedNames:
    """Names as written (trial ids and seeds come from these) and where each is found."""

    participants: tuple[str, ...]
    objects: tuple[str, ...]
    methods: tuple[str, ...]
    #: Population, object and method paths resolved from the experiment file's folder.
    located: dict[str, str] = field(default_factory=dict)
    #: Diagnostic policies (names as written), run beside the methods.
    diagnostics: tuple[str, ...] = ()

    def at(self, name: str) -> str:
        return self.located.get(name, name)


def resolve_names(config: ExperimentConfig) -> ResolvedNames:
    """Check every participant, object, method and behaviour exists; expand "all"."""
    from handover_sim.human.behaviours import OVERRIDES
    from handover_sim.human.profile import load_participants
    from handover_sim.objects import get_object, load_catalog
    from handover_sim.policy import load_policy

    file = config.source
    located = {name: locate(name, file)
               for name in (config.population, *config.objects, *config.methods, *config.diagnostics)}
    try:
        people = load_participants(located[config.population])
    except ConfigError as err:
        raise ConfigError(str(err), file=file, field="population") from None
    participants = config.participants or tuple(people)
    for pid in participants:
        if pid not in people:
            raise ConfigError(f"unknown participant '{pid}' in population '{config.population}'; "
                              f"known: {', '.join(people)}", file=file, field="participants")
    objects = config.objects or tuple(load_catalog())
    specs = []
    for name in objects:
        try:
            specs.append(get_object(located.get(name, name)))
        except ConfigError as err:
            raise ConfigError(str(err), file=file, field="objects") from None
    for key in ("methods", "diagnostics"):
        for method in getattr(config, key):
            try:
                policy = load_policy(located[method], config.policy.get(method), override_file=file,
                                     override_prefix=f"policy.{method}")
            except ConfigError as err:
                if (err.field or "").startswith("policy."):
                    raise
                raise ConfigError(str(err), file=file, field=key) from None
            if key == "methods" and policy.uses_ground_truth:
                raise ConfigError(f"{method!r} reads the ground truth (a diagnostic, not a compared method); "
                                  "list it under `diagnostics`", file=file, field="methods")
    if config.behaviour is not None and config.behaviour not in OVERRIDES:
        raise ConfigError(f"unknown behaviour '{config.behaviour}'; known: {', '.join(OVERRIDES)}",
                          file=file, field="behaviour")
    check_start_pose(config.trial.start_pose, {(o.grasp.approach, o.grasp.yaw_deg) for o in specs}, file=file)
    return ResolvedNames(participants, objects, config.methods,
                         located={k: v for k, v in located.items() if k != v}, diagnostics=config.diagnostics)


def check_start_pose(box: StartPoseRange, grasps: set[tuple[str, float]], *, file: str | None = None) -> None:
    """Refuse a start-pose box the arm cannot reach (IK at its centre and corners) for
    any of the grasps (approach side, yaw) the experiment's objects are held with."""
    for approach, yaw in sorted(grasps):
        missed = _unreachable(box, approach, yaw)
        if missed:
            raise ConfigError(
                f"the robot cannot reach {len(missed)} of the 9 centre and corner points of the start-pose box "
                f"(centre {list(box.center_m)} m, half extents {list(box.half_extent_m)} m) with a grasp from "
                f"{approach} (yaw {yaw:g}°), e.g. {[round(float(v), 3) for v in missed[0]]}; the default box is "
                f"centred at {list(StartPoseRange().center_m)} m", file=file, field="trial.start_pose")



@functools.lru_cache(maxsize=64)
def _unreachable(box: StartPoseRange, approach: str, yaw: float) -> tuple:
    return tuple(unreachable_points(box, grasp_rotations(approach, yaw)[0]))
