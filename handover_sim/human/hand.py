"""The human hand at run time: driving it and reading what it feels.

``HumanHand`` wraps the compiled scene's hand (built by
`handover_sim.human.hand_model.add_human_hand`): it writes the impedance target and
the pad forces (``apply``), and reads back what the human feels (``sense``) and the
contact forces of the hand on the object (``contacts``, for the ground-truth labels).

Frames: world axes throughout (see `handover_sim.human.hand_model`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from handover_sim.errors import ModelError
from handover_sim.human.hand_model import ARM_ACTUATORS, GEOM_PARTS, PAD_ACTUATORS, PREFIX, Part
from handover_sim.human.sense import HandCommand, HumanSense
from handover_sim.human import kernels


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


class HumanHand:
    """Run-time access to the hand in a compiled scene (names ``<prefix><element>``).

    Per step the trial calls `apply` (the agent's command into ``data.ctrl``) and `sense`
    (what the human feels); `sense` and the firm-grasp labeler share `touch`, one pass of
    a numba kernel over the step's contacts. `contact_arrays` / `contacts` give the same
    contacts one by one (for tests, figures and checks)."""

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
        #: The hand body and the grasp-centre site (ids, for readers of the pose in place).
        self.hand_body, self.grasp_site = self._hand_body, self._grasp_site
        self.geom_part: dict[int, str] = {model.geom(prefix + g).id: p for g, p in GEOM_PARTS.items()}
        self._index_geom = model.geom(prefix + "index_pad").id
        self._middle_geom = model.geom(prefix + "middle_pad").id
        hand_bodies = {i for i in range(model.nbody) if _is_descendant(model, i, base)}
        self.hand_geoms = {g for g in range(model.ngeom) if model.geom_bodyid[g] in hand_bodies}
        self._mask_cache: dict[frozenset, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._by_identity: dict[int, tuple[set[int], tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
        self._contacts_key = None
        self._arrays = _NO_CONTACTS
        self._part_code = np.full(model.ngeom, -1, dtype=int)
        for geom, name in self.geom_part.items():
            self._part_code[geom] = PART_NAMES.index(name)
        # Grasp centre at q = 0 (the rest pose): slide ctrl = target − rest.
        probe = mujoco.MjData(model)
        mujoco.mj_kinematics(model, probe)
        self._rest_pos = probe.site_xpos[self._grasp_site].copy()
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
        # Buffers of the per-step touch (`touch`): reused every step, grown if a step
        # has more contacts than any before.
        self._elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        self._touch_key = None
        self._touch = np.zeros(kernels.TOUCH_SIZE)
        self._touching_other = False
        #: The touch of a step with no hand–object contact (Σ force is −0.0, as numpy's
        #: negated empty sum).
        self._no_touch = np.zeros(kernels.TOUCH_SIZE)
        self._no_touch[kernels.TOUCH_FORCE] = -0.0
        self._no_touch[kernels.TOUCH_MU] = math.inf
        self._grow(64)
        # Views into `data` of what `sense` copies every step (MjData's buffers never move).
        self._grasp_view = data.site_xpos[self._grasp_site]
        #: The palm centre in place (a view into `data`, valid until the next step): for
        #: readers that copy it anyway (the camera measures a new array from it).
        self.palm_view = data.site_xpos[self._palm_site]
        self._hand_xmat_view = data.xmat[self._hand_body].reshape(3, 3)
        pads = self._pad_qadr
        contiguous = bool(np.all(np.diff(pads) == 1))
        self._pad_view = data.qpos[pads[0]:pads[-1] + 1] if contiguous else None
        self._body_views: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        # `apply`'s fixed arrays as a table of addresses (`kernels.hand_ctrl_at`; none of
        # them is ever rebound: `rest_pos_m` is read-only).
        fixed = (self._rest_pos, self._ctrl_lo, self._ctrl_hi, self._pad_lo, self._pad_hi, self._arm_act,
                 self._pad_act, data.ctrl)
        ids = {self._arm_act.dtype, self._pad_act.dtype}
        if not all(a.flags.c_contiguous for a in fixed) or ids != {np.dtype(np.int64)}:
            raise ModelError("the hand's actuator arrays must be contiguous (int64 ids)")
        self._apply_table = np.array([a.ctypes.data for a in fixed] + [model.nu], np.int64)
        self._apply_keep = fixed
        self._hand_ctrl = kernels.hand_ctrl_at

    @property
    def rest_pos_m(self) -> np.ndarray:
        """The grasp centre at q = 0, the rest pose (world, m): slide ctrl = target − rest."""
        return self._rest_pos

    # --------------------------------------------------------------------- commands

    def rest_command(self) -> HandCommand:
        """Hold the rest pose with the pads open by 1 N."""
        return HandCommand(
            target_pos_m=self.rest_pos_m.copy(), target_rpy_rad=np.zeros(3), pad_force_n=np.full(3, -1.0)
        )

    def apply(self, command: HandCommand) -> None:
        """Write the command into ``data.ctrl`` (clipped to the actuators' ranges)."""
        target, rpy, pads = command.target_pos_m, command.target_rpy_rad, command.pad_force_n
        if not (type(target) is type(rpy) is type(pads) is np.ndarray
                and target.dtype == rpy.dtype == pads.dtype == np.float64):  # the agent's: already
            target, rpy, pads = _vector(target), _vector(rpy), _vector(pads)
        self._hand_ctrl(self._apply_table, target, rpy, pads)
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
        """Per-geom lookup arrays (hand part, hand any, object) for a set of object geoms,
        by the set's identity first (the trial and the labeler ask with their own sets
        every step; each set is held here, so its id is never reused)."""
        known = self._by_identity.get(id(object_geoms))
        if known is not None and known[0] is object_geoms:
            return known[1]
        key = frozenset(object_geoms)
        cached = self._mask_cache.get(key)
        if cached is None:
            n = self.model.ngeom
            part, hand, obj = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)
            part[list(self.geom_part)] = True
            hand[list(self.hand_geoms)] = True
            obj[list(object_geoms)] = True
            cached = self._mask_cache[key] = (part, hand, obj)
        if len(self._by_identity) < 16:
            self._by_identity[id(object_geoms)] = (object_geoms, cached)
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

    # ------------------------------------------- what the trial's compiled step reads
    @property
    def elliptic(self) -> bool:
        """Whether the scene's friction cones are elliptic (`touch` reads ``efc_force``)."""
        return self._elliptic

    def touch_arrays(self, object_geoms: set[int]) -> tuple[np.ndarray, ...]:
        """What `touch` reads besides the contacts, for a set of object geoms: per geom its
        part code (−1: none) and the masks (hand part, hand any, object); the scratch
        buffers (select, forward, local, scratch; replaced by `grow`); the index and the
        middle pad's geom ids."""
        return (self._part_code, *self._masks(object_geoms), self._select, self._forward, self._local,
                self._scratch, self._index_geom, self._middle_geom)

    def grow(self, size: int) -> None:
        """New scratch buffers for ``size`` contacts."""
        self._grow(size)

    def _grow(self, size: int) -> None:
        self._select = np.zeros(size, np.int64)
        self._forward = np.zeros(size, np.bool_)
        self._local = np.zeros((size, 3))
        self._scratch = np.zeros(size)

    def touch(self, object_geoms: set[int]) -> np.ndarray:
        """This step's hand–object touch as one vector (layout ``kernels.TOUCH_*``: normal
        force per part and per finger pad, Σ force on the object, the firm-grasp pushes
        P_T and P_F, the least friction, the contact counts); the same numbers as
        `contact_arrays` summed, computed once per step in one pass over the contacts.
        The vector is reused: copy what must outlive the step."""
        masks = self._masks(object_geoms)
        data = self.data
        key = (data.time, id(masks))
        if self._touch_key == key:
            return self._touch
        self._touch_key = key
        ncon = data.ncon
        if not ncon:
            self._touch[:] = self._no_touch
            self._touching_other = False
            return self._touch
        _, hand, obj = masks
        contact = data.contact
        geom = contact.geom
        if ncon > self._select.size:
            self._grow(2 * ncon)
        if self._elliptic:  # the scene's cones: one kernel call for the whole touch
            self._touching_other = kernels.touch_elliptic(
                geom, self._part_code, hand, obj, self._select, self._forward, contact.efc_address, contact.dim,
                data.efc_force, contact.frame, contact.friction, self._local, self._index_geom, self._middle_geom,
                self._scratch, self._touch)
            return self._touch
        n, self._touching_other = kernels.hand_select(geom, self._part_code, hand, obj, self._select, self._forward)
        if not n:
            self._touch[:] = self._no_touch
            return self._touch
        local = self._local  # pyramidal cones: MuJoCo converts each contact's force
        f6 = np.zeros(6)
        for k in range(n):
            mujoco.mj_contactForce(self.model, data, int(self._select[k]), f6)
            local[k] = f6[:3]
        kernels.hand_touch(n, self._select, self._forward, geom, contact.frame, contact.friction, local,
                           self._part_code, self._index_geom, self._middle_geom, self._scratch, self._touch)
        return self._touch

    def felt_n(self, object_geoms: set[int]) -> float:
        """Summed normal force of the object on palm, thumb and fingers this step (N), as
        ``sense``'s palm_n + thumb_n + finger_n; without a hand–object contact pair
        (checked first, cheaply) 0.0 without computing the touch."""
        ncon = self.data.ncon
        if not ncon:
            return 0.0
        part, _, obj = self._masks(object_geoms)
        if not kernels.any_pair(self.data.contact.geom, part, obj):
            return 0.0
        palm, thumb, finger = self.touch(object_geoms)[:3].tolist()
        return palm + thumb + finger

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
        touch = self.touch(geoms)
        body = self.model.body(object_body).id if isinstance(object_body, str) else int(object_body)
        return self.sense_of(touch, self._touching_other, body, t_s)

    def sense_of(self, touch: np.ndarray, touching_other: bool, body: int, t_s: float) -> HumanSense:
        """`sense` from this step's touch vector (`touch`'s, or the trial's compiled step's:
        the same kernel) and whether the hand touches something else; ``body`` the
        object's id."""
        views = self._body_views.get(body)
        if views is None:
            views = self._body_views[body] = (self.data.xpos[body], self.data.xmat[body].reshape(3, 3))
        pads = self._pad_view if self._pad_view is not None else self.data.qpos[self._pad_qadr]
        palm, thumb, finger, index, middle = touch[:5].tolist()
        # Built without the frozen dataclass's __init__ (14 object.__setattr__ calls, as
        # much as the rest of this method at 1 kHz); tests/human/test_hand.py checks
        # that every field is set and equal to the constructor's.
        sense = object.__new__(HumanSense)
        sense.__dict__.update(
            t_s=float(t_s),
            grasp_pos_m=self._grasp_view.copy(),
            hand_xmat=self._hand_xmat_view.copy(),
            palm_n=palm, thumb_n=thumb, finger_n=finger, index_n=index, middle_n=middle,
            force_on_hand_n=touch[kernels.TOUCH_FORCE].copy(),
            object_pos_m=views[0].copy(),
            object_xmat=views[1].copy(),
            touching_other=bool(touching_other),
            pad_closure_m=pads.copy(),
        )
        return sense


def _vector(values) -> np.ndarray:
    """A float64 array for the kernels (commands are usually one already)."""
    if type(values) is np.ndarray and values.dtype == np.float64:
        return values
    return np.asarray(values, dtype=np.float64)


def _is_descendant(model: mujoco.MjModel, body: int, root: int) -> bool:
    while True:
        if body == root:
            return True
        if body == 0:
            return False
        body = int(model.body_parentid[body])
