"""Common machinery of the two threshold baselines (paper section "Baselines")."""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from handover_sim.sensing.observation import Action, Observation
from handover_sim.policy.interface import PolicyDiagnostics, RateClock, SeparablePolicy, series
from handover_sim.config import check
from handover_sim.physics import STEP_RATE_HZ, steps_per_period
from handover_sim.policy.reach import ContactHold
from handover_sim.robot.controller_config import ControllerConfig, pilot_tuned

__all__ = ["ReachHoldConfig", "ThresholdDiagnostics", "ThresholdPolicy", "check_rates"]


@dataclass(frozen=True, kw_only=True)
class ReachHoldConfig:
    """The reach and hold shared by every `ThresholdPolicy` (force_thr, weight_thr, the
    oracle, learned_passive, the dataset's ``hold`` collector): its fields, defaults and
    checks, defined once. A policy's config subclasses it, adding its release fields
    (and overriding a default, e.g. ``release_check_rate_hz``, by redeclaring the field).

    The fields stay flat in the subclass (dataclass inheritance), so a config's
    canonical content, and the policy component of a trial's fingerprint
    (`handover_sim.trial.fingerprint`), is what it was when each config declared them:
    tests/policy/test_reach_hold_config.py checks it against the fingerprints of 492d505.
    """

    #: Contact when ‖f‖ ≥ this (N): switches from vision reach to holding.
    contact_threshold_n: float = 0.5
    #: How the reference holds on contact: "latch" (q at contact onset) or "follow" (q each decision).
    contact_hold: Literal["latch", "follow"] = "latch"
    #: Rate of the reach/hold decision (Hz), the baselines' 10 Hz.
    decision_rate_hz: float = 10.0
    #: Rate of the release check (Hz), at most the 1 kHz step rate.
    release_check_rate_hz: float = 1000.0
    #: Robot controller parameters (the gains shared by all methods).
    controller: ControllerConfig = field(default_factory=pilot_tuned)

    def __post_init__(self) -> None:
        check(self.contact_threshold_n > 0, "contact_threshold_n", f"must be > 0 N, got {self.contact_threshold_n}")
        check_rates(self)


@dataclass(frozen=True, kw_only=True, slots=True)
class ThresholdDiagnostics(PolicyDiagnostics):
    """A threshold baseline's state: the monitored signal and the threshold it must cross."""

    #: The monitored force at the last release check (N).
    release_signal_n: float = field(default=math.nan, metadata=series("release"))
    #: The threshold it is compared with (N).
    release_threshold_n: float = field(default=math.nan, metadata=series("release"))


def check_rates(cfg: Any) -> None:
    """Validate ``decision_rate_hz`` and ``release_check_rate_hz`` of a baseline config:
    each must divide the loop rate, so the component runs every n-th step exactly (a
    333 Hz check would run at irregular 3- and 4-step intervals)."""
    for name in ("decision_rate_hz", "release_check_rate_hz"):
        value = getattr(cfg, name)
        check(steps_per_period(value) is not None, name,
              f"must divide the {STEP_RATE_HZ:g} Hz control loop (e.g. {STEP_RATE_HZ:g}, 500, 200, 100, 10 Hz), "
              f"got {value}")


class ThresholdPolicy(SeparablePolicy):
    """Release when a scalar force signal crosses a threshold; reach and hold with
    ``ContactHold`` at ``decision_rate_hz``; check the release at ``release_check_rate_hz``."""

    def __init__(self, config: Any | None = None) -> None:
        super().__init__(config)
        cfg = self.config
        self._reach_hold = ContactHold(cfg.contact_threshold_n, cfg.contact_hold)
        self._decide = RateClock(cfg.decision_rate_hz)
        self._check = RateClock(cfg.release_check_rate_hz)
        self._load_n = 0.0
        self._signal = float("nan")
        self._time_s = float("nan")

    @abc.abstractmethod
    def release_signal(self, obs: Observation) -> float:
        """The monitored force (N)."""

    @abc.abstractmethod
    def fires(self, signal: float) -> bool:
        """Whether ``signal`` triggers the release."""

    def reset(self, load_n: float, obs: Observation) -> None:
        self._load_n = float(load_n)
        self._reach_hold.reset(obs)
        self._decide.reset()
        self._check.reset()
        self._released = False
        self._signal = float("nan")
        self._time_s = obs.time_s

    def step(self, obs: Observation) -> Action:
        self._time_s = obs.time_s
        return super().step(obs)

    def judge(self, obs: Observation) -> bool:
        self._time_s = obs.time_s
        if self._check.due(obs.time_s):
            self._signal = self.release_signal(obs)
            return self.fires(self._signal)
        return False

    def move(self, obs: Observation) -> Action:
        if self._decide.due(obs.time_s):
            self._reach_hold.update(obs)
        return Action(reference_m=self._reach_hold.target.copy(), release=False)

    def hold_target(self) -> np.ndarray:
        return self._reach_hold.target

    def rates_hz(self) -> tuple[float, ...]:
        # Between its clocks' ticks `step` returns the held target and changes nothing.
        return self.config.decision_rate_hz, self.config.release_check_rate_hz

    @abc.abstractmethod
    def threshold_n(self) -> float:
        """The threshold ``fires`` compares the signal with (N), for diagnostics."""

    def diagnostics(self) -> ThresholdDiagnostics:
        return ThresholdDiagnostics(time_s=self._time_s, in_contact=self._reach_hold.in_contact, released=self._released,
                                    reference_target_m=np.array(self._reach_hold.target),
                                    release_signal_n=self._signal, release_threshold_n=self.threshold_n())
