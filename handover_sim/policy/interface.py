"""The release-policy interface, its typed diagnostics and the per-component rate clock."""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from handover_sim.physics import steps_per_period
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.sensing.observation import Action, Observation

__all__ = ["GroundTruthNow", "Policy", "PolicyDiagnostics", "RateClock", "SeparablePolicy", "contact_detected", "series",
           "step_period"]


def series(plot: str | None = None, *, record: bool = True) -> dict[str, Any]:
    """Field metadata for a diagnostics field: recorders draw fields sharing ``plot`` in
    one plot (``/policy/<plot>``); ``record=False`` keeps a field out of recordings."""
    return {"plot": plot, "record": record}


@dataclass(frozen=True, kw_only=True, slots=True)
class PolicyDiagnostics:
    """A policy's latest internal state, for recorders and figures.

    Each policy returns its own frozen subclass. Recorders record every field holding a
    number (bool, int, float) or a fixed-size numeric array, over time, without knowing
    the policy (`handover_sim.viz.recorder`); other values (result objects) are for
    readers that know them. Field metadata from `series` groups fields into one plot or
    keeps one out of recordings. Arrays are the policy's own and must not be written to.
    """

    #: Simulated time of the policy's last step (s) (recordings have their own timeline).
    time_s: float = field(default=math.nan, metadata=series(record=False))
    #: Whether the policy believes the human touches the object.
    in_contact: bool = False
    #: Whether the policy has decided to release.
    released: bool = False
    #: The reference target r_d the policy asked for last (world, m).
    reference_target_m: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))


@dataclass(frozen=True, slots=True)
class GroundTruthNow:
    """The simulator's ground truth at a policy step, for diagnostic policies only
    (`Policy.uses_ground_truth`, e.g. the oracle release): what no real robot knows."""

    #: Simulated time of the step (s).
    time_s: float
    #: The human's first contact with the object (s), None before it.
    first_contact_time_s: float | None
    #: The firm-grasp label now: the trial's own rule over its 20 ms window of contacts
    #: up to the end of the previous step (`handover_sim.human.labels.FirmGraspLabeler`);
    #: False before the first contact.
    firm: bool


class Policy(abc.ABC):
    """A release policy: watches 1 kHz observations, answers (r_d, release).

    ``step`` is called at every controller step (1 kHz, on simulated time
    ``obs.time_s``); each component inside runs at its own rate (``RateClock``).
    ``config`` is the policy's frozen config dataclass; its ``controller`` table is the
    one the trial gives the robot controller, so a planner and the controller share
    every number.
    """

    #: The frozen config dataclass this policy is built from.
    config_class: ClassVar[type]
    #: A diagnostic policy that reads the ground truth (the oracle): the trial then
    #: tracks the firm-grasp label every step and calls ``see_truth`` before each
    #: ``step``. Compared methods never set it (the report keeps such methods apart).
    uses_ground_truth: ClassVar[bool] = False

    def __init__(self, config: Any | None = None) -> None:
        self.config = self.config_class() if config is None else config
        if not isinstance(self.config, self.config_class):
            raise TypeError(f"{type(self).__name__} needs a {self.config_class.__name__}, got {type(self.config).__name__}")

    @property
    def controller_config(self) -> ControllerConfig:
        """The robot controller's parameters for trials run with this policy."""
        return self.config.controller

    @abc.abstractmethod
    def reset(self, load_n: float, obs: Observation) -> None:
        """Start a trial: ``load_n`` is the object load L (N) measured at rest."""

    @abc.abstractmethod
    def step(self, obs: Observation) -> Action:
        """One 1 kHz step: the reference target r_d and whether to open the gripper."""

    def see_truth(self, truth: GroundTruthNow) -> None:
        """The ground truth before this step's ``step`` (only if ``uses_ground_truth``)."""

    def rates_hz(self) -> tuple[float, ...] | None:
        """The rates (Hz) of the components inside ``step`` (their ``RateClock`` s), or
        None. With rates, ``step`` must change nothing and return the same Action at a
        step where none of them is due: the trial then steps the policy only at the first
        step and every n-th (n: the largest step count all the periods are multiples
        of) and holds its last Action in between. None (the default): every step."""
        return None

    @abc.abstractmethod
    def diagnostics(self) -> PolicyDiagnostics:
        """The latest internal state as a frozen `PolicyDiagnostics` subclass (small, for
        recorders; called each step only while a recorder is attached)."""


class SeparablePolicy(Policy):
    """A policy whose step is its release rule, then its motion: ``judge`` (the
    components due up to the release rule, and the rule's verdict) then, unless it
    releases, ``move`` (the components that set r_d). The learning environment
    (`handover_sim.env`) keeps the motion and puts an agent's decision in place of the
    verdict; ``step`` is exactly ``judge`` then ``let_go`` or ``move``."""

    def __init__(self, config: Any | None = None) -> None:
        super().__init__(config)
        self._released = False

    @property
    def released(self) -> bool:
        """Whether the policy has let go (latched)."""
        return self._released

    @abc.abstractmethod
    def judge(self, obs: Observation) -> bool:
        """Run the components due at this step up to the release rule; True: the rule
        says release now (False where it is not due)."""

    @abc.abstractmethod
    def move(self, obs: Observation) -> Action:
        """The rest of this step without a release: the reference r_d."""

    @abc.abstractmethod
    def hold_target(self) -> np.ndarray:
        """The reference target r_d the policy holds now (m; the policy's own array)."""

    def let_go(self) -> Action:
        """Release now (latched), at the held target."""
        self._released = True
        return Action(reference_m=self.hold_target().copy(), release=True)

    def step(self, obs: Observation) -> Action:
        if self._released or self.judge(obs):
            return self.let_go()
        return self.move(obs)


class RateClock:
    """Fires once per period of ``rate_hz`` on simulated time, first at the first call.

    Periods are counted as floor(t · rate) so 1 kHz steps at t = k · 1 ms fire a 200 Hz
    component exactly every 5th step, free of accumulated rounding.
    """

    __slots__ = ("rate_hz", "_last")

    def __init__(self, rate_hz: float) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate must be positive, got {rate_hz!r}")
        self.rate_hz = float(rate_hz)
        self._last: int | None = None

    def reset(self) -> None:
        self._last = None

    def due(self, time_s: float) -> bool:
        tick = math.floor(time_s * self.rate_hz + 1e-6)
        if self._last is None or tick > self._last:
            self._last = tick
            return True
        return False


def step_period(policy: Policy, dt: float) -> int:
    """Control steps between two steps of ``policy`` (see `Policy.rates_hz`): the greatest
    common divisor of its components' periods in steps; 1 without rates or with a
    period that is not a whole number of steps."""
    periods = [steps_per_period(rate, dt) for rate in policy.rates_hz() or ()]
    return math.gcd(*periods) if periods and None not in periods else 1


def contact_detected(force_n: np.ndarray, threshold_n: float) -> bool:
    """Paper: the human touches the object when ‖f‖ ≥ 0.5 N."""
    f = force_n
    return math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) >= threshold_n
