"""What the robot senses (DESIGN §3): the wrist F/T sensor with Python-side noise,
the momentum-residual observer of the paper's appendix, the object load L, and the
camera estimate of the human hand position.

Policies see only these outputs, never simulator ground truth.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields, replace

import mujoco
import numpy as np

from handover_sim.robot import kernels
from handover_sim.errors import ConfigError
from handover_sim.robot.model import GRAVITY, ArmState, RobotIndex

_NOISE_BLOCK = 1024


@dataclass(frozen=True, kw_only=True)
class SensingConfig:
    """Noise, rates and gains of the robot's sensing."""

    #: F/T force noise σ on the sensor's x, y axes (N); ATI Gamma resolution 1/160 N,
    #: DESIGN start 0.05 N covers electrical noise and vibration.
    force_noise_xy_n: float = 0.05
    #: F/T force noise σ on the sensor's z axis (N); DESIGN start 0.1 N.
    force_noise_z_n: float = 0.1
    #: F/T torque noise σ (N·m); DESIGN start 0.0025 N·m.
    torque_noise_nm: float = 0.0025
    #: Constant force bias per axis (N), drawn once per trial with this σ.
    force_bias_n: float = 0.0
    #: Force drift rate σ per axis (N/s), a random walk.
    force_drift_n_per_s: float = 0.0
    #: Momentum observer gain K (1/s); DESIGN start 50 1/s (time constant 20 ms).
    observer_gain_per_s: float = 50.0
    #: Camera hand-position noise σ per axis (m); DESIGN start 1 cm.
    camera_noise_m: float = 0.01
    #: Camera frame rate (Hz); RealSense L515 at 30 Hz.
    camera_rate_hz: float = 30.0
    #: Camera latency (s): a frame reaches the policy this long after capture.
    camera_latency_s: float = 0.05
    #: How long the robot holds still to measure the load L at the trial start (s).
    load_window_s: float = 0.2

    def __post_init__(self) -> None:
        positive = {"observer_gain_per_s", "camera_rate_hz", "load_window_s"}
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ConfigError(f"must be a finite number, got {value!r}", field=f.name)
            if f.name in positive and value <= 0:
                raise ConfigError(f"must be > 0, got {value!r}", field=f.name)
            if value < 0:
                raise ConfigError(f"must be ≥ 0, got {value!r}", field=f.name)

    def noise_free(self) -> "SensingConfig":
        """The same sensing without any noise, bias or drift (for checks)."""
        return replace(
            self,
            force_noise_xy_n=0.0,
            force_noise_z_n=0.0,
            torque_noise_nm=0.0,
            force_bias_n=0.0,
            force_drift_n_per_s=0.0,
            camera_noise_m=0.0,
        )


class ForceTorqueSensor:
    """Reads ``ft_force``/``ft_torque`` (site frame) and adds noise, bias and drift.

    Noise is drawn in blocks from the trial's generator, so a reading costs an index,
    not a call into numpy's random machinery.
    """

    def __init__(self, data: mujoco.MjData, index: RobotIndex, config: SensingConfig,
                 rng: np.random.Generator, dt: float) -> None:
        if index.ft_torque.start != index.ft_force.stop:
            raise ValueError("ft_force and ft_torque must be adjacent sensors")
        self.rng = rng
        self._raw = data.sensordata[index.ft_force.start:index.ft_torque.stop]
        self._site_rotation = data.site_xmat[index.ft_site].reshape(3, 3)
        self._sigma = np.array([config.force_noise_xy_n, config.force_noise_xy_n, config.force_noise_z_n]
                               + [config.torque_noise_nm] * 3)
        self._noisy = bool(self._sigma.any())
        self._drift_sigma = config.force_drift_n_per_s * math.sqrt(dt)
        self.bias = rng.normal(0.0, config.force_bias_n, 3) if config.force_bias_n > 0 else np.zeros(3)
        self._zero6 = np.zeros(6)
        self._block = np.zeros((_NOISE_BLOCK, 6))
        self._cursor = _NOISE_BLOCK
        #: Latest noisy reading [force; torque] in the ft_site frame (N, N·m).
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
        """Read the sensor (noise, bias, drift into `wrench`, site frame) and return the
        force the sensor plate exerts on the gripper in the world frame (N)."""
        if self._drift_sigma > 0:
            self.bias += self.rng.normal(0.0, self._drift_sigma, 3)
        kernels.force_world(self._raw, self._next_noise(), self.bias, self._site_rotation, self.wrench, self._world)
        return self._world


class MomentumObserver:
    """Paper appendix (momentum observer), translational part, on the rigid body
    gripper + held object:

        r(t) = K [ p(t) − p(0) − ∫₀ᵗ (F_FT + m g + r) ds ],   p = m v,

    so ṙ = K (F_ext − r): r converges to the external force with time constant 1/K.
    For a rigid body the linear-momentum equation m v̇_c = F_FT + F_ext + m g does not
    involve the rotation, so it is the translational rows of the paper's 6-D observer.
    The gripper's com velocity comes from the robot model, v_c = v + ω × R c; the held
    object's mass is L/g with its com taken at the TCP (the robot cannot know where it
    is). p is linear in q̇, p = P q̇ with P = m J_p − m_g [R c]× J_r, and P is refreshed
    with the arm's dynamics.
    """

    def __init__(self, gain_per_s: float, dt: float) -> None:
        if not gain_per_s > 0:
            raise ConfigError(f"observer gain must be > 0 1/s, got {gain_per_s!r}", field="observer_gain_per_s")
        self.gain = float(gain_per_s)
        self.dt = float(dt)
        self.force = np.zeros(3)
        self.mass = 0.0
        self._gripper_mass = 0.0
        self._com_offset = np.zeros(3)
        self._momentum_map = np.zeros((3, 7))
        self._version = -1
        # Σ (F_FT + m g + r) dt + p(0): the residual is K (p − this).
        self._reference = np.zeros(3)
        self._weight_dt = np.zeros(3)

    def reset(self, gripper_mass_kg: float, load_n: float, com_offset_body: np.ndarray, state: ArmState) -> None:
        """Start integrating from the current state. `com_offset_body` is the gripper
        com relative to the TCP in the TCP frame (m)."""
        self._gripper_mass = gripper_mass_kg
        self.mass = gripper_mass_kg + max(load_n, 0.0) / GRAVITY
        self._com_offset[:] = com_offset_body
        self._weight_dt[:] = (0.0, 0.0, -GRAVITY * self.mass * self.dt)
        self.force[:] = 0.0
        self._refresh_map(state)
        np.matmul(self._momentum_map, state.qvel, out=self._reference)

    def _refresh_map(self, state: ArmState) -> None:
        cx, cy, cz = state.rotation @ self._com_offset
        skew = np.array([[0.0, -cz, cy], [cz, 0.0, -cx], [-cy, cx, 0.0]])
        jac = state.jacobian
        self._momentum_map[:] = self.mass * jac[:3] - self._gripper_mass * (skew @ jac[3:])
        self._version = state.dynamics_version

    def update(self, state: ArmState, force_world: np.ndarray) -> np.ndarray:
        """One step with the F/T force on the gripper (world, N); returns f (N)."""
        if self._version != state.dynamics_version:
            self._refresh_map(state)
        kernels.observer_step(force_world, self.force, self._reference, self._weight_dt, self._momentum_map,
                              state.qvel, self.dt, self.gain)
        return self.force


def gripper_com_offset(model: mujoco.MjModel, data: mujoco.MjData, index: RobotIndex) -> np.ndarray:
    """The gripper's (F/T subtree) com relative to the TCP, TCP frame (m)."""
    rotation = data.site_xmat[index.tcp_site].reshape(3, 3)
    return rotation.T @ (data.subtree_com[index.ft_body] - data.site_xpos[index.tcp_site])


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


class HandCamera:
    """RGB-D estimate p of the human palm: true position + Gaussian noise, captured at
    `camera_rate_hz` and delivered `camera_latency_s` later."""

    def __init__(self, config: SensingConfig, rng: np.random.Generator) -> None:
        self.period = 1.0 / config.camera_rate_hz
        self.latency = config.camera_latency_s
        self.noise = config.camera_noise_m
        self.rng = rng
        self._pending: deque[tuple[float, np.ndarray]] = deque()
        self._next_capture = 0.0
        self.estimate: np.ndarray | None = None

    def reset(self, time_s: float, true_position: np.ndarray) -> None:
        """Start with one delivered frame (the view before the trial starts)."""
        self._pending.clear()
        self._next_capture = time_s + self.period
        self.estimate = self._measure(true_position)

    def _measure(self, true_position: np.ndarray) -> np.ndarray:
        noise = self.rng.normal(0.0, self.noise, 3) if self.noise > 0 else np.zeros(3)
        return np.asarray(true_position, dtype=float) + noise

    def update(self, time_s: float, true_position: np.ndarray) -> np.ndarray:
        """Capture when a frame is due, deliver frames whose latency has passed."""
        if time_s + 1e-9 >= self._next_capture:
            self._pending.append((self._next_capture + self.latency, self._measure(true_position)))
            self._next_capture += self.period
        while self._pending and self._pending[0][0] <= time_s + 1e-9:
            self.estimate = self._pending.popleft()[1]
        return self.estimate
