"""Data-collection policies: how the robot behaves while a dataset is recorded.

They are not compared methods (they never let go, so every trial ends by the person's
give-up or the cap) and live in their own registry, apart from
`handover_sim.policy.registry`:

- ``hold``: the threshold baselines' vision reach, then the reference latched at the
  contact onset and held (what ``learned_passive`` and the baselines do before they
  release);
- ``probe``: active_sensing's reach and probing motion (its planner, parameters from
  ``policies/active_sensing.toml``) with the release rule switched off (what
  ``learned_active`` does before it releases).

Never releasing, each shows what the person does over the whole trial: the label a
release at any step would have met at the fingers' opening is in the data. A dataset
may also be recorded with a registered method (``--collect force_thr``): its trials
release as in a protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from handover_sim.errors import ConfigError
from handover_sim.policy.active_sensing.policy import ActiveSensing
from handover_sim.policy.baselines.threshold import ReachHoldConfig, ThresholdPolicy
from handover_sim.policy.interface import Policy
from handover_sim.sensing.observation import Observation

__all__ = ["COLLECTORS", "HoldCollector", "HoldConfig", "ProbeCollector", "collector"]


@dataclass(frozen=True, kw_only=True)
class HoldConfig(ReachHoldConfig):
    """The threshold baselines' reach and hold (`ReachHoldConfig`, policies/force_thr.toml's
    values), with a slower release check."""

    #: The (never firing) release check runs with the hold decision: one policy step per
    #: 100 ms, the cheapest loop (the dataset reads the robot's observations from frames).
    release_check_rate_hz: float = 10.0


class HoldCollector(ThresholdPolicy):
    """Reach, hold, never release."""

    config_class = HoldConfig

    def release_signal(self, obs: Observation) -> float:
        return 0.0

    def fires(self, signal: float) -> bool:
        return False

    def threshold_n(self) -> float:
        return float("inf")


class ProbeCollector(ActiveSensing):
    """active_sensing's reach and probing motion; the release rule never fires."""

    def release_check(self, obs: Observation) -> bool:
        return False


def _probe_config() -> Any:
    from handover_sim.policy.loading import load_policy_config

    return load_policy_config("active_sensing")[1]


#: Collector name → (policy class, a function giving its config).
COLLECTORS: dict[str, tuple[type[Policy], Any]] = {
    "hold": (HoldCollector, HoldConfig),
    "probe": (ProbeCollector, _probe_config),
}


def collector(name: str, *, field_name: str = "--collect") -> tuple[type[Policy], Any]:
    """(class, config) of a collection policy, or of a compared method by its
    registered name (its policy file's parameters): a dataset of a method's own trials
    (they release, so their rows show the label at the fingers' opening)."""
    from handover_sim.policy import registry
    from handover_sim.policy.loading import load_policy_config

    if name in COLLECTORS:
        cls, make = COLLECTORS[name]
        return cls, make()
    if name in registry.names():
        return load_policy_config(name)
    raise ConfigError(f"unknown data-collection policy {name!r}; allowed: {', '.join(COLLECTORS)} or a registered "
                      f"method ({', '.join(registry.names())})", field=field_name)
