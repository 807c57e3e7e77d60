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
from dataclasses import dataclass

import mujoco
import numpy as np

from handover_sim.numba_ext import kernel
from handover_sim.physics import GRAVITY_M_PER_S2
from handover_sim.robot.model import RobotIndex
from handover_sim.sensing.config import FTConfig

__all__ = ["NOISE_BLOCK", "FTArrays", "ForceTorqueSensor", "LoadMeter", "read_ft"]

#: Noise rows drawn per refill: a reading costs an index, not a call into numpy's random
#: machinery (the block's size changes no number: the rows are the generator's stream).
NOISE_BLOCK = 1024
#: Slots of `FTArrays.counts`: readings taken, the next noise row.
READINGS, CURSOR = 0, 1


@kernel
def read_ft(raw: np.ndarray, block: np.ndarray, counts: np.ndarray, noisy: bool, offset: np.ndarray,
            rotation: np.ndarray, wrench: np.ndarray, world: np.ndarray, deliver: bool) -> bool:
    """One F/T reading: takes the next noise row (if ``noisy``) and counts the reading;
    if ``deliver``, ``wrench`` = raw + noise (+ ``offset`` on the force, site frame) and
    ``world`` = its force rotated into the world frame. Returns False, having done
    nothing, when the noise block is used up: refill it and call again."""
    row = counts[CURSOR]
    if noisy:
        if row == NOISE_BLOCK:
            return False
        counts[CURSOR] = row + 1
    counts[READINGS] += 1
    if deliver:
        for i in range(6):
            wrench[i] = raw[i] + (block[row, i] if noisy else 0.0)
        for i in range(3):
            wrench[i] += offset[i]
        for i in range(3):
            world[i] = rotation[i, 0] * wrench[0] + rotation[i, 1] * wrench[1] + rotation[i, 2] * wrench[2]
    return True


@dataclass(frozen=True, eq=False)
class FTArrays:
    """The sensor's state as `read_ft` reads and writes it, allocated once by the sensor
    and never rebound (the rig's compiled step holds their addresses)."""

    #: The noise rows of the current block (NOISE_BLOCK × 6, N and N·m).
    block: np.ndarray
    #: Readings taken so far, the next noise row (int64, slots READINGS, CURSOR).
    counts: np.ndarray
    #: Constant force offset (site frame, N).
    bias: np.ndarray
    #: Latest reading [force; torque] in the ft_site frame (N, N·m).
    wrench: np.ndarray
    #: Its force in the world frame (N).
    world: np.ndarray


class ForceTorqueSensor:
    """Reads ``ft_force``/``ft_torque`` (site frame), adds noise and the configured
    faults (module docstring), and rotates the force into the world frame.

    Noise is drawn in blocks (`NOISE_BLOCK`) from the sensor's own generator; it is drawn
    for every reading, dropped or not, so a dropout setting does not shift the noise
    sequence. Dropout times come from a child of that generator, for the same reason.
    Every reading goes through `read_ft` (the rig's compiled step calls it when no fault
    is configured, this class otherwise).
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
        #: Whether readings get noise (a noise-free config draws none).
        self.noisy = bool(self._sigma.any())
        counts = np.zeros(2, np.int64)
        counts[CURSOR] = NOISE_BLOCK  # the first reading draws the first block
        self._arrays = FTArrays(block=np.zeros((NOISE_BLOCK, 6)), counts=counts,
                                bias=np.array(config.bias_n, dtype=float), wrench=np.zeros(6), world=np.zeros(3))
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
        #: No fault configured: a reading is `read_ft` alone (the rig's compiled step
        #: takes it then).
        self.fault_free = not (self._drifting or self._delay_steps or self._saturation > 0 or self._dropout_rate > 0)
        #: Whether the latest reading is a frozen (dropped) one.
        self.dropped = False
        self.force = self.wrench[:3]
        self.torque = self.wrench[3:]

    @property
    def arrays(self) -> FTArrays:
        """What the compiled step reads (read-only: the arrays are fixed, their contents not)."""
        return self._arrays

    @property
    def bias(self) -> np.ndarray:
        """Constant force offset (site frame, N)."""
        return self._arrays.bias

    @property
    def wrench(self) -> np.ndarray:
        """Latest reading [force; torque] in the ft_site frame (N, N·m)."""
        return self._arrays.wrench

    @property
    def world(self) -> np.ndarray:
        """The latest reading's force on the gripper in the world frame (N)."""
        return self._arrays.world

    @property
    def raw(self) -> np.ndarray:
        """MuJoCo's ``ft_force``/``ft_torque`` readings (a view into data)."""
        return self._raw

    @property
    def site_rotation(self) -> np.ndarray:
        """The sensor site's rotation (world, 3×3, a view into data)."""
        return self._site_rotation

    @property
    def readings(self) -> int:
        """Readings taken so far; reading k is taken k·dt after the first."""
        return int(self._arrays.counts[READINGS])

    def _draw_gap(self, after_s: float) -> float:
        if self._dropout_rng is None:
            return math.inf
        return after_s + float(self._dropout_rng.exponential(1.0 / self._dropout_rate))

    def refill_noise(self) -> None:
        """Draw the next block of noise rows (when the last one is used up)."""
        block = self._arrays.block
        block[:] = self.rng.standard_normal((NOISE_BLOCK, 6))
        block *= self._sigma
        self._arrays.counts[CURSOR] = 0

    def start_trial(self) -> None:
        """The trial starts now (after the grasp and the load measurement): the drift
        grows from here (`drift_n_per_s` is linear from the trial's start)."""
        self._drift_from = self.readings

    def _read(self, raw: np.ndarray, offset: np.ndarray, deliver: bool) -> None:
        a = self._arrays
        while not read_ft(raw, a.block, a.counts, self.noisy, offset, self._site_rotation, a.wrench, a.world,
                          deliver):
            self.refill_noise()

    def force_world(self) -> np.ndarray:
        """Read the sensor (into `wrench`, site frame) and return the force the sensor
        plate exerts on the gripper in the world frame (N)."""
        if self.fault_free:
            self._read(self._raw, self.bias, True)
            return self.world
        return self._faulty_reading()

    def _faulty_reading(self) -> np.ndarray:
        k = self.readings
        t = k * self.dt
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
        world = self.world
        if self.dropped:  # the noise row is used all the same; the last delivered reading,
            self._read(raw, self._offset, False)  # seen through today's rotation
            np.matmul(self._site_rotation, self.force, out=world)
            return world
        if self._drifting:
            np.multiply(self._drift, (k - self._drift_from) * self.dt, out=self._offset)
            self._offset += self.bias
        self._read(raw, self._offset, True)
        if self._saturation > 0:
            np.clip(self.force, -self._saturation, self._saturation, out=self.force)
            np.matmul(self._site_rotation, self.force, out=world)
        return world


class LoadMeter:
    """Measures the object load L from the F/T sensor while the robot holds still.

    L = mean over the window of the upward F/T force minus the gripper's own weight
    (known from the robot model, as a real sensor is tared with the hand mounted).
    A constant vertical offset of the reading enters L and so cancels in the
    observer; see the `handover_sim.sensing.ft` docstring for what does not.
    """

    def __init__(self, gripper_mass_kg: float) -> None:
        self._gripper_weight = gripper_mass_kg * GRAVITY_M_PER_S2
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
