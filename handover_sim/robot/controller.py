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

from handover_sim.robot import fused
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.robot.dynamics import fold_gains
from handover_sim.robot.fused import (GRIP_COMMAND, GRIP_GOAL, GRIP_OPEN_IN, GRIP_OPEN_M, GRIP_SIZE, GRIP_STEP,
                                      gripper_step)
from handover_sim.robot.model import FINGER_OPEN_M, ArmState, RobotIndex


def clip_velocity(u_raw: np.ndarray, v_max: float) -> np.ndarray:
    """Paper eq. (velocity-dynamics): scale u_raw down to norm v_max if it exceeds it."""
    norm = math.sqrt(float(u_raw @ u_raw))
    return u_raw if norm <= v_max else u_raw * (v_max / norm)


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
        #: The per-step scalars of `fused.control_step`, as the fused rig step reads them.
        self._gains = np.array([self._filter, self.k, self.v_max, self.damping, self._kp_rot])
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
        self._z = np.zeros(20)
        self._w = np.zeros((7, 20))
        self._c = np.zeros(7)
        self._version = -1
        dofs = slice(int(index.dof[0]), int(index.dof[0]) + 7)
        self._bias = data.qfrc_bias[dofs]
        actuators = index.actuators
        if not np.array_equal(actuators, np.arange(actuators[0], actuators[0] + 7)):
            raise ValueError("the arm's torque actuators must be contiguous")
        self._ctrl = data.ctrl[int(actuators[0]):int(actuators[0]) + 7]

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
        self._version = -1

    def set_target(self, reference_m: np.ndarray) -> None:
        """Set the desired reference position r_d (m, world)."""
        self.target[:] = reference_m

    def _fold_gains(self, state: ArmState) -> None:
        fold_gains(state.jacobian, state.lambda6, state.nullspace, self.posture, self._gain_diag, self._kn, self._dn,
                   self.load_n, self._w, self._c)
        self._version = state.dynamics_version

    def apply(self, state: ArmState) -> None:
        """Advance the reference filter one step and write the 7 joint torques (N·m)
        into ``data.ctrl`` (the arithmetic is `fused.control_step`)."""
        if self._version != state.dynamics_version:
            self._fold_gains(state)
        fused.control_step(
            self.target, self.reference, self.desired_velocity, state.position, self.orientation,
            state.rotation, state.qpos, state.qvel, self._w, self._c, self._bias, self._z, self._ctrl,
            self._filter, self.k, self.v_max, self.damping, self._kp_rot,
        )


#: The Franka Hand's release command latency (s): see `Gripper` for the measurements
#: behind it. An experiment file's `[robot] gripper_latency_s` (RobotSettings) sets it.
GRIPPER_LATENCY_S = 0.75


class Gripper:
    """Franka Hand commands: close at constant speed until the 70 N force limit
    holds the object, open at constant speed.

    The servo target (half-opening per finger) moves at `speed_mps`. A release takes
    effect `release_latency_s` after it is commanded: the Franka Hand is driven through
    its own non-real-time command interface, and users measure 0.5–1 s from a move or
    grasp command to the start of the motion (libfranka issues 177 and 226, franky
    issue 76: `move_async` blocks ~0.5 s, gello issue 54: 0.5–1 s); we take 0.75 s, the
    middle of that range. (Until session 3 it was 0.5 s, the low end; on the 12-person
    calibration draw the middle raised force_thr's success on direct grasps, whose
    grip is still building 0.5 s after the first touch. Pilot-side figures are in the
    issue 6 closing note.) Then the squeeze stops at once (the target jumps to the fingers'
    position) and the fingers open to 0.08 m.
    """

    def __init__(self, model: mujoco.MjModel, index: RobotIndex, *, speed_mps: float = 0.05,
                 release_latency_s: float = GRIPPER_LATENCY_S) -> None:
        if not (math.isfinite(release_latency_s) and release_latency_s >= 0):
            raise ValueError(f"release_latency_s must be a finite number ≥ 0, got {release_latency_s!r}")
        self.index = index
        self.dt = float(model.opt.timestep)
        self.speed = speed_mps
        self.release_latency_s = release_latency_s
        # The state as one vector (`fused.gripper_step` advances it, in the rig's fused
        # step too): servo target, goal, steps until a pending release (−1: none), the
        # target's move per step, the open half-opening.
        self._state = np.zeros(GRIP_SIZE)
        self._state[GRIP_OPEN_IN] = -1.0
        self._state[GRIP_STEP] = self.speed * self.dt
        self._state[GRIP_OPEN_M] = FINGER_OPEN_M
        self.command = FINGER_OPEN_M
        self.goal = FINGER_OPEN_M
        left, right = (int(i) for i in index.finger_qpos)
        self._left, self._right = slice(left, left + 1), slice(right, right + 1)
        act = int(index.gripper_actuator)
        self._act = slice(act, act + 1)

    @property
    def command(self) -> float:
        """The servo target, half-opening per finger (m)."""
        return float(self._state[GRIP_COMMAND])

    @command.setter
    def command(self, value: float) -> None:
        self._state[GRIP_COMMAND] = value

    @property
    def goal(self) -> float:
        """Where the servo target is moving (m): 0 squeezing, FINGER_OPEN_M opening."""
        return float(self._state[GRIP_GOAL])

    @goal.setter
    def goal(self, value: float) -> None:
        self._state[GRIP_GOAL] = value

    @property
    def _open_in(self) -> int | None:
        steps = self._state[GRIP_OPEN_IN]
        return None if steps < 0 else int(steps)

    @_open_in.setter
    def _open_in(self, steps: int | None) -> None:
        self._state[GRIP_OPEN_IN] = -1.0 if steps is None else float(steps)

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

    def open(self, data: mujoco.MjData, *, immediately: bool = False) -> None:
        """Release: after the command latency (or now), stop squeezing and open."""
        self._open_in = 0 if immediately else round(self.release_latency_s / self.dt)
        if self._open_in == 0:
            self._start_opening(data)

    def _start_opening(self, data: mujoco.MjData) -> None:
        self._open_in = None
        self.command = float(data.qpos[self.index.finger_qpos].mean())
        self.goal = FINGER_OPEN_M

    @property
    def is_open(self) -> bool:
        return self.goal == FINGER_OPEN_M

    @property
    def release_latency_steps(self) -> int:
        """Steps from a release command to the fingers starting to open."""
        return round(self.release_latency_s / self.dt)

    def opens_within(self, steps: int) -> bool:
        """The fingers started to open, or start within ``steps`` steps (after a release)."""
        return self._open_in is None or self._open_in <= steps

    @property
    def release_pending(self) -> bool:
        """A release was commanded and the fingers have not started to open yet."""
        return self._state[GRIP_OPEN_IN] >= 0.0

    def apply(self, data: mujoco.MjData) -> None:
        """One step: a pending release counts down (then the fingers start to open), the
        servo target moves by at most `speed_mps`·dt towards the goal, into ``data.ctrl``."""
        gripper_step(self._state, data.qpos[self._left], data.qpos[self._right], data.ctrl[self._act])
