"""The human hand in a scene: building it into a spec, and driving/reading it at run time.

``add_human_hand`` attaches ``assets/human_hand.xml`` to a scene ``MjSpec`` with the
participant's arm impedance set on the actuators and the arm base at the participant's
shoulder. ``HumanHand`` wraps the compiled model: it writes the impedance target and
the pad forces (``apply``), and reads back what the human feels (``sense``) and the
contact forces of the hand on the object (``contacts``, for the ground-truth labels).

Frames: world axes throughout. The target pose is the grasp centre (site ``grasp``)
position and the wrist angles yaw, pitch, roll (rad; the hinge chain is yaw about z,
then roll about x, then pitch about the hand's y: R = Rz(yaw) Rx(roll) Ry(pitch)); at
zero angles the palm faces −x and the pads close along y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from handover_sim import paths
from handover_sim.errors import ModelError

#: Name prefix of the hand's elements in a composed scene.
PREFIX = "human_"
#: Arm actuators in ctrl order: slides x, y, z then hinges yaw, pitch, roll.
ARM_ACTUATORS: tuple[str, ...] = ("x", "y", "z", "yaw", "pitch", "roll")
#: Pad actuators: ctrl = closing force in N.
PAD_ACTUATORS: tuple[str, ...] = ("thumb", "index", "middle")
#: Which hand part each collision geom belongs to.
GEOM_PARTS: dict[str, str] = {"palm": "palm", "thumb_pad": "thumb", "index_pad": "finger", "middle_pad": "finger"}

Part = Literal["palm", "thumb", "finger"]

# Geometry and pad dynamics of assets/human_hand.xml that the agent plans with
# (tests/human/test_hand.py checks them against the compiled model).
#: Distance from the grasp centre to the palm face, along the palm normal (m).
PALM_FACE_OFFSET_M = 0.035
#: Half extent of the palm face along the hand's z axis (m).
PALM_HALF_HEIGHT_M = 0.045
#: Damping of the pad joints (N·s/m): free closing speed = force / damping.
FINGER_DAMPING_N_S_PER_M = 10.0


def hand_mjcf():
    """The standalone hand + arm model."""
    return paths.ASSETS / "human_hand.xml"


@dataclass(frozen=True, kw_only=True)
class HandParams:
    """Participant-specific physical parameters of the hand in a scene."""

    #: Translational stiffness K_h = kp of the slide actuators (N/m).
    stiffness_n_per_m: float
    #: Damping over critical; kv = ζ · 2√(K m_eff) per joint (dimensionless).
    damping_ratio: float
    #: Wrist stiffness = kp of the hinge actuators (N·m/rad).
    rot_stiffness_nm_per_rad: float
    #: Arm base (shoulder) in world (m).
    shoulder_pos_m: tuple[float, float, float]
    #: Hand rest position (grasp centre at q = 0) minus the shoulder (m).
    rest_offset_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("stiffness_n_per_m", "damping_ratio", "rot_stiffness_nm_per_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"HandParams.{name} must be > 0, got {v}")

    @classmethod
    def from_profile(cls, profile, handover_point_m) -> "HandParams":
        """From a ``ParticipantProfile``; the shoulder is placed relative to the
        handover point (the announced object location, world, m)."""
        shoulder = np.asarray(handover_point_m, float) + np.asarray(profile.placement.shoulder_offset_m)
        return cls(
            stiffness_n_per_m=profile.arm.stiffness_n_per_m,
            damping_ratio=profile.arm.damping_ratio,
            rot_stiffness_nm_per_rad=profile.arm.rot_stiffness_nm_per_rad,
            shoulder_pos_m=tuple(float(c) for c in shoulder),
            rest_offset_m=profile.placement.rest_offset_m,
        )


def load_hand_spec(params: HandParams | None = None) -> mujoco.MjSpec:
    """The hand's own spec, with ``params`` (if given) applied to placement and gains.

    Damping derivation: each arm joint is a mass–spring–damper with the joint-space
    inertia M_ii at the rest pose (1.01 / 1.00 / 0.99 kg for x / y / z; 2.4e-3–3.7e-3
    kg·m² for the wrist), so kv = ζ · 2√(kp · M_ii) gives the participant's damping
    ratio ζ exactly at rest.
    """
    spec = mujoco.MjSpec.from_file(str(hand_mjcf()))
    if params is None:
        return spec
    spec.body("base").pos = list(params.shoulder_pos_m)
    spec.body("arm_x").pos = list(params.rest_offset_m)
    inertia = joint_inertia(spec.compile())
    for name in ARM_ACTUATORS:
        kp = params.stiffness_n_per_m if name in ("x", "y", "z") else params.rot_stiffness_nm_per_rad
        kv = params.damping_ratio * 2.0 * math.sqrt(kp * inertia[name])
        spec.actuator(name).set_to_position(kp=kp, kv=kv)
    return spec


def joint_inertia(model: mujoco.MjModel, prefix: str = "") -> dict[str, float]:
    """Diagonal of the joint-space inertia at qpos0 for the arm joints (kg or kg·m²)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return {
        name: float(full[model.jnt_dofadr[model.joint(prefix + name).id], model.jnt_dofadr[model.joint(prefix + name).id]])
        for name in ARM_ACTUATORS
    }


def add_human_hand(
    parent: mujoco.MjSpec | mujoco.MjsBody,
    params: HandParams,
    *,
    prefix: str = PREFIX,
    scene: mujoco.MjSpec | None = None,
) -> mujoco.MjsBody:
    """Attach the hand to ``parent`` (a scene spec → its world body, or a body of
    ``scene``) and return the attached base body.

    All names get ``prefix`` (``human_palm``, ``human_x`` …, default classes too). The
    hand's ``<option>`` is replaced by the scene's, so attaching raises no conflict
    warning; when ``parent`` is a body, pass its spec as ``scene`` for that (MuJoCo does
    not expose a body's spec).
    """
    spec = load_hand_spec(params)
    if isinstance(parent, mujoco.MjSpec):
        scene, body = parent, parent.worldbody
    else:
        body = parent
    if scene is not None:
        spec.option.timestep = scene.option.timestep
        spec.option.integrator = scene.option.integrator
    frame = body.add_frame()
    return frame.attach_body(spec.body("base"), prefix, "")


@dataclass(frozen=True, kw_only=True)
class HandContact:
    """One contact between a hand geom and the object."""

    part: Part
    #: The hand geom's id.
    geom: int
    #: Contact point (world, m).
    pos_m: np.ndarray
    #: Unit normal pointing from the hand into the object (world).
    normal: np.ndarray
    #: Normal force (N, ≥ 0).
    normal_force_n: float
    #: Full contact force of the hand on the object (world, N).
    force_n: np.ndarray
    #: Sliding friction coefficient of the contact (after MuJoCo's combination rule).
    friction: float


@dataclass(frozen=True, kw_only=True)
class HumanSense:
    """What the human feels at one instant (the agent's only input)."""

    t_s: float
    #: Grasp centre (world, m) and hand rotation matrix (world ← hand).
    grasp_pos_m: np.ndarray
    hand_xmat: np.ndarray
    #: Summed normal force of the object on each part (N).
    palm_n: float
    thumb_n: float
    #: Index + middle (``finger_n``), and each finger pad alone (N).
    finger_n: float
    index_n: float
    middle_n: float
    #: Total contact force of the object on the hand (world, N); −z component = felt load.
    force_on_hand_n: np.ndarray
    #: The object pose (world): only meaningful to the agent while it touches the object.
    object_pos_m: np.ndarray
    object_xmat: np.ndarray
    #: True when any hand geom touches something other than the object (robot, floor).
    touching_other: bool


@dataclass(frozen=True, kw_only=True)
class HandCommand:
    """What the agent sets each step: the impedance target and the pad forces."""

    #: Grasp centre target (world, m).
    target_pos_m: np.ndarray
    #: Wrist target angles yaw, pitch, roll (rad).
    target_rpy_rad: np.ndarray
    #: Closing forces of thumb, index, middle pads (N; negative opens).
    pad_force_n: np.ndarray


class HumanHand:
    """Run-time access to the hand in a compiled scene (names ``<prefix><element>``)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *, prefix: str = PREFIX) -> None:
        self.model, self.data, self.prefix = model, data, prefix
        try:
            self._arm_act = np.array([model.actuator(prefix + n).id for n in ARM_ACTUATORS])
            self._pad_act = np.array([model.actuator(prefix + n).id for n in PAD_ACTUATORS])
            self._arm_qadr = np.array([model.jnt_qposadr[model.joint(prefix + n).id] for n in ARM_ACTUATORS])
            self._pad_qadr = np.array([model.jnt_qposadr[model.joint(prefix + n).id] for n in PAD_ACTUATORS])
            self._grasp_site = model.site(prefix + "grasp").id
            self._palm_site = model.site(prefix + "palm_centre").id
            self._hand_body = model.body(prefix + "hand").id
            base = model.body(prefix + "base").id
        except KeyError as err:
            raise ModelError(f"the scene has no human hand with prefix {prefix!r}: {err}") from None
        self.geom_part: dict[int, str] = {model.geom(prefix + g).id: p for g, p in GEOM_PARTS.items()}
        self._index_geom = model.geom(prefix + "index_pad").id
        self._middle_geom = model.geom(prefix + "middle_pad").id
        hand_bodies = {i for i in range(model.nbody) if _is_descendant(model, i, base)}
        self.hand_geoms = {g for g in range(model.ngeom) if model.geom_bodyid[g] in hand_bodies}
        # Grasp centre at q = 0 (the rest pose): slide ctrl = target − rest.
        probe = mujoco.MjData(model)
        mujoco.mj_kinematics(model, probe)
        self.rest_pos_m = probe.site_xpos[self._grasp_site].copy()
        if not np.allclose(probe.xmat[base].reshape(3, 3), np.eye(3), atol=1e-9):
            raise ModelError("the human arm base must be world-aligned (its slides move along world x, y, z)")
        self.stiffness_n_per_m = float(model.actuator_gainprm[self._arm_act[0], 0])
        self.rot_stiffness_nm_per_rad = float(model.actuator_gainprm[self._arm_act[3], 0])
        self._ctrl_lo = model.actuator_ctrlrange[self._arm_act, 0].copy()
        self._ctrl_hi = model.actuator_ctrlrange[self._arm_act, 1].copy()
        self._pad_lo = model.actuator_ctrlrange[self._pad_act, 0].copy()
        self._pad_hi = model.actuator_ctrlrange[self._pad_act, 1].copy()

    # --------------------------------------------------------------------- commands

    def rest_command(self) -> HandCommand:
        """Hold the rest pose with the pads open by 1 N."""
        return HandCommand(
            target_pos_m=self.rest_pos_m.copy(), target_rpy_rad=np.zeros(3), pad_force_n=np.full(3, -1.0)
        )

    def apply(self, command: HandCommand) -> None:
        """Write the command into ``data.ctrl`` (clipped to the actuators' ranges)."""
        ctrl = np.concatenate([np.asarray(command.target_pos_m) - self.rest_pos_m, command.target_rpy_rad])
        self.data.ctrl[self._arm_act] = np.clip(ctrl, self._ctrl_lo, self._ctrl_hi)
        self.data.ctrl[self._pad_act] = np.clip(command.pad_force_n, self._pad_lo, self._pad_hi)

    def reset(self, data: mujoco.MjData | None = None) -> None:
        """Put the arm at rest, pads open (qpos, qvel and ctrl)."""
        data = data if data is not None else self.data
        data.qpos[self._arm_qadr] = 0.0
        data.qpos[self._pad_qadr] = 0.0
        self.apply(self.rest_command())

    # ------------------------------------------------------------------------ state

    def palm_position(self) -> np.ndarray:
        """Palm centre (world, m): what the robot's camera tracks."""
        return self.data.site_xpos[self._palm_site].copy()

    def grasp_position(self) -> np.ndarray:
        """Grasp centre between the pads (world, m)."""
        return self.data.site_xpos[self._grasp_site].copy()

    def hand_xmat(self) -> np.ndarray:
        return self.data.xmat[self._hand_body].reshape(3, 3).copy()

    def pad_closure_m(self) -> np.ndarray:
        """Pad joint positions (0 open … 0.085 closed at the centre), thumb/index/middle."""
        return self.data.qpos[self._pad_qadr].copy()

    def object_geoms(self, object_body: int | str) -> set[int]:
        """Geoms of the object's body and its descendants."""
        root = self.model.body(object_body).id if isinstance(object_body, str) else int(object_body)
        bodies = {i for i in range(self.model.nbody) if _is_descendant(self.model, i, root)}
        return {g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] in bodies}

    def contacts(self, object_geoms: set[int]) -> list[HandContact]:
        """Contacts of the hand's collision geoms with the object, forces on the object."""
        out = []
        f6 = np.zeros(6)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 in self.geom_part and g2 in object_geoms:
                geom, sign = g1, 1.0
            elif g2 in self.geom_part and g1 in object_geoms:
                geom, sign = g2, -1.0
            else:
                continue
            mujoco.mj_contactForce(self.model, self.data, i, f6)
            frame = c.frame.reshape(3, 3)
            # mj_contactForce: force of geom1 on geom2 in the contact frame, whose first
            # axis is the normal pointing from geom1 to geom2.
            force_on_g2 = frame.T @ f6[:3]
            out.append(
                HandContact(
                    part=self.geom_part[geom],
                    geom=geom,
                    pos_m=c.pos.copy(),
                    normal=sign * frame[0].copy(),
                    normal_force_n=float(f6[0]),
                    force_n=sign * force_on_g2,
                    friction=float(c.friction[0]),
                )
            )
        return out

    def touching_other(self, object_geoms: set[int]) -> bool:
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in self.hand_geoms and g2 not in object_geoms and g2 not in self.hand_geoms) or (
                g2 in self.hand_geoms and g1 not in object_geoms and g1 not in self.hand_geoms
            ):
                return True
        return False

    def sense(self, object_body: int | str, t_s: float, *, object_geoms: set[int] | None = None) -> HumanSense:
        """The human's touch at time ``t_s`` (pass ``object_geoms`` to skip the lookup)."""
        geoms = object_geoms if object_geoms is not None else self.object_geoms(object_body)
        sums = {"palm": 0.0, "thumb": 0.0, "finger": 0.0}
        pads = {self._index_geom: 0.0, self._middle_geom: 0.0}
        total = np.zeros(3)
        for c in self.contacts(geoms):
            sums[c.part] += c.normal_force_n
            if c.geom in pads:
                pads[c.geom] += c.normal_force_n
            total -= c.force_n
        body = self.model.body(object_body).id if isinstance(object_body, str) else int(object_body)
        return HumanSense(
            t_s=float(t_s),
            grasp_pos_m=self.grasp_position(),
            hand_xmat=self.hand_xmat(),
            palm_n=sums["palm"],
            thumb_n=sums["thumb"],
            finger_n=sums["finger"],
            index_n=pads[self._index_geom],
            middle_n=pads[self._middle_geom],
            force_on_hand_n=total,
            object_pos_m=self.data.xpos[body].copy(),
            object_xmat=self.data.xmat[body].reshape(3, 3).copy(),
            touching_other=self.touching_other(geoms),
        )


def _is_descendant(model: mujoco.MjModel, body: int, root: int) -> bool:
    while True:
        if body == root:
            return True
        if body == 0:
            return False
        body = int(model.body_parentid[body])
