"""One trial's identity and settings: who, what, with which method, its seed
(`TrialSpec`), and how it runs (`TrialSettings`, shared by an experiment's trials)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from handover_sim.errors import ConfigError
from handover_sim.robot.settings import RobotSettings
from handover_sim.robot.start_pose import StartPoseRange
from handover_sim.sensing.config import SensingConfig

__all__ = ["TRIAL_RANGES", "TrialSettings", "TrialSpec", "WALL_LIMIT_S"]


#: The default wall-clock limit of one trial (s).
WALL_LIMIT_S = 600.0
#: Plausible ranges of the trial settings (s): 10 ms to 10 min of simulated handover
#: (the paper's cap is 45 s; a recording's buffers grow with the cap).
TRIAL_RANGES = {"max_duration_s": (0.01, 600.0), "settle_after_release_s": (0.01, 60.0),
                "wall_limit_s": (0.1, 86400.0)}


@dataclass(frozen=True, kw_only=True)
class TrialSettings:
    """How each trial runs (shared by all trials of an experiment)."""

    #: Hard cap on a trial's simulated time after the start (s).
    max_duration_s: float = 45.0
    #: Simulated time after the release before the outcome is judged (s); 1 s (docs/human.md §5).
    settle_after_release_s: float = 1.0
    #: Robot start-pose box (TCP, robot base frame). (The operational box is a robot
    #: setting: `[robot] workspace_half_extent_m`.)
    start_pose: StartPoseRange = field(default_factory=StartPoseRange)
    #: Wall-clock limit of one trial (s): past it the trial ends as `sim_error` with the
    #: reason (a stuck user policy cannot stall a batch). Not part of what a trial
    #: simulates: at its default it is left out of the fingerprint and the experiment's
    #: definition. A 45 s trial takes 3–30 s on a busy 2-core machine.
    wall_limit_s: float = WALL_LIMIT_S

    def __post_init__(self) -> None:
        for name, (low, high) in TRIAL_RANGES.items():
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high):
                raise ConfigError(f"must be a number of seconds in [{low:g}, {high:g}], got {value!r}", field=name)


#: TrialSpec fields that are settings, not columns (the row's `settings` JSON holds them).
_NOT_COLUMNS = ("settings", "robot", "sensing", "policy")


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
    robot: RobotSettings = field(default_factory=RobotSettings)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    #: Overrides of the method's policy file (`[policy.<method>]`), merged before it is built.
    policy: Mapping[str, Any] = field(default_factory=dict)
    #: A diagnostic trial (the experiment's `diagnostics`, e.g. the oracle release): it
    #: meets the draw (seed) of the method trial(s) it is paired with and is reported
    #: apart from the compared methods.
    diagnostic: bool = False

    def to_row(self) -> dict[str, Any]:
        """Flat columns for the results table."""
        row = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in _NOT_COLUMNS}
        row["behaviour_override"] = row.pop("behaviour")
        return row
