"""The wrist F/T sensor's reading — noise and the faults real wrist F/T setups have —
and the load L it measures while the robot holds still.

Faults act on the reading, in the order a real sensor chain has them: the strain
gauges' signal (MuJoCo's `ft_force`/`ft_torque`) arrives `latency_s` late, gets noise,
the bias and the drift, clips at the saturation, and a dropout (lost packets) freezes
the delivered reading at its last value. The observer, the load L and so the policies
see only what comes out.

What the load measurement cancels: L is the mean vertical (world z) F/T force over the
load window minus the gripper's weight, and both the gravity compensation and the
observer's mass m = m_gripper + L/g use it. A constant offset of the reading along the
world vertical therefore enters L and cancels in the observer (F_FT + m g is unchanged
at rest); what remains is the error it makes in m (offset/g), acting as Δm·a while
the arm accelerates, and the gravity compensation carrying the offset too (0.5 N lifts
the held arm by under 1 mm). Offsets along the other world axes are not cancelled: L is a scalar
and the observer is not tared, so they appear one to one in f within 1/K. In the
side grasp the sensor's z axis points horizontally, so a bias on sensor z is seen in
full. Drift keeps growing after the load window, and a dropout holds an old value;
those are the faults the load measurement cannot absorb.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from handover_sim.robot import fused
from handover_sim.robot.model import GRAVITY, RobotIndex
from handover_sim.sensing.config import FTConfig

__all__ = ["ForceTorqueSensor", "LoadMeter"]

_NOISE_BLOCK = fused.NOISE_BLOCK  # rows per draw; the fused step reads the same block


class ForceTorqueSensor:
    """Reads ``ft_force``/``ft_torque`` (site frame), adds noise and the configured
    faults (module docstring), and rotates the force into the world frame.

    Noise is drawn in blocks from the sensor's own generator, so a reading costs an
    index, not a call into numpy's random machinery; it is drawn for every reading,
    dropped or not, so a dropout setting does not shift the noise sequence. Dropout
    times come from a child of that generator, for the same reason.
    """

    def __init__(self, data: mujoco.MjData, index: RobotIndex, config: FTConfig,
                 rng: np.random.Generator, dt: float) -> None:
        if index.ft_torque.start != index.ft_force.stop:
            raise ValueError("ft_force and ft_torque must be adjacent sensors")
        self.rng = rng
        self.dt = float(dt)
        self._raw = data.sensordata[index.ft_force.start:index.ft_torque.stop]
        self._site_rotation = data.site_xmat[index.ft_site].reshape(3, 3)
        self._sigma = np.array(list(config.noise_force_n) + [config.noise_torque_nm] * 3)
        self._noisy = bool(self._sigma.any())
        #: Constant force offset (site frame, N).
        self.bias = np.array(config.bias_n, dtype=float)
        self._drift = np.array(config.drift_n_per_s, dtype=float)
        self._drifting = bool(self._drift.any())
        #: The reading from which the drift grows (`start_trial` moves it to the trial's start).
        self._drift_from = 0
        self._offset = self.bias.copy()
        self._delay_steps = round(config.latency_s / self.dt)
        self._ring = np.zeros((self._delay_steps, 6))
        self._delayed = np.zeros(6)
        self._saturation = float(config.saturation_n)
        self._dropout_rate = float(config.dropout_rate_hz)
        self._dropout_s = float(config.dropout_s)
        self._dropout_rng = rng.spawn(1)[0] if self._dropout_rate > 0 else None
        self._next_dropout_s = self._draw_gap(0.0)
        self._frozen_until_s = -math.inf
        #: No fault configured: a reading is `fused.force_world` alone (the rig's fused
        #: step takes it then).
        self._plain = not (self._drifting or self._delay_steps or self._saturation > 0 or self._dropout_rate > 0)
        # Readings taken so far and the next noise row, as one int64 vector (the rig's
        # fused step advances them).
        self._counts = np.zeros(2, np.int64)
        #: Whether the latest reading is a frozen (dropped) one.
        self.dropped = False
        self._zero6 = np.zeros(6)
        self._block = np.zeros((_NOISE_BLOCK, 6))
        self._cursor = _NOISE_BLOCK
        #: Latest reading [force; torque] in the ft_site frame (N, N·m).
        self.wrench = np.zeros(6)
        self.force = self.wrench[:3]
        self.torque = self.wrench[3:]
        self._world = np.zeros(3)

    @property
    def readings(self) -> int:
        """Readings taken so far; reading k is taken k·dt after the first."""
        return int(self._counts[0])

    @readings.setter
    def readings(self, value: int) -> None:
        self._counts[0] = value

    @property
    def _cursor(self) -> int:
        return int(self._counts[1])

    @_cursor.setter
    def _cursor(self, value: int) -> None:
        self._counts[1] = value

    def _draw_gap(self, after_s: float) -> float:
        if self._dropout_rng is None:
            return math.inf
        return after_s + float(self._dropout_rng.exponential(1.0 / self._dropout_rate))

    def _next_noise(self) -> np.ndarray:
        if not self._noisy:
            return self._zero6
        if self._cursor == _NOISE_BLOCK:
            self.refill_noise()
        cursor = self._cursor
        self._cursor = cursor + 1
        return self._block[cursor]

    def refill_noise(self) -> None:
        """Draw the next block of noise rows (when the last one is used up)."""
        self._block[:] = self.rng.standard_normal((_NOISE_BLOCK, 6))
        self._block *= self._sigma
        self._cursor = 0

    def start_trial(self) -> None:
        """The trial starts now (after the grasp and the load measurement): the drift
        grows from here (`drift_n_per_s` is linear from the trial's start)."""
        self._drift_from = self.readings

    def force_world(self) -> np.ndarray:
        """Read the sensor (into `wrench`, site frame) and return the force the sensor
        plate exerts on the gripper in the world frame (N)."""
        if self._plain:
            fused.force_world(self._raw, self._next_noise(), self.bias, self._site_rotation, self.wrench,
                                self._world)
            self.readings += 1
            return self._world
        return self._faulty_reading()

    def _faulty_reading(self) -> np.ndarray:
        k = self.readings
        self.readings += 1
        t = k * self.dt
        noise = self._next_noise()
        raw = self._raw
        if self._delay_steps:
            if k == 0:  # before the first reading the sensor has read this all along
                self._ring[:] = raw
            slot = k % self._delay_steps
            self._delayed[:] = self._ring[slot]
            self._ring[slot] = raw
            raw = self._delayed
        if t >= self._next_dropout_s:
            # Starts that fall inside a dropout are absorbed by it; the next gap is
            # drawn from its end (memoryless, so starts stay a Poisson process).
            self._frozen_until_s = self._next_dropout_s + self._dropout_s
            self._next_dropout_s = self._draw_gap(self._frozen_until_s)
        self.dropped = k > 0 and t < self._frozen_until_s
        if self.dropped:  # the last delivered reading, seen through today's rotation
            np.matmul(self._site_rotation, self.force, out=self._world)
            return self._world
        if self._drifting:
            np.multiply(self._drift, (k - self._drift_from) * self.dt, out=self._offset)
            self._offset += self.bias
        fused.force_world(raw, noise, self._offset, self._site_rotation, self.wrench, self._world)
        if self._saturation > 0:
            np.clip(self.force, -self._saturation, self._saturation, out=self.force)
            np.matmul(self._site_rotation, self.force, out=self._world)
        return self._world


class LoadMeter:
    """Measures the object load L from the F/T sensor while the robot holds still.

    L = mean over the window of the upward F/T force minus the gripper's own weight
    (known from the robot model, as a real sensor is tared with the hand mounted).
    A constant vertical offset of the reading enters L and so cancels in the
    observer; see the `handover_sim.sensing.ft` docstring for what does not.
    """

    def __init__(self, gripper_mass_kg: float) -> None:
        self._gripper_weight = gripper_mass_kg * GRAVITY
        self._sum = 0.0
        self._count = 0

    def add(self, force_world: np.ndarray) -> None:
        self._sum += float(force_world[2])
        self._count += 1

    @property
    def load_n(self) -> float:
        if self._count == 0:
            raise RuntimeError("no F/T samples collected for the load measurement")
        return self._sum / self._count - self._gripper_weight
