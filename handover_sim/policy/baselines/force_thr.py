"""ForceThr baseline: release when ‖f‖ exceeds 1 N (paper section "Baselines")."""

from __future__ import annotations

import math
from dataclasses import dataclass

from handover_sim.sensing.observation import Observation
from handover_sim.config import check
from handover_sim.policy.baselines.threshold import ReachHoldConfig, ThresholdPolicy

__all__ = ["ForceThr", "ForceThrConfig"]


@dataclass(frozen=True, kw_only=True)
class ForceThrConfig(ReachHoldConfig):
    """Parameters of ForceThr: the release force; the reach and hold's are `ReachHoldConfig`'s."""

    #: Release when the interaction-force magnitude ‖f‖ exceeds this (N, strict >).
    release_force_n: float = 1.0

    def __post_init__(self) -> None:
        check(self.release_force_n > 0, "release_force_n", f"must be > 0 N, got {self.release_force_n}")
        super().__post_init__()


class ForceThr(ThresholdPolicy):
    """Releases as soon as ‖f‖ > 1 N."""

    config_class = ForceThrConfig

    def release_signal(self, obs: Observation) -> float:
        f = obs.force_n
        return math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])

    def fires(self, signal: float) -> bool:
        return signal > self.config.release_force_n

    def threshold_n(self) -> float:
        return self.config.release_force_n
