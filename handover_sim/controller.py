"""The compliant Cartesian controller (DESIGN §2; paper eqs. (reference-dynamics),
(velocity-dynamics), (robot-dynamics)) and the Franka Hand's grasp/release commands.

Per 1 kHz step:
    r   ← r + dt·α(r_d − r)                       reference low-pass filter
    u   = k(r − q), clipped to ‖u‖ ≤ v_max          desired velocity
    F   = Λ₆ [D(u − v); ω_n² e_R − 2ζω_n ω]         task wrench (orientation held)
    τ   = Jᵀ F + N(K_n(q₀ − q) − D_n q̇) + b(q, q̇) + J_pᵀ[0, 0, L]
with Λ₆ = (J M⁻¹ Jᵀ)⁻¹, N the dynamically consistent nullspace projector and b the
gravity/Coriolis bias. Substituting into M q̈ + b = τ + Jᵀ f gives, for the
translation, v̇ = D(u − v) + Λ_t⁻¹ f (+ J̇q̇ and rotation coupling, both small):
exactly the paper's planning model with M = Λ_t.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from handover_sim.controller_config import ControllerConfig
from handover_sim.robot import FINGER_OPEN_M, ArmState, RobotIndex


def clip_velocity(u_raw: np.ndarray, v_max: float) -> np.ndarray:
    """Paper eq. (velocity-dynamics): scale u_raw down to norm v_max if it exceeds it."""
    norm = math.sqrt(float(u_raw @ u_raw))
    return u_raw if norm <= v_max else u_raw * (v_max / norm)


def orientation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Rotation vector (world frame) that turns `current` into `target` (both 3×3)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (target @ current.T).ravel())
    error = np.empty(3)
    mujoco.mju_quat2Vel(error, quat, 1.0)
    return error


class CartesianController:
    """Tracks a desired reference position r_d with the paper's compliant controller."""

    def __init__(self, model: mujoco.MjModel, index: RobotIndex, config: ControllerConfig) -> None:
        self.model = model
        self.index = index
        self.config = config
        self.dt = float(model.opt.timestep)
        self.alpha = config.alpha_per_s
        self.k = config.position_gain_per_s
        self.v_max = config.max_velocity_mps
        self.damping = config.velocity_damping_per_s
        w = config.orientation_frequency_rad_s
        self._kp_rot = w * w
        self._kd_rot = 2.0 * config.orientation_damping_ratio * w
        self._kn = config.nullspace_stiffness_nm_per_rad
        self._dn = config.nullspace_damping_nms_per_rad
        #: Filtered reference r, desired reference r_d, desired velocity u (world, m, m/s).
        self.reference = np.zeros(3)
        self.target = np.zeros(3)
        self.desired_velocity = np.zeros(3)
        self.orientation = np.eye(3)
        self.posture = np.zeros(7)
        #: Object load L (N) added to gravity compensation at the TCP.
        self.load_n = 0.0
        self._task = np.zeros(6)

    def reset(self, state: ArmState, *, load_n: float = 0.0) -> None:
        """Hold the current pose: r = r_d = q, orientation and posture as they are now."""
        self.reference[:] = state.position
        self.target[:] = state.position
        self.desired_velocity[:] = 0.0
        self.orientation[:] = state.rotation
        self.posture[:] = state.qpos
        self.load_n = float(load_n)

    def set_target(self, reference_m: np.ndarray) -> None:
        """Set the desired reference position r_d (m, world)."""
        self.target[:] = reference_m

    def compute(self, state: ArmState, data: mujoco.MjData) -> np.ndarray:
        """Advance the reference filter one step and return the 7 joint torques (N·m)."""
        self.reference += (self.dt * self.alpha) * (self.target - self.reference)  # eq. (reference-dynamics)
        self.desired_velocity[:] = clip_velocity(self.k * (self.reference - state.position), self.v_max)
        self._task[:3] = self.damping * (self.desired_velocity - state.velocity)
        self._task[3:] = self._kp_rot * orientation_error(self.orientation, state.rotation) - (
            self._kd_rot * state.angular_velocity
        )
        jac = state.jacobian
        posture = self._kn * (self.posture - state.qpos) - self._dn * state.qvel
        torque = jac.T @ (state.lambda6 @ self._task) + state.nullspace @ posture
        torque += data.qfrc_bias[self.index.dof]
        torque += jac[2] * self.load_n  # J_pᵀ [0, 0, L]: hold the object's weight
        return torque

    def apply(self, state: ArmState, data: mujoco.MjData) -> None:
        """Compute and write the arm torques into ``data.ctrl``."""
        data.ctrl[self.index.actuators] = self.compute(state, data)


class Gripper:
    """Franka Hand commands: close at constant speed until the 70 N force limit
    holds the object, open at constant speed.

    The servo target (half-opening per finger) moves at `speed_mps`; on opening it
    first jumps to the current finger position, so the squeeze stops at once, as the
    real hand's release does.
    """

    def __init__(self, model: mujoco.MjModel, index: RobotIndex, *, speed_mps: float = 0.05) -> None:
        self.index = index
        self.dt = float(model.opt.timestep)
        self.speed = speed_mps
        self.command = FINGER_OPEN_M
        self.goal = FINGER_OPEN_M

    def set_opening(self, data: mujoco.MjData, opening_m: float) -> None:
        """Place fingers and servo at an opening (m) instantly, e.g. at scene setup."""
        half = min(max(opening_m / 2.0, 0.0), FINGER_OPEN_M)
        data.qpos[self.index.finger_qpos] = half
        self.command = self.goal = half
        data.ctrl[self.index.gripper_actuator] = half

    def close(self) -> None:
        """Squeeze: drive the target to fully closed; the force limit sets the grip."""
        self.goal = 0.0

    def grasp(self, width_m: float) -> None:
        """Grasp an object of known width (the Franka grasp action): the servo target
        jumps 5 mm inside the object, where the 140 N tendon force limit is already
        reached (kp · 4 mm), so the full grasp force acts from the first step."""
        self.command = max(width_m / 2.0 - 0.005, 0.0)
        self.goal = 0.0

    def open(self, data: mujoco.MjData) -> None:
        """Release: stop squeezing now, then open to 0.08 m."""
        self.command = float(data.qpos[self.index.finger_qpos].mean())
        self.goal = FINGER_OPEN_M

    @property
    def is_open(self) -> bool:
        return self.goal == FINGER_OPEN_M

    def apply(self, data: mujoco.MjData) -> None:
        step = self.speed * self.dt
        self.command += min(max(self.goal - self.command, -step), step)
        data.ctrl[self.index.gripper_actuator] = self.command
