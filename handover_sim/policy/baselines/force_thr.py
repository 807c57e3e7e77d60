"""ForceThr baseline: release when ‖f‖ exceeds 1 N (paper section "Baselines")."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from handover_sim.robot.controller_config import ControllerConfig, pilot_tuned
from handover_sim.sensing.observation import Observation
from handover_sim.config import check
from handover_sim.policy.baselines.threshold import ThresholdPolicy, check_rates

__all__ = ["ForceThr", "ForceThrConfig"]


@dataclass(frozen=True, kw_only=True)
class ForceThrConfig:
    """Parameters of ForceThr."""

    #: Release when the interaction-force magnitude ‖f‖ exceeds this (N, strict >).
    release_force_n: float = 1.0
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
        check(self.release_force_n > 0, "release_force_n", f"must be > 0 N, got {self.release_force_n}")
        check(self.contact_threshold_n > 0, "contact_threshold_n", f"must be > 0 N, got {self.contact_threshold_n}")
        check_rates(self)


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
