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
from handover_sim.physics import GRAVITY_M_PER_S2
from handover_sim.robot.dynamics import arm_inertia, arm_nullspace
from handover_sim.robot.fused import arm_kinematics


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
        # What `fused.arm_kinematics` reads (views into data): the arm dofs' cdof, the
        # subtree com of the TCP body's root.
        self._cdof = data.cdof[dofs]
        self._root_com = data.subtree_com[model.body_rootid[body]]
        self._jac_full = np.zeros((6, model.nv))
        self._minv_jt = np.zeros((6, model.nv))
        self.dynamics_period = dynamics_period
        # Steps until the next dynamics refresh, as an int64 vector (the rig's fused step
        # counts it down).
        self._clock = np.zeros(1, np.int64)
        #: Times the dynamics (Λ, nullspace) were recomputed.
        self.dynamics_version = 0
        #: Arm joint positions and velocities (7,), views into data.
        self.qpos = data.qpos[int(index.qpos[0]):int(index.qpos[0]) + 7]
        self.qvel = data.qvel[dofs]
        #: TCP position (3,) and rotation matrix (3×3), world frame, views into data.
        self.position = data.site_xpos[index.tcp_site]
        self.rotation = data.site_xmat[index.tcp_site].reshape(3, 3)
        #: 6×7 TCP Jacobian (linear rows first) over the arm joints (a view).
        self.jacobian = self._jac_full[:, dofs]
        #: TCP twist [v; ω] and its parts, world frame.
        self.twist = np.zeros(6)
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

    def update(self) -> None:
        """Refresh after `mj_step1` (or `mj_forward`): Jacobian and twist (mj_jacSite's and
        numpy's numbers, compiled: `fused.arm_kinematics`), the dynamics when due."""
        arm_kinematics(self._cdof, self._root_com, self.position, self.qvel, self._jac_full, self._dofs.start,
                       self.twist)
        self.tick()

    def tick(self) -> None:
        """Count one step towards the next dynamics refresh (and refresh if it is due)."""
        clock = self._clock
        if clock[0] == 0:
            self._update_dynamics()
            clock[0] = self.dynamics_period
        clock[0] -= 1

    def refresh(self) -> None:
        """Recompute everything now, including the dynamics (e.g. after a reset)."""
        self._clock[0] = 0
        self.update()

    def _update_dynamics(self) -> None:
        # Only the arm joints move the TCP: the other columns of the Jacobian stay zero
        # (`arm_kinematics` writes the arm's only).
        mujoco.mj_solveM(self.model, self.data, self._minv_jt, self._jac_full)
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
