"""The oracle release: a diagnostic, not a method.

The robot approaches and holds exactly as the threshold baselines do (vision reach,
then the reference latched at the contact onset), and releases at the first step where
the ground-truth firm-grasp label holds (the trial's own rule over its 20 ms window,
`handover_sim.human.labels.FirmGraspLabeler`). No real robot knows that label: the
oracle says what the best release *rule* could have done with that human draw, so a
method's failure in a cell the oracle passes is the method's own, and a cell the oracle
fails is one nobody could pass (the person's grasp, the object, or the gripper's
latency after the decision). Reports show it apart from the compared methods.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from handover_sim.config import check
from handover_sim.policy.baselines.threshold import ThresholdPolicy, check_rates
from handover_sim.policy.interface import GroundTruthNow
from handover_sim.robot.controller_config import ControllerConfig, pilot_tuned
from handover_sim.sensing.observation import Observation

__all__ = ["Oracle", "OracleConfig"]


@dataclass(frozen=True, kw_only=True)
class OracleConfig:
    """Parameters of the oracle: the baselines' reach and hold; the release needs none."""

    #: Contact when ‖f‖ ≥ this (N): switches from vision reach to holding (as the baselines).
    contact_threshold_n: float = 0.5
    #: How the reference holds on contact: "latch" (q at contact onset) or "follow".
    contact_hold: Literal["latch", "follow"] = "latch"
    #: Rate of the reach/hold decision (Hz), the baselines' 10 Hz.
    decision_rate_hz: float = 10.0
    #: Rate of the release check (Hz): every 1 kHz step, so it lets go at the first step
    #: the label holds.
    release_check_rate_hz: float = 1000.0
    #: Robot controller parameters (the gains shared by all methods).
    controller: ControllerConfig = field(default_factory=pilot_tuned)

    def __post_init__(self) -> None:
        check(self.contact_threshold_n > 0, "contact_threshold_n", f"must be > 0 N, got {self.contact_threshold_n}")
        check_rates(self)


class Oracle(ThresholdPolicy):
    """Releases at the first step the ground-truth firm-grasp label holds."""

    config_class = OracleConfig
    uses_ground_truth = True

    def __init__(self, config: OracleConfig | None = None) -> None:
        super().__init__(config)
        self._firm = False

    def see_truth(self, truth: GroundTruthNow) -> None:
        self._firm = truth.firm

    def release_signal(self, obs: Observation) -> float:
        # The "signal" is the label itself (1 firm, 0 not), so diagnostics plot it.
        return 1.0 if self._firm else 0.0

    def fires(self, signal: float) -> bool:
        return signal >= 1.0

    def threshold_n(self) -> float:
        return 1.0  # the label as 0 / 1, not a force
