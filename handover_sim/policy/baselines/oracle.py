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

from dataclasses import dataclass

from handover_sim.policy.baselines.threshold import ReachHoldConfig, ThresholdPolicy
from handover_sim.policy.interface import GroundTruthNow
from handover_sim.sensing.observation import Observation

__all__ = ["Oracle", "OracleConfig"]


@dataclass(frozen=True, kw_only=True)
class OracleConfig(ReachHoldConfig):
    """Parameters of the oracle: the baselines' reach and hold (`ReachHoldConfig`); the
    release needs none. Its release check runs every 1 kHz step (the shared default), so
    it lets go at the first step the label holds."""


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
