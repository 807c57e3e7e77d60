"""The compliant Cartesian controller (docs/robot.md §2; paper eqs. (reference-dynamics),
(velocity-dynamics), (robot-dynamics)); the Franka Hand is `handover_sim.robot.gripper`.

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

from dataclasses import dataclass

import mujoco
import numpy as np

from handover_sim.numba_ext import kernel
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.robot.dynamics import fold_gains
from handover_sim.robot.model import ArmState, RobotIndex

__all__ = ["CartesianController", "ControllerArrays", "control_step", "rotation_error"]


@dataclass(frozen=True, eq=False)
class ControllerArrays:
    """The controller's state as `control_step` reads and writes it, allocated once by
    the controller and never rebound (the rig's compiled step holds their addresses;
    write into them, ``a[:] = …``)."""

    #: Desired reference r_d, filtered reference r (world, m), desired velocity u (m/s).
    target: np.ndarray
    reference: np.ndarray
    desired_velocity: np.ndarray
    #: The held TCP orientation (world, 3×3).
    orientation: np.ndarray
    #: The folded torque law τ = W z + c + b: W (7×20), c (7), z (20, the step's input).
    w: np.ndarray
    c: np.ndarray
    z: np.ndarray
    #: The per-step scalars: filter gain dt·α, k, v_max, D, ω_n².
    gains: np.ndarray


class CartesianController:
    """Tracks a desired reference position r_d with the paper's compliant controller.

    The torque law above is linear in z = [D u; ω_n² e_R; q; q̇] once J, Λ₆ and N are
    fixed, so it is folded into one 7×20 matrix W and offset c whenever the arm state
    refreshes its dynamics, and each step costs one matrix-vector product:
        τ = W z + c + b,  W = [JᵀΛ₆ | −K_n N | −JᵀΛ₆ G J − D_n N],  c = K_n N q₀ + L J_zᵀ
    with G = diag(D, D, D, 2ζω_n, 2ζω_n, 2ζω_n).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, index: RobotIndex,
                 config: ControllerConfig) -> None:
        self.model = model
        self.index = index
        self.config = config
        self.dt = float(model.opt.timestep)
        self._filter = self.dt * config.alpha_per_s
        self.k = config.position_gain_per_s
        self.v_max = config.max_velocity_mps
        self.damping = config.velocity_damping_per_s
        w = config.orientation_frequency_rad_s
        self._kp_rot = w * w
        self._kd_rot = 2.0 * config.orientation_damping_ratio * w
        self._gain_diag = np.array([self.damping] * 3 + [self._kd_rot] * 3)
        self._arrays = ControllerArrays(
            target=np.zeros(3), reference=np.zeros(3), desired_velocity=np.zeros(3), orientation=np.eye(3),
            w=np.zeros((7, 20)), c=np.zeros(7), z=np.zeros(20),
            gains=np.array([self._filter, self.k, self.v_max, self.damping, self._kp_rot]))
        self._kn = config.nullspace_stiffness_nm_per_rad
        self._dn = config.nullspace_damping_nms_per_rad
        self.posture = np.zeros(7)
        #: Object load L (N) added to gravity compensation at the TCP.
        self.load_n = 0.0
        #: The `ArmState.dynamics_version` W and c were folded for (−1: fold before the next step).
        self.folded_version = -1
        actuators = index.actuators
        if not np.array_equal(actuators, np.arange(actuators[0], actuators[0] + 7)):
            raise ValueError("the arm's torque actuators must be contiguous")

    @property
    def arrays(self) -> ControllerArrays:
        """What the compiled step reads (read-only: the arrays are fixed, their contents not)."""
        return self._arrays

    @property
    def target(self) -> np.ndarray:
        """Desired reference r_d (world, m)."""
        return self._arrays.target

    @property
    def reference(self) -> np.ndarray:
        """Filtered reference r (world, m)."""
        return self._arrays.reference

    @property
    def desired_velocity(self) -> np.ndarray:
        """Desired velocity u (world, m/s)."""
        return self._arrays.desired_velocity

    @property
    def orientation(self) -> np.ndarray:
        """The held TCP orientation (world, 3×3)."""
        return self._arrays.orientation

    def reset(self, state: ArmState, *, load_n: float = 0.0) -> None:
        """Hold the current pose: r = r_d = q, orientation and posture as they are now."""
        self.reference[:] = state.position
        self.target[:] = state.position
        self.desired_velocity[:] = 0.0
        self.orientation[:] = state.rotation
        self.posture[:] = state.qpos
        self.set_load(load_n)

    def set_load(self, load_n: float) -> None:
        """The object load L (N) to compensate at the TCP."""
        self.load_n = float(load_n)
        self.folded_version = -1

    def set_target(self, reference_m: np.ndarray) -> None:
        """Set the desired reference position r_d (m, world)."""
        self.target[:] = reference_m

    def fold_gains(self, state: ArmState) -> None:
        """Fold W and c for the arm's current dynamics (when `folded_version` is not
        ``state.dynamics_version``; the rig's step does it before the torques)."""
        arrays = self._arrays
        fold_gains(state.jacobian, state.lambda6, state.nullspace, self.posture, self._gain_diag, self._kn, self._dn,
                   self.load_n, arrays.w, arrays.c)
        self.folded_version = state.dynamics_version


# ------------------------------------------------------------------ the per-step law, compiled
@kernel
def _mat2quat(m: np.ndarray, q: np.ndarray) -> None:
    """Unit quaternion (w, x, y, z) of a 3×3 rotation matrix (MuJoCo's mju_mat2Quat)."""
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        q[0] = 0.5 * math.sqrt(1.0 + trace)
        q[1] = 0.25 * (m[2, 1] - m[1, 2]) / q[0]
        q[2] = 0.25 * (m[0, 2] - m[2, 0]) / q[0]
        q[3] = 0.25 * (m[1, 0] - m[0, 1]) / q[0]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        q[1] = 0.5 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q[0] = 0.25 * (m[2, 1] - m[1, 2]) / q[1]
        q[2] = 0.25 * (m[0, 1] + m[1, 0]) / q[1]
        q[3] = 0.25 * (m[0, 2] + m[2, 0]) / q[1]
    elif m[1, 1] > m[2, 2]:
        q[2] = 0.5 * math.sqrt(1.0 - m[0, 0] + m[1, 1] - m[2, 2])
        q[0] = 0.25 * (m[0, 2] - m[2, 0]) / q[2]
        q[1] = 0.25 * (m[0, 1] + m[1, 0]) / q[2]
        q[3] = 0.25 * (m[1, 2] + m[2, 1]) / q[2]
    else:
        q[3] = 0.5 * math.sqrt(1.0 - m[0, 0] - m[1, 1] + m[2, 2])
        q[0] = 0.25 * (m[1, 0] - m[0, 1]) / q[3]
        q[1] = 0.25 * (m[0, 2] + m[2, 0]) / q[3]
        q[2] = 0.25 * (m[1, 2] + m[2, 1]) / q[3]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= norm


@kernel
def rotation_error(target: np.ndarray, current: np.ndarray, out: np.ndarray) -> None:
    """Rotation vector (world) of R_d Rᵀ: the rotation taking `current` to `target`
    (as MuJoCo's mju_mulMatMatT → mju_mat2Quat → mju_quat2Vel with dt = 1)."""
    rel = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            rel[i, j] = target[i, 0] * current[j, 0] + target[i, 1] * current[j, 1] + target[i, 2] * current[j, 2]
    q = np.empty(4)
    _mat2quat(rel, q)
    sin_half = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if sin_half < 1e-15:
        out[0] = out[1] = out[2] = 0.0
        return
    angle = 2.0 * math.atan2(sin_half, q[0])
    if angle > math.pi:
        angle -= 2.0 * math.pi
    for i in range(3):
        out[i] = q[i + 1] / sin_half * angle


@kernel
def control_step(
    target: np.ndarray, reference: np.ndarray, desired: np.ndarray, position: np.ndarray,
    orientation: np.ndarray, rotation: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
    w: np.ndarray, c: np.ndarray, bias: np.ndarray, z: np.ndarray, ctrl: np.ndarray,
    filter_gain: float, k: float, v_max: float, damping: float, kp_rot: float,
) -> None:
    """One controller step (see `handover_sim.robot.controller`): reference filter, clipped
    desired velocity, orientation error, τ = W z + c + b written into `ctrl`."""
    norm2 = 0.0
    for i in range(3):
        reference[i] += filter_gain * (target[i] - reference[i])  # eq. (reference-dynamics)
        desired[i] = k * (reference[i] - position[i])
        norm2 += desired[i] * desired[i]
    if norm2 > v_max * v_max:  # eq. (velocity-dynamics)
        scale = v_max / math.sqrt(norm2)
        for i in range(3):
            desired[i] *= scale
    error = np.empty(3)
    rotation_error(orientation, rotation, error)
    for i in range(3):
        z[i] = damping * desired[i]
        z[3 + i] = kp_rot * error[i]
    for i in range(7):
        z[6 + i] = qpos[i]
        z[13 + i] = qvel[i]
    for i in range(7):
        total = c[i] + bias[i]
        for j in range(20):
            total += w[i, j] * z[j]
        ctrl[i] = total


