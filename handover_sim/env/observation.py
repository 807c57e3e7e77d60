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

Every entry has a bounded `Box` (`BOUNDS`); a value outside it is clipped into it (the
bound is far outside what a handover produces, so no trial of the shipped experiments
is clipped, but a user's world cannot break the space):

    force_window_n           ±200 N      above any F/T sensor of this size (an ATI Gamma
                                         saturates at 32–130 N); a handover's forces are
                                         a few N to ~30 N
    load_n                   [0, 200] N  the same range (the heaviest catalogue object
                                         weighs < 30 N; the Franka's payload is 3 kg)
    tcp_position_m           ±2 m        world frame; the arm reaches 0.855 m from its base
    tcp_velocity_mps         ±2 m/s      the Franka's Cartesian limit is 1.7 m/s (the
                                         controller commands ≤ 0.1 m/s)
    commanded_velocity_mps   ±2 m/s      u is clipped to ‖u‖ ≤ v_max (0.1 m/s) by the
                                         controller; the box allows any v_max ≤ 2 m/s
    hand_position_m          ±2 m        world frame, as the TCP
    hand_seen                [0, 1]
    time_since_contact_s     [0, 600] s  cannot exceed the trial's cap (max_duration_s,
                                         ≤ 600 s by the trial settings' range)
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from handover_sim.policy.interface import contact_detected
from handover_sim.sensing.observation import Observation

__all__ = ["BOUNDS", "CONTACT_THRESHOLD_N", "ObservationWindow", "observation_space"]

#: The robot senses contact when ‖f‖ ≥ this (N): the paper's 0.5 N, as every method.
CONTACT_THRESHOLD_N = 0.5
#: (low, high) of every entry; values are clipped into them (module docstring says why).
BOUNDS: dict[str, tuple[float, float]] = {
    "force_window_n": (-200.0, 200.0),
    "load_n": (0.0, 200.0),
    "tcp_position_m": (-2.0, 2.0),
    "tcp_velocity_mps": (-2.0, 2.0),
    "commanded_velocity_mps": (-2.0, 2.0),
    "hand_position_m": (-2.0, 2.0),
    "hand_seen": (0.0, 1.0),
    "time_since_contact_s": (0.0, 600.0),
}


def observation_space(window: int) -> spaces.Dict:
    """The observation's layout (module docstring) with a force window of `window` samples."""
    shapes = {"force_window_n": (window, 3), "load_n": (1,), "hand_seen": (1,), "time_since_contact_s": (1,)}
    return spaces.Dict({key: spaces.Box(low=low, high=high, shape=shapes.get(key, (3,)), dtype=np.float32)
                        for key, (low, high) in BOUNDS.items()})


class ObservationWindow:
    """The agent's observation built from the trial's observations at decision points,
    with the robot's own contact clock (watched at every step the core stops at).

    Each observation is one new float32 vector (the entries are views of it, in
    `BOUNDS`' order), filled and clipped into `BOUNDS` in one pass: the
    environment hands it out as it is, without a copy per entry."""

    def __init__(self, window: int) -> None:
        if not (isinstance(window, int) and window >= 1):
            raise ValueError(f"force_window must be an integer ≥ 1, got {window!r}")
        self.window = window
        self._forces = np.zeros((window, 3), dtype=np.float32)
        self._contact_s = math.nan
        # The vector's order is BOUNDS' (the module docstring's); spaces.Dict sorts its keys.
        space = observation_space(window)
        shapes = {key: space[key].shape for key in BOUNDS}
        self._slices, start = {}, 0
        for key, shape in shapes.items():
            size = int(np.prod(shape))
            self._slices[key] = (slice(start, start + size), shape)
            start += size
        self.size = start
        self._low = np.concatenate([np.full(int(np.prod(shapes[k])), BOUNDS[k][0]) for k in shapes])
        self._high = np.concatenate([np.full(int(np.prod(shapes[k])), BOUNDS[k][1]) for k in shapes])
        self._f = self._slices["force_window_n"][0]
        self._tail = 3 * window  # load, q, v, u, p, seen, since follow the window
        self._nan = np.full(3, math.nan)

    def reset(self) -> None:
        self._forces[:] = 0.0
        self._contact_s = math.nan

    def watch(self, obs: Observation) -> None:
        """Note the robot's first sensed contact (at every core stop, not only decisions)."""
        if math.isnan(self._contact_s) and contact_detected(obs.force_n, CONTACT_THRESHOLD_N):
            self._contact_s = obs.time_s

    def split(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        """The observation dict whose entries are views of the vector `flat`."""
        return {key: flat[part].reshape(shape) for key, (part, shape) in self._slices.items()}

    def zeros(self) -> dict[str, np.ndarray]:
        return self.split(np.zeros(self.size, dtype=np.float32))

    def observe(self, obs: Observation) -> dict[str, np.ndarray]:
        """This decision point's observation (the force sample enters the window), a new
        vector clipped into its `BOUNDS`."""
        self.watch(obs)
        forces = self._forces
        forces[:-1] = forces[1:]
        forces[-1] = obs.force_n
        hand = obs.hand_position_m
        seen = math.isfinite(hand[0]) and math.isfinite(hand[1]) and math.isfinite(hand[2])
        since = 0.0 if math.isnan(self._contact_s) else obs.time_s - self._contact_s
        load = obs.load_n if math.isfinite(obs.load_n) else 0.0
        flat = np.empty(self.size)
        k = self._tail
        flat[:k] = forces.reshape(-1)
        flat[k] = load
        flat[k + 1:k + 4] = obs.position_m
        flat[k + 4:k + 7] = obs.velocity_mps
        flat[k + 7:k + 10] = obs.desired_velocity_mps
        flat[k + 10:k + 13] = hand if seen else 0.0
        flat[k + 13] = 1.0 if seen else 0.0
        flat[k + 14] = since
        np.clip(flat, self._low, self._high, out=flat)
        forces[-1] = flat[k - 3:k]  # the window holds the clipped samples
        return self.split(flat.astype(np.float32))
