"""The robot's release decision as a gymnasium environment (README, "Learning: the
gymnasium environment").

    import gymnasium as gym
    import handover_sim.env  # registers the environments below
    env = gym.make("handover_sim/Release-v0", motion="probe", decision_rate_hz=50.0)

``handover_sim/Release-v0``: release or not at each decision point;
``handover_sim/ReleaseProbe-v0``: also the vertical probing reference. Both are
`ReleaseEnv` (`handover_sim.env.release`); `register_envs` is the one registration,
done when this package is imported (gymnasium's convention: ``gym.make`` finds an id
once its package is imported, also as ``gym.make("handover_sim.env:handover_sim/Release-v0")``).
"""

from __future__ import annotations

import gymnasium as gym

from handover_sim.env.release import MOTIONS, ReleaseEnv
from handover_sim.env.reward import RewardConfig

__all__ = ["ENV_IDS", "MOTIONS", "ReleaseEnv", "RewardConfig", "register_envs"]

#: Environment id → the `ReleaseEnv` keyword arguments it fixes.
ENV_IDS: dict[str, dict] = {
    "handover_sim/Release-v0": {},
    "handover_sim/ReleaseProbe-v0": {"motion": "probe", "probe_reference": True},
}


def register_envs() -> None:
    """Register the environments with gymnasium (idempotent)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="handover_sim.env.release:ReleaseEnv", kwargs=kwargs,
                         disable_env_checker=False)


register_envs()
