"""WeightThr baseline: release when f_z ≥ max(0.8 L, 0.5 N) (paper section "Baselines"),
i.e. the sensed load dropped below 20 % of L, or a small upward force for light objects."""

from __future__ import annotations

from dataclasses import dataclass

from handover_sim.sensing.observation import Observation
from handover_sim.config import check
from handover_sim.policy.baselines.threshold import ReachHoldConfig, ThresholdPolicy

__all__ = ["WeightThr", "WeightThrConfig"]


@dataclass(frozen=True, kw_only=True)
class WeightThrConfig(ReachHoldConfig):
    """Parameters of WeightThr: the release rule; the reach and hold's are `ReachHoldConfig`'s."""

    #: Release when f_z ≥ this fraction of the load L (paper: 0.8, i.e. load below 20 %).
    release_load_fraction: float = 0.8
    #: … or at least this upward force (N), whichever is larger (paper: 0.5 N).
    release_min_force_n: float = 0.5
    def __post_init__(self) -> None:
        check(
            0 < self.release_load_fraction <= 1,
            "release_load_fraction",
            f"must be in (0, 1], got {self.release_load_fraction}",
        )
        check(self.release_min_force_n >= 0, "release_min_force_n", f"must be ≥ 0 N, got {self.release_min_force_n}")
        super().__post_init__()


class WeightThr(ThresholdPolicy):
    """Releases when the human carries most of the weight (or pulls up a light object)."""

    config_class = WeightThrConfig

    def threshold_n(self) -> float:
        return max(self.config.release_load_fraction * self._load_n, self.config.release_min_force_n)

    def release_signal(self, obs: Observation) -> float:
        return float(obs.force_n[2])

    def fires(self, signal: float) -> bool:
        return signal >= self.threshold_n()

