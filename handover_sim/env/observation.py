"""What the agent sees at a decision point: the robot's own knowledge, never ground truth.

Every value comes from the trial's `Observation` (the simulated F/T sensor through the
momentum observer, proprioception, the load measured at rest, the camera), sampled at
the decision points. World frame, z up; float32.

    key                      shape   unit   what
    force_window_n           (K, 3)  N      observer force f at the last K decision
                                            points, oldest first (zeros before the first)
    load_n                   (1,)    N      object load L measured at the trial start
    tcp_position_m           (3,)    m      gripper (TCP) position q
    tcp_velocity_mps         (3,)    m/s    TCP linear velocity v
    commanded_velocity_mps   (3,)    m/s    desired velocity u the controller tracks
    hand_position_m          (3,)    m      camera estimate p of the hand (zeros until seen)
    hand_seen                (1,)    -      1 once the camera has an estimate, else 0
    time_since_contact_s     (1,)    s      since the robot first sensed contact
                                            (‖f‖ ≥ 0.5 N, the methods' threshold); 0 before
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from handover_sim.policy.interface import contact_detected
from handover_sim.sensing.observation import Observation

__all__ = ["CONTACT_THRESHOLD_N", "ObservationWindow", "observation_space"]

#: The robot senses contact when ‖f‖ ≥ this (N): the paper's 0.5 N, as every method.
CONTACT_THRESHOLD_N = 0.5


def _box(*shape: int, low: float = -np.inf, high: float = np.inf) -> spaces.Box:
    return spaces.Box(low=low, high=high, shape=shape, dtype=np.float32)


def observation_space(window: int) -> spaces.Dict:
    """The observation's layout (module docstring) with a force window of `window` samples."""
    return spaces.Dict({
        "force_window_n": _box(window, 3),
        "load_n": _box(1, low=0.0),
        "tcp_position_m": _box(3),
        "tcp_velocity_mps": _box(3),
        "commanded_velocity_mps": _box(3),
        "hand_position_m": _box(3),
        "hand_seen": _box(1, low=0.0, high=1.0),
        "time_since_contact_s": _box(1, low=0.0),
    })


class ObservationWindow:
    """The agent's observation built from the trial's observations at decision points,
    with the robot's own contact clock (watched at every step the core stops at)."""

    def __init__(self, window: int) -> None:
        if not (isinstance(window, int) and window >= 1):
            raise ValueError(f"force_window must be an integer ≥ 1, got {window!r}")
        self.window = window
        self._forces = np.zeros((window, 3), dtype=np.float32)
        self._contact_s = math.nan

    def reset(self) -> None:
        self._forces[:] = 0.0
        self._contact_s = math.nan

    def watch(self, obs: Observation) -> None:
        """Note the robot's first sensed contact (at every core stop, not only decisions)."""
        if math.isnan(self._contact_s) and contact_detected(obs.force_n, CONTACT_THRESHOLD_N):
            self._contact_s = obs.time_s

    def observe(self, obs: Observation) -> dict[str, np.ndarray]:
        """This decision point's observation (the force sample enters the window)."""
        self.watch(obs)
        forces = self._forces
        forces[:-1] = forces[1:]
        forces[-1] = obs.force_n
        hand = np.asarray(obs.hand_position_m, dtype=float)
        seen = bool(np.all(np.isfinite(hand)))
        since = 0.0 if math.isnan(self._contact_s) else obs.time_s - self._contact_s
        return {
            "force_window_n": forces.copy(),
            "load_n": np.array([obs.load_n], dtype=np.float32),
            "tcp_position_m": np.asarray(obs.position_m, dtype=np.float32),
            "tcp_velocity_mps": np.asarray(obs.velocity_mps, dtype=np.float32),
            "commanded_velocity_mps": np.asarray(obs.desired_velocity_mps, dtype=np.float32),
            "hand_position_m": (hand if seen else np.zeros(3)).astype(np.float32),
            "hand_seen": np.array([1.0 if seen else 0.0], dtype=np.float32),
            "time_since_contact_s": np.array([since], dtype=np.float32),
        }
