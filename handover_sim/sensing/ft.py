"""The wrist F/T sensor's reading (noise in the sensor frame) and the load L it
measures while the robot holds still."""

from __future__ import annotations

import mujoco
import numpy as np

from handover_sim.robot import kernels
from handover_sim.robot.model import GRAVITY, RobotIndex
from handover_sim.sensing.config import FTConfig

__all__ = ["ForceTorqueSensor", "LoadMeter"]

_NOISE_BLOCK = 1024


class ForceTorqueSensor:
    """Reads ``ft_force``/``ft_torque`` (site frame) and adds noise.

    Noise is drawn in blocks from the sensor's own generator, so a reading costs an
    index, not a call into numpy's random machinery.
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
        self.bias = np.zeros(3)
        self._zero6 = np.zeros(6)
        self._block = np.zeros((_NOISE_BLOCK, 6))
        self._cursor = _NOISE_BLOCK
        #: Latest reading [force; torque] in the ft_site frame (N, N·m).
        self.wrench = np.zeros(6)
        self.force = self.wrench[:3]
        self.torque = self.wrench[3:]
        self._world = np.zeros(3)

    def _next_noise(self) -> np.ndarray:
        if not self._noisy:
            return self._zero6
        if self._cursor == _NOISE_BLOCK:
            self._block[:] = self.rng.standard_normal((_NOISE_BLOCK, 6))
            self._block *= self._sigma
            self._cursor = 0
        row = self._block[self._cursor]
        self._cursor += 1
        return row

    def force_world(self) -> np.ndarray:
        """Read the sensor (into `wrench`, site frame) and return the force the sensor
        plate exerts on the gripper in the world frame (N)."""
        kernels.force_world(self._raw, self._next_noise(), self.bias, self._site_rotation, self.wrench, self._world)
        return self._world


class LoadMeter:
    """Measures the object load L from the F/T sensor while the robot holds still.

    L = mean over the window of the upward F/T force minus the gripper's own weight
    (known from the robot model, as a real sensor is tared with the hand mounted).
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
