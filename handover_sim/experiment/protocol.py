"""Experiment definitions (experiments/*.toml): the experiment, its trial settings, and
the identity of one trial (`TrialSpec`). The plan an experiment expands to (assignment,
seeds, trial jobs) is `handover_sim.experiment.plan`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from handover_sim import paths
from handover_sim.config import read_toml
from handover_sim.errors import ConfigError
from handover_sim.robot.start_pose import StartPoseRange

@dataclass(frozen=True, kw_only=True)
class TrialSettings:
    """How each trial runs (shared by all trials of an experiment)."""

    #: Hard cap on a trial's simulated time after the start (s).
    max_duration_s: float = 45.0
    #: Simulated time after the release before the outcome is judged (s); DESIGN: 1 s.
    settle_after_release_s: float = 1.0
    #: Robot start-pose box (TCP, robot base frame).
    start_pose: StartPoseRange = field(default_factory=StartPoseRange)
    #: The robot's operational range: r_d is kept in this box around the start-pose
    #: centre (half extents, m). The paper guided participants back by voice when
    #: their hand left the robot's operational range; the robot itself never leaves it.
    workspace_half_extent_m: tuple[float, float, float] = (0.15, 0.20, 0.15)

    def __post_init__(self) -> None:
        if len(self.workspace_half_extent_m) != 3 or not all(h > 0 for h in self.workspace_half_extent_m):
            raise ConfigError("needs 3 positive half extents (m)", field="trial.workspace_half_extent_m")
        for name in ("max_duration_s", "settle_after_release_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"must be a positive number of seconds, got {value!r}", field=f"trial.{name}")


@dataclass(frozen=True, kw_only=True)
class TrialSpec:
    """One trial: who, what, with which method, and its seed."""

    #: Unique within an experiment: "<participant>/<object>/<method>".
    trial_id: str
    experiment: str
    participant: str
    #: Population the participant comes from: "study", "pilot" or a file path.
    population: str
    object: str
    method: str
    #: Position in the participant's session (0-based, across method blocks).
    session_order: int
    #: Global position in the plan (0-based); results are sorted by it.
    plan_index: int
    seed: int
    #: Force one behaviour for the whole trial (testing); None = the profile's mix.
    behaviour: str | None = None
    settings: TrialSettings = field(default_factory=TrialSettings)

    def to_row(self) -> dict[str, Any]:
        """Flat columns for the results table."""
        row = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "settings"}
        row["behaviour_override"] = row.pop("behaviour")
        return row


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
    behaviour: str | None = None
    trial: TrialSettings = field(default_factory=TrialSettings)
    #: The file it was loaded from (for error messages and the run folder).
    source: str | None = None

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data.pop("source")
        return data


def experiment_path(name_or_path: str | Path) -> Path:
    """`experiments/<name>.toml` for a bare name, else the path itself."""
    text = str(name_or_path)
    if text.endswith(".toml") or "/" in text:
        return Path(text)
    return paths.EXPERIMENTS / f"{text}.toml"


def _names(value: Any, *, file: Path, field_name: str) -> tuple[str, ...]:
    if value == "all":
        return ()
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError('must be "all" or a list of names', file=file, field=field_name)
    if len(set(value)) != len(value):
        raise ConfigError("lists a name twice", file=file, field=field_name)
    return tuple(value)


def _positive_int(data: dict[str, Any], key: str, *, file: Path) -> int:
    value = data.get(key)
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ConfigError(f"must be a positive integer, got {value!r}", file=file, field=key)
    return value


_KEYS = {"name", "population", "participants", "objects", "objects_per_participant",
         "participants_per_object", "methods", "master_seed", "behaviour", "trial"}
_TRIAL_KEYS = {"max_duration_s", "settle_after_release_s", "start_pose", "workspace_half_extent_m"}


def load_experiment(name_or_path: str | Path) -> ExperimentConfig:
    """Parse and validate an experiment file (names resolved later by `validate`)."""
    file = experiment_path(name_or_path)
    if not file.is_file():
        known = ", ".join(sorted(p.stem for p in paths.EXPERIMENTS.glob("*.toml")))
        raise ConfigError(f"experiment file not found (known experiments: {known})", file=file)
    data = read_toml(file)
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ConfigError(f"unknown field(s) {unknown}; allowed: {sorted(_KEYS)}", file=file)
    for key in ("name", "population", "methods", "master_seed"):
        if key not in data:
            raise ConfigError("missing field", file=file, field=key)
    methods = data["methods"]
    if not isinstance(methods, list) or not methods or not all(isinstance(m, str) for m in methods):
        raise ConfigError("must be a non-empty list of policy names or paths", file=file, field="methods")
    if not isinstance(data["master_seed"], int) or data["master_seed"] < 0:
        raise ConfigError("must be a non-negative integer", file=file, field="master_seed")
    trial_table = data.get("trial", {})
    unknown = sorted(set(trial_table) - _TRIAL_KEYS)
    if unknown:
        raise ConfigError(f"unknown field(s) {unknown}; allowed: {sorted(_TRIAL_KEYS)}", file=file, field="trial")
    try:
        start = trial_table.get("start_pose", {})
        trial = TrialSettings(
            **{k: (tuple(v) if isinstance(v, list) else v) for k, v in trial_table.items() if k != "start_pose"},
            start_pose=StartPoseRange(**{k: tuple(v) for k, v in start.items()}),
        )
    except (ConfigError, TypeError) as err:
        raise ConfigError(str(err), file=file, field=getattr(err, "field", "trial")) from None
    return ExperimentConfig(
        name=str(data["name"]),
        population=str(data["population"]),
        participants=_names(data.get("participants", "all"), file=file, field_name="participants"),
        objects=_names(data.get("objects", "all"), file=file, field_name="objects"),
        objects_per_participant=_positive_int(data, "objects_per_participant", file=file),
        participants_per_object=_positive_int(data, "participants_per_object", file=file),
        methods=tuple(methods),
        master_seed=int(data["master_seed"]),
        behaviour=data.get("behaviour"),
        trial=trial,
        source=str(file),
    )


@dataclass(frozen=True)
class ResolvedNames:
    participants: tuple[str, ...]
    objects: tuple[str, ...]
    methods: tuple[str, ...]


def resolve_names(config: ExperimentConfig) -> ResolvedNames:
    """Check every participant, object, method and behaviour exists; expand "all"."""
    from handover_sim.human.behaviours import OVERRIDES
    from handover_sim.human.population import load_participants
    from handover_sim.objects import get_object, load_catalog
    from handover_sim.policy import load_policy

    file = config.source
    try:
        people = load_participants(config.population)
    except ConfigError as err:
        raise ConfigError(str(err), file=file, field="population") from None
    participants = config.participants or tuple(people)
    for pid in participants:
        if pid not in people:
            raise ConfigError(f"unknown participant '{pid}' in population '{config.population}'; "
                              f"known: {', '.join(people)}", file=file, field="participants")
    objects = config.objects or tuple(load_catalog())
    for name in objects:
        try:
            get_object(name)
        except ConfigError as err:
            raise ConfigError(str(err), file=file, field="objects") from None
    for method in config.methods:
        try:
            load_policy(method)
        except ConfigError as err:
            raise ConfigError(str(err), file=file, field="methods") from None
    if config.behaviour is not None and config.behaviour not in OVERRIDES:
        raise ConfigError(f"unknown behaviour '{config.behaviour}'; known: {', '.join(OVERRIDES)}",
                          file=file, field="behaviour")
    return ResolvedNames(participants, objects, config.methods)
