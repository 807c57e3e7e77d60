"""learned_active: the paper's probing motion, released by a classifier.

The robot moves exactly as active_sensing does (vision reach, then the planner's
vertical probing at 10 Hz on the Bayesian contact model, `ProbePlanner`); at the
firmness rate (50 Hz) the trained classifier's probability that the grasp is firm at
the fingers' opening takes the place of the paper's c-feasibility rule. It is trained
on ``probe`` datasets (active_sensing's motion without any release) of training
draws only (README, "Learned release baselines").
"""

from __future__ import annotations

from dataclasses import dataclass, field

from handover_sim.policy.active_sensing.policy import ActiveSensing, ActiveSensingConfig, ActiveSensingDiagnostics
from handover_sim.policy.interface import Policy, RateClock
from handover_sim.policy.learned.config import load_release_model
from handover_sim.policy.learned.features import SAMPLE_RATE_HZ, ForceWindow
from handover_sim.policy.learned.model import ReleaseModel
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.sensing.observation import Action, Observation

__all__ = ["LearnedActive", "LearnedActiveConfig"]


@dataclass(frozen=True, kw_only=True)
class LearnedActiveConfig:
    """Parameters of learned_active (policies/learned_active.toml)."""

    #: The trained model (JSON, `handover-sim train`); relative paths are in policies/.
    model_file: str = "learned_active_model.json"
    #: Release when p ≥ this; None: the model file's threshold.
    release_threshold: float | None = None
    #: No release before contact has lasted this long (s); None: the model file's.
    min_contact_age_s: float | None = None
    #: The probing motion: active_sensing's parameters (its firmness rate is the
    #: classifier's rate; its firmness targets are unused).
    probing: ActiveSensingConfig = field(default_factory=ActiveSensingConfig)
    #: The model read from ``model_file`` (set on construction; jobs carry it).
    model: ReleaseModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        load_release_model(self, self.release_threshold, self.min_contact_age_s)

    @property
    def controller(self) -> ControllerConfig:
        """The robot controller's parameters: the probing motion's."""
        return self.probing.controller


class ClassifiedProbing(ActiveSensing):
    """active_sensing with the classifier as its release rule (the rest unchanged)."""

    def __init__(self, config: ActiveSensingConfig, model: ReleaseModel) -> None:
        super().__init__(config)
        self.release_model = model
        self.window = ForceWindow(model.window_s, config.contact_threshold_n)
        self._sample = RateClock(SAMPLE_RATE_HZ)
        self.probability = 0.0

    def reset(self, load_n: float, obs: Observation) -> None:
        super().reset(load_n, obs)
        self.window.reset()
        self._sample.reset()
        self.probability = 0.0

    def step(self, obs: Observation) -> Action:
        if not self._released and self._sample.due(obs.time_s):
            self.window.add(obs.time_s, obs.force_n, obs.desired_velocity_mps[2])
        return super().step(obs)

    def release_check(self, obs: Observation) -> bool:
        model = self.release_model
        if not self.window.in_contact or obs.time_s - self.window.contact_time_s < model.min_contact_age_s:
            return False
        self.probability = model.probability(self.window.features(self._load_n, model.feature_set))
        return self.probability >= model.threshold

    def rates_hz(self) -> tuple[float, ...]:
        return (*super().rates_hz(), SAMPLE_RATE_HZ)


class LearnedActive(Policy):
    """Probe as active_sensing does; release when the classifier says firm."""

    config_class = LearnedActiveConfig

    def __init__(self, config: LearnedActiveConfig | None = None) -> None:
        super().__init__(config)
        self._inner = ClassifiedProbing(self.config.probing, self.config.model)

    def reset(self, load_n: float, obs: Observation) -> None:
        self._inner.reset(load_n, obs)

    def step(self, obs: Observation) -> Action:
        return self._inner.step(obs)

    def rates_hz(self) -> tuple[float, ...]:
        return self._inner.rates_hz()

    def diagnostics(self) -> ActiveSensingDiagnostics:
        return self._inner.diagnostics()
