"""learned_passive: the baselines' reach and hold, released by a classifier.

The robot approaches with the shared vision reach, latches its reference at the contact
onset and holds still, exactly as the threshold baselines (and the ``hold``
data-collection policy) do; at 50 Hz (the paper's firmness rate) a logistic classifier
on the recent window of observer force, load and commanded motion
(`handover_sim.policy.learned.features`) gives the probability that the grasp is firm
when the fingers open, 0.75 s later; it releases once that reaches the model's
threshold. It is trained on ``hold`` datasets of training draws only (README,
"Learned release baselines").
"""

from __future__ import annotations

from dataclasses import dataclass, field

from handover_sim.policy.baselines.threshold import ReachHoldConfig, ThresholdPolicy
from handover_sim.policy.interface import RateClock
from handover_sim.policy.learned.config import load_release_model
from handover_sim.policy.learned.features import SAMPLE_RATE_HZ, ForceWindow
from handover_sim.policy.learned.model import ReleaseModel
from handover_sim.sensing.observation import Action, Observation

__all__ = ["LearnedPassive", "LearnedPassiveConfig"]


@dataclass(frozen=True, kw_only=True)
class LearnedPassiveConfig(ReachHoldConfig):
    """Parameters of learned_passive (policies/learned_passive.toml): the model and its
    threshold; the reach and hold's are `ReachHoldConfig`'s (the baselines')."""

    #: The trained model (JSON, `handover-sim train`); relative paths are in policies/.
    model_file: str = "learned_passive_model.json"
    #: Release when p ≥ this; None: the model file's threshold.
    release_threshold: float | None = None
    #: No release before contact has lasted this long (s); None: the model file's.
    min_contact_age_s: float | None = None
    #: Rate of the classifier's release check (Hz).
    release_check_rate_hz: float = 50.0
    #: The model read from ``model_file`` (set on construction; jobs carry it).
    model: ReleaseModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        load_release_model(self, self.release_threshold, self.min_contact_age_s)


class LearnedPassive(ThresholdPolicy):
    """Hold still; release when the classifier's probability reaches the threshold."""

    config_class = LearnedPassiveConfig

    def __init__(self, config: LearnedPassiveConfig | None = None) -> None:
        super().__init__(config)
        cfg = self.config
        self._model = cfg.model
        self._window = ForceWindow(self._model.window_s, cfg.contact_threshold_n)
        self._sample = RateClock(SAMPLE_RATE_HZ)

    def reset(self, load_n: float, obs: Observation) -> None:
        super().reset(load_n, obs)
        self._window.reset()
        self._sample.reset()

    def step(self, obs: Observation) -> Action:
        if not self._released and self._sample.due(obs.time_s):
            self._window.add(obs.time_s, obs.force_n, obs.desired_velocity_mps[2])
        return super().step(obs)

    def release_signal(self, obs: Observation) -> float:
        window = self._window
        if not window.in_contact or obs.time_s - window.contact_time_s < self._model.min_contact_age_s:
            return 0.0
        return self._model.probability(window.features(self._load_n, self._model.feature_set))

    def fires(self, signal: float) -> bool:
        return signal >= self._model.threshold

    def threshold_n(self) -> float:
        return self._model.threshold  # a probability, not a force

    def rates_hz(self) -> tuple[float, ...]:
        return (*super().rates_hz(), SAMPLE_RATE_HZ)
