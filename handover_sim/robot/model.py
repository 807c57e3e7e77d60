"""The FR3 + wrist F/T + Franka Hand model: loading, named indices, and the arm state
read once per control step (shared by the controller and the observer).

Frames: world = robot base frame, z up. Units: m, s, kg, N.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from handover_sim import paths
from handover_sim.errors import ModelError
from handover_sim.numba_ext import fma, kernel
from handover_sim.physics import GRAVITY_M_PER_S2
from handover_sim.robot.dynamics import arm_inertia, arm_nullspace


def _numpy_inverse(a: np.ndarray) -> np.ndarray:
    """``np.linalg.inv(a)`` (float64): its own LAPACK kernel, called without the wrapper's
    error-state context (half its cost on a 6×6); a singular matrix (all NaN out) goes
    through ``np.linalg.inv`` again for its LinAlgError."""
    out = _umath_linalg.inv(a, signature="d->d")
    return out if out[0, 0] == out[0, 0] else np.linalg.inv(a)


try:
    from numpy.linalg import _umath_linalg
    _inverse = _numpy_inverse
except ImportError:  # a numpy without the private module: the public function
    _inverse = np.linalg.inv

ARM_JOINTS: tuple[str, ...] = tuple(f"fr3_joint{i}" for i in range(1, 8))
ARM_ACTUATORS: tuple[str, ...] = tuple(f"fr3_torque{i}" for i in range(1, 8))
FINGER_JOINTS: tuple[str, str] = ("finger_joint1", "finger_joint2")
GRIPPER_ACTUATOR = "gripper"
TCP_SITE = "tcp"
FLANGE_SITE = "flange"
FT_SITE = "ft_site"
FT_FORCE_SENSOR = "ft_force"
FT_TORQUE_SENSOR = "ft_torque"
#: Body whose subtree the F/T sensor weighs (plate + hand + fingers).
FT_BODY = "ft_plate"
GRIPPER_GEOMS: tuple[str, ...] = ("left_pad", "right_pad", "left_finger_collision", "right_finger_collision")

#: The FR3 home posture (rad), reference table.
HOME_QPOS = np.array([0.0, 0.0, 0.0, -np.pi / 2, 0.0, np.pi / 2, -np.pi / 4])
#: Finger travel per finger (m): 0 closed … 0.04 open.
FINGER_OPEN_M = 0.04
GRAVITY = GRAVITY_M_PER_S2  # the one definition is handover_sim.physics


def load_model(path: str | Path | None = None) -> mujoco.MjModel:
    """Compile an MJCF file, turning MuJoCo's parse errors into a `ModelError` naming it."""
    path = Path(path) if path is not None else paths.scene_mjcf()
    if not path.is_file():
        raise ModelError(f"{path}: MJCF file not found")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        raise ModelError(f"{path}: cannot compile MJCF: {err}") from None


def _require(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        label = kind.name.removeprefix("mjOBJ_").lower()
        count = {
            mujoco.mjtObj.mjOBJ_SITE: model.nsite,
            mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
            mujoco.mjtObj.mjOBJ_BODY: model.nbody,
            mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
            mujoco.mjtObj.mjOBJ_SENSOR: model.nsensor,
            mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        }.get(kind, 0)
        names = [mujoco.mj_id2name(model, kind, i) for i in range(count)]
        valid = ", ".join(sorted(n for n in names if n))
        raise ModelError(f"unknown {label} '{name}' in the model; known: {valid}")
    return index


def site_id(model: mujoco.MjModel, name: str) -> int:
    """Index of a named site, or a `ModelError` listing the model's sites."""
    return _require(model, mujoco.mjtObj.mjOBJ_SITE, name)


def body_id(model: mujoco.MjModel, name: str) -> int:
    """Index of a named body, or a `ModelError` listing the model's bodies."""
    return _require(model, mujoco.mjtObj.mjOBJ_BODY, name)


def geom_id(model: mujoco.MjModel, name: str) -> int:
    """Index of a named geom, or a `ModelError` listing the model's geoms."""
    return _require(model, mujoco.mjtObj.mjOBJ_GEOM, name)


@dataclass(frozen=True)
class RobotIndex:
    """Addresses of the robot's named elements in one compiled model."""

    qpos: np.ndarray
    dof: np.ndarray
    actuators: np.ndarray
    gripper_actuator: int
    finger_qpos: np.ndarray
    tcp_site: int
    flange_site: int
    ft_site: int
    ft_force: slice
    ft_torque: slice
    ft_body: int
    #: Mass weighed by the F/T sensor without a payload (kg): plate + hand + fingers.
    gripper_mass_kg: float
    gripper_geoms: frozenset[int]

    @classmethod
    def from_model(cls, model: mujoco.MjModel, *, tcp_site: str = TCP_SITE) -> "RobotIndex":
        joints = [_require(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ARM_JOINTS]
        fingers = [_require(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in FINGER_JOINTS]
        force = _require(model, mujoco.mjtObj.mjOBJ_SENSOR, FT_FORCE_SENSOR)
        torque = _require(model, mujoco.mjtObj.mjOBJ_SENSOR, FT_TORQUE_SENSOR)
        ft_body = body_id(model, FT_BODY)
        f_adr, t_adr = model.sensor_adr[force], model.sensor_adr[torque]
        return cls(
            qpos=np.array([model.jnt_qposadr[j] for j in joints]),
            dof=np.array([model.jnt_dofadr[j] for j in joints]),
            actuators=np.array([_require(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in ARM_ACTUATORS]),
            gripper_actuator=_require(model, mujoco.mjtObj.mjOBJ_ACTUATOR, GRIPPER_ACTUATOR),
            finger_qpos=np.array([model.jnt_qposadr[j] for j in fingers]),
            tcp_site=site_id(model, tcp_site),
            flange_site=site_id(model, FLANGE_SITE),
            ft_site=site_id(model, FT_SITE),
            ft_force=slice(f_adr, f_adr + 3),
            ft_torque=slice(t_adr, t_adr + 3),
            ft_body=ft_body,
            gripper_mass_kg=float(model.body_subtreemass[ft_body]),
            gripper_geoms=frozenset(geom_id(model, g) for g in GRIPPER_GEOMS),
        )


@kernel
def arm_kinematics(cdof: np.ndarray, com: np.ndarray, point: np.ndarray, qvel: np.ndarray, jac: np.ndarray,
                   dof0: int, twist: np.ndarray) -> None:
    """The arm's columns of the TCP Jacobian into ``jac`` (6×nv, linear rows first; the
    others stay zero) and the twist J q̇ into ``twist``. The Jacobian is mj_jacSite's
    operations (rotation rows cdof[0:3], translation rows cdof[3:6] + cdof[0:3] × (point −
    root subtree com)); the twist is numpy's ``jacobian @ qvel`` as OpenBLAS's dgemv_t sums
    7 columns (a 4-wide block as (p0 + p2) + (p1 + p3), then a4x4 + a5x5 + a6x6 with C's
    fused multiply-adds). `tests/rig/test_step.py` checks both bit for bit."""
    o0, o1, o2 = point[0] - com[0], point[1] - com[1], point[2] - com[2]
    for i in range(7):
        a0, a1, a2 = cdof[i, 0], cdof[i, 1], cdof[i, 2]
        col = dof0 + i
        jac[3, col], jac[4, col], jac[5, col] = a0, a1, a2
        jac[0, col] = cdof[i, 3] + (a1 * o2 - a2 * o1)
        jac[1, col] = cdof[i, 4] + (a2 * o0 - a0 * o2)
        jac[2, col] = cdof[i, 5] + (a0 * o1 - a1 * o0)
    for r in range(6):
        p0, p1 = jac[r, dof0] * qvel[0], jac[r, dof0 + 1] * qvel[1]
        p2, p3 = jac[r, dof0 + 2] * qvel[2], jac[r, dof0 + 3] * qvel[3]
        tail = fma(jac[r, dof0 + 6], qvel[6], fma(jac[r, dof0 + 4], qvel[4], jac[r, dof0 + 5] * qvel[5]))
        head = 0.0 + ((p0 + p2) + (p1 + p3))
        twist[r] = head + tail


@kernel
def arm_step(cdof: np.ndarray, com: np.ndarray, point: np.ndarray, qvel: np.ndarray, jac: np.ndarray, dof0: int,
             twist: np.ndarray, clock: np.ndarray) -> bool:
    """`ArmState`'s step after mj_step1: `arm_kinematics`, then the count towards the next
    dynamics refresh. True when the refresh is due (the count is at 0; `ArmState` then
    refreshes and restarts the count), else the count goes one down."""
    arm_kinematics(cdof, com, point, qvel, jac, dof0, twist)
    if clock[0] == 0:
        return True
    clock[0] -= 1
    return False


@dataclass(frozen=True, eq=False)
class ArmArrays:
    """What `arm_step` writes, allocated once by `ArmState` and never rebound (the rig's
    compiled step holds their addresses)."""

    #: 6×nv TCP Jacobian, linear rows first (only the arm's columns are ever non-zero).
    jacobian_full: np.ndarray
    #: TCP twist [v; ω] (world).
    twist: np.ndarray
    #: Steps until the next dynamics refresh (int64, one entry).
    clock: np.ndarray


class ArmState:
    """Kinematics and dynamics at the TCP for one step, computed once and shared.

    Positions and rotations are views into `data` (valid after `mj_step1`); the
    Jacobian and the TCP twist are refreshed every step; the operational-space inertia
    and the nullspace projector every `dynamics_period` steps (they change with the
    configuration only, which moves ≤ 2.5 mm in 25 ms at v_max = 0.1 m/s; refreshing costs ~100 µs), and
    `dynamics_version` counts those refreshes so consumers can update derived gains.
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, index: RobotIndex, *, dynamics_period: int = 25
    ) -> None:
        self.model = model
        self.data = data
        self.index = index
        dof = index.dof
        if not (np.array_equal(dof, np.arange(dof[0], dof[0] + 7))
                and np.array_equal(index.qpos, np.arange(index.qpos[0], index.qpos[0] + 7))):
            raise ModelError("the arm joints' dofs must be contiguous")
        dofs = slice(int(dof[0]), int(dof[0]) + 7)
        self._dofs = dofs
        body = int(model.site_bodyid[index.tcp_site])
        chain, b = set(), body
        while b:
            chain.update(range(model.body_dofadr[b], model.body_dofadr[b] + model.body_dofnum[b]))
            b = int(model.body_parentid[b])
        if not set(range(dofs.start, dofs.stop)) <= chain:
            raise ModelError("the TCP must be moved by all seven arm joints")
        # What `arm_kinematics` reads (views into data): the arm dofs' cdof, the subtree
        # com of the TCP body's root.
        self._cdof = data.cdof[dofs]
        self._root_com = data.subtree_com[model.body_rootid[body]]
        self._arrays = ArmArrays(jacobian_full=np.zeros((6, model.nv)), twist=np.zeros(6),
                                 clock=np.zeros(1, np.int64))
        self._minv_jt = np.zeros((6, model.nv))
        self.dynamics_period = dynamics_period
        #: Times the dynamics (Λ, nullspace) were recomputed.
        self.dynamics_version = 0
        #: Arm joint positions and velocities (7,), views into data.
        self.qpos = data.qpos[int(index.qpos[0]):int(index.qpos[0]) + 7]
        self.qvel = data.qvel[dofs]
        #: TCP position (3,) and rotation matrix (3×3), world frame, views into data.
        self.position = data.site_xpos[index.tcp_site]
        self.rotation = data.site_xmat[index.tcp_site].reshape(3, 3)
        #: 6×7 TCP Jacobian (linear rows first) over the arm joints (a view).
        self.jacobian = self._arrays.jacobian_full[:, dofs]
        #: The TCP twist's parts (`twist`), world frame.
        self.velocity = self.twist[:3]
        self.angular_velocity = self.twist[3:]
        #: 6×6 operational-space inertia Λ₆ = (J M⁻¹ Jᵀ)⁻¹ and its translational
        #: 3×3 counterpart Λ_t = (J_p M⁻¹ J_pᵀ)⁻¹ (the paper's M in eq. robot-dynamics),
        #: both with the held object's mass added.
        self.lambda6 = np.eye(6)
        self.lambda_t = np.eye(3)
        self._inertia = np.zeros((6, 6))  # J M⁻¹ Jᵀ
        self._minv_rows = self._minv_jt[:, dofs]  # (M⁻¹ Jᵀ)ᵀ over the arm dofs, a view
        #: Dynamically consistent nullspace projector for torques, I − Jᵀ Λ₆ J M⁻¹ (7×7).
        self.nullspace = np.eye(7)
        #: Mass of the held object (kg, from the measured load L/g), taken as a point
        #: mass at the TCP: it adds m to Λ's translational block.
        self.payload_mass_kg = 0.0

    @property
    def arrays(self) -> ArmArrays:
        """What the compiled step reads (read-only: the arrays are fixed, their contents not)."""
        return self._arrays

    @property
    def twist(self) -> np.ndarray:
        """TCP twist [v; ω] (world frame, m/s and rad/s)."""
        return self._arrays.twist

    def update(self) -> None:
        """Refresh after `mj_step1` (or `mj_forward`): Jacobian and twist (mj_jacSite's and
        numpy's numbers, compiled: `arm_step`), the dynamics when due."""
        arrays = self._arrays
        if arm_step(self._cdof, self._root_com, self.position, self.qvel, arrays.jacobian_full, self._dofs.start,
                    arrays.twist, arrays.clock):
            self.refresh_dynamics()

    def refresh_dynamics(self) -> None:
        """Recompute the dynamics now and restart the count to the next refresh (what
        `arm_step` asks for when the count is at 0)."""
        self._update_dynamics()
        self._arrays.clock[0] = self.dynamics_period - 1

    def refresh(self) -> None:
        """Recompute everything now, including the dynamics (e.g. after a reset)."""
        self._arrays.clock[0] = 0
        self.update()

    def _update_dynamics(self) -> None:
        # Only the arm joints move the TCP: the other columns of the Jacobian stay zero
        # (`arm_kinematics` writes the arm's only).
        mujoco.mj_solveM(self.model, self.data, self._minv_jt, self._arrays.jacobian_full)
        # numpy's lambda6 = inv(J minv_jt), nullspace = I − Jᵀ (lambda6 minv_jtᵀ), lambda_t =
        # inv(a[:3, :3]), + payload: the products compiled in numpy's order (`dynamics`).
        a, minv_rows = self._inertia, self._minv_rows
        arm_inertia(self.jacobian, minv_rows, a)
        self.lambda6[:] = _inverse(a)
        self.lambda_t[:] = _inverse(a[:3, :3])
        arm_nullspace(self.jacobian, minv_rows, self.lambda6, self.lambda_t, self.payload_mass_kg, self.nullspace)
        self.dynamics_version += 1


def finger_opening(data: mujoco.MjData, index: RobotIndex) -> float:
    """Current opening between the pads (m), 0 … 0.08."""
    return float(data.qpos[index.finger_qpos].sum())
