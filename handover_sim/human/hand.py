"""The human hand at run time: driving it and reading what it feels.

``HumanHand`` wraps the compiled scene's hand (built by
`handover_sim.human.hand_model.add_human_hand`): it writes the impedance target and
the pad forces (``apply``), and reads back what the human feels (``sense``) and the
contact forces of the hand on the object (``contacts``, for the ground-truth labels).

Frames: world axes throughout (see `handover_sim.human.hand_model`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from handover_sim.errors import ModelError
from handover_sim.human.hand_model import ARM_ACTUATORS, GEOM_PARTS, PAD_ACTUATORS, PREFIX, Part


#: Hand parts in the order of `ContactArrays.part` codes.
PART_NAMES: tuple[str, ...] = ("palm", "thumb", "finger")


class ContactArrays(NamedTuple):
    """The hand–object contacts of one step, one row per contact (world frame)."""

    #: Hand part code, index into PART_NAMES.
    part: np.ndarray
    geom: np.ndarray
    pos_m: np.ndarray
    #: Unit normal from the hand into the object.
    normal: np.ndarray
    normal_force_n: np.ndarray
    #: Contact force of the hand on the object (N).
    force_n: np.ndarray
    friction: np.ndarray


_NO_CONTACTS = ContactArrays(np.zeros(0, int), np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0),
                             np.zeros((0, 3)), np.zeros(0))


class HandContact(NamedTuple):
    """One contact between a hand geom and the object (a tuple: built at 1 kHz)."""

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
    #: Pad joint positions, thumb/index/middle (0 open … 0.085 m closed at the centre).
    pad_closure_m: np.ndarray


@dataclass(frozen=True, kw_only=True)
class HandCommand:
    """What the agent sets each step: the impedance target and the pad forces."""

    #: Grasp centre target (world, m).
    target_pos_m: np.ndarray
    #: Wrist target angles yaw, pitch, roll (rad).
    target_rpy_rad: np.ndarray
    #: Closing forces of thumb, index, middle pads (N; negative opens).
    pad_force_n: np.ndarray
    #: Multiplier of the arm's translational damping (co-contraction while holding).
    damping_scale: float = 1.0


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
        self._mask_cache: dict[frozenset, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._contacts_key = None
        self._arrays = _NO_CONTACTS
        self._part_code = np.full(model.ngeom, -1, dtype=int)
        for geom, name in self.geom_part.items():
            self._part_code[geom] = PART_NAMES.index(name)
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
        # Position actuators: force = kp·ctrl − kp·q − kv·q̇, kv in biasprm[2] (negated).
        self._slide_act = self._arm_act[:3]
        self._slide_kv = -model.actuator_biasprm[self._slide_act, 2].copy()
        self._damping_scale = 1.0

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
        if command.damping_scale != self._damping_scale:
            self._damping_scale = float(command.damping_scale)
            self.model.actuator_biasprm[self._slide_act, 2] = -self._slide_kv * self._damping_scale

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

    def _masks(self, object_geoms: set[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-geom lookup arrays (hand part, hand any, object) for a set of object geoms."""
        key = frozenset(object_geoms)
        cached = self._mask_cache.get(key)
        if cached is None:
            n = self.model.ngeom
            part = np.zeros(n, bool)
            part[list(self.geom_part)] = True
            hand = np.zeros(n, bool)
            hand[list(self.hand_geoms)] = True
            obj = np.zeros(n, bool)
            obj[list(object_geoms)] = True
            cached = self._mask_cache[key] = (part, hand, obj)
        return cached

    def contact_arrays(self, object_geoms: set[int]) -> "ContactArrays":
        """The hand–object contacts of this physics step as arrays (computed once per
        step: the human's touch and the firm-grasp label both ask), found with array
        masks rather than a Python loop over every contact."""
        masks = self._masks(object_geoms)
        key = (self.data.time, id(masks))
        if self._contacts_key == key:
            return self._arrays
        data = self.data
        ncon = data.ncon
        arrays = _NO_CONTACTS
        if ncon:
            part, _, obj = masks
            geoms = data.contact.geom[:ncon]
            g1, g2 = geoms[:, 0], geoms[:, 1]
            forward = part[g1] & obj[g2]
            index = np.flatnonzero(forward | (part[g2] & obj[g1]))
            if index.size:
                # Force of geom1 on geom2 in the contact frame (normal from geom1 to
                # geom2 first): efc_force rows for elliptic cones, mj_contactForce else.
                local = self._local_forces(index)
                frames = data.contact.frame[index].reshape(-1, 3, 3)
                sign = np.where(forward[index], 1.0, -1.0)
                hand_geom = np.where(forward[index], g1[index], g2[index])
                arrays = ContactArrays(
                    part=self._part_code[hand_geom], geom=hand_geom, pos_m=data.contact.pos[index].copy(),
                    normal=sign[:, None] * frames[:, 0], normal_force_n=local[:, 0].copy(),
                    force_n=sign[:, None] * np.einsum("kji,kj->ki", frames, local),
                    friction=data.contact.friction[index, 0].copy(),
                )
        self._contacts_key, self._arrays = key, arrays
        return arrays

    def contacts(self, object_geoms: set[int]) -> list[HandContact]:
        """Contacts of the hand's collision geoms with the object, forces on the object."""
        a = self.contact_arrays(object_geoms)
        return [
            HandContact(part=PART_NAMES[a.part[k]], geom=int(a.geom[k]), pos_m=a.pos_m[k], normal=a.normal[k],
                        normal_force_n=float(a.normal_force_n[k]), force_n=a.force_n[k], friction=float(a.friction[k]))
            for k in range(a.geom.size)
        ]

    def _local_forces(self, index: np.ndarray) -> np.ndarray:
        """Contact-frame forces (normal, tangent, tangent) of the given contacts."""
        data, model = self.data, self.model
        local = np.zeros((index.size, 3))
        if model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC:
            address = data.contact.efc_address[index]
            dims = data.contact.dim[index]
            local[:, 0] = data.efc_force[address]
            rich = dims >= 3
            local[rich, 1] = data.efc_force[address[rich] + 1]
            local[rich, 2] = data.efc_force[address[rich] + 2]
            local[address < 0] = 0.0
            return local
        f6 = np.zeros(6)
        for k, i in enumerate(index):
            mujoco.mj_contactForce(model, data, int(i), f6)
            local[k] = f6[:3]
        return local

    def touching_other(self, object_geoms: set[int]) -> bool:
        ncon = self.data.ncon
        if not ncon:
            return False
        _, hand, obj = self._masks(object_geoms)
        geoms = self.data.contact.geom[:ncon]
        g1, g2 = geoms[:, 0], geoms[:, 1]
        other1, other2 = ~(obj[g1] | hand[g1]), ~(obj[g2] | hand[g2])
        return bool(np.any((hand[g1] & other2) | (hand[g2] & other1)))

    def sense(self, object_body: int | str, t_s: float, *, object_geoms: set[int] | None = None) -> HumanSense:
        """The human's touch at time ``t_s`` (pass ``object_geoms`` to skip the lookup)."""
        geoms = object_geoms if object_geoms is not None else self.object_geoms(object_body)
        a = self.contact_arrays(geoms)
        normal = a.normal_force_n
        sums = np.bincount(a.part, weights=normal, minlength=3) if normal.size else np.zeros(3)
        index_n = float(normal[a.geom == self._index_geom].sum())
        middle_n = float(normal[a.geom == self._middle_geom].sum())
        total = -a.force_n.sum(axis=0)
        body = self.model.body(object_body).id if isinstance(object_body, str) else int(object_body)
        return HumanSense(
            t_s=float(t_s),
            grasp_pos_m=self.grasp_position(),
            hand_xmat=self.hand_xmat(),
            palm_n=float(sums[0]),
            thumb_n=float(sums[1]),
            finger_n=float(sums[2]),
            index_n=index_n,
            middle_n=middle_n,
            force_on_hand_n=total,
            object_pos_m=self.data.xpos[body].copy(),
            object_xmat=self.data.xmat[body].reshape(3, 3).copy(),
            touching_other=self.touching_other(geoms),
            pad_closure_m=self.pad_closure_m(),
        )


def _is_descendant(model: mujoco.MjModel, body: int, root: int) -> bool:
    while True:
        if body == root:
            return True
        if body == 0:
            return False
        body = int(model.body_parentid[body])
