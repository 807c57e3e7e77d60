"""WeightThr baseline: release when f_z ≥ max(0.8 L, 0.5 N) (paper section "Baselines"),
i.e. the sensed load dropped below 20 % of L, or a small upward force for light objects."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from handover_sim.robot.controller_config import ControllerConfig, pilot_tuned
from handover_sim.sensing.observation import Observation
from handover_sim.config import check
from handover_sim.policy.baselines.threshold import ThresholdPolicy, check_rates

__all__ = ["WeightThr", "WeightThrConfig"]


@dataclass(frozen=True, kw_only=True)
class WeightThrConfig:
    """Parameters of WeightThr."""

    #: Release when f_z ≥ this fraction of the load L (paper: 0.8, i.e. load below 20 %).
    release_load_fraction: float = 0.8
    #: … or at least this upward force (N), whichever is larger (paper: 0.5 N).
    release_min_force_n: float = 0.5
    #: Contact when ‖f‖ ≥ this (N): switches from vision reach to holding.
    contact_threshold_n: float = 0.5
    #: How the reference holds on contact: "latch" (q at contact onset) or "follow" (q each decision).
    contact_hold: Literal["latch", "follow"] = "latch"
    #: Rate of the reach/hold decision (Hz).
    decision_rate_hz: float = 10.0
    #: Rate of the release check (Hz), at most the 1 kHz step rate.
    release_check_rate_hz: float = 1000.0
    #: Robot controller parameters for trials with this policy.
    controller: ControllerConfig = field(default_factory=pilot_tuned)

    def __post_init__(self) -> None:
        check(
            0 < self.release_load_fraction <= 1,
            "release_load_fraction",
            f"must be in (0, 1], got {self.release_load_fraction}",
        )
        check(self.release_min_force_n >= 0, "release_min_force_n", f"must be ≥ 0 N, got {self.release_min_force_n}")
        check(self.contact_threshold_n > 0, "contact_threshold_n", f"must be > 0 N, got {self.contact_threshold_n}")
        check_rates(self)


class WeightThr(ThresholdPolicy):
    """Releases when the human carries most of the weight (or pulls up a light object)."""

    config_class = WeightThrConfig

    def threshold_n(self) -> float:
        return max(self.config.release_load_fraction * self._load_n, self.config.release_min_force_n)

    def release_signal(self, obs: Observation) -> float:
        return float(obs.force_n[2])

    def fires(self, signal: float) -> bool:
        return signal >= self.threshold_n()

