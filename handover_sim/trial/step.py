"""The trial's step after mj_step2 as one compiled call (`end_step`, `Trial._end_step`):
the rig's F/T reading and observer (`rig.step.after_physics`), then the step's ground
truth from its contacts, read in place (`handover_sim.mjdata`):

    first contact   before it: a hand–object contact pair (the cheap test), then the
                    human's force on the object > CONTACT_FORCE_N (`HumanHand.felt_n`)
    label window    from the first contact, where the window can hold the step
                    (`outcome.window_needed`): the touch's row into the firm-grasp
                    labeler's ring (`labels.push_row`)
    let-go          after the release: the fingers started to open and touch none of the
                    object's geoms (`RobotRig.let_go`)
    drop watch      after the let-go: the object's displacement in the hand
                    (`labels.drop_step`), then whether it touches the floor
    the human's touch at its update rate (`HumanHand.touch`, for `HumanHand.sense_of`)

Each is its component's own kernel; the touch (`human.kernels.touch_elliptic`) is
computed once per step at most, and only at the steps that need it. The call answers
what Python still does as bits (`SENSE`, `FIRST_CONTACT`, `LET_GO`, `FELL`, …),
or NOISE / GROW (nothing done: refill the F/T noise block, or grow the hand's contact
buffers, then call again). What Python keeps: building the HumanSense, the events'
bookkeeping (`OutcomeWatch.first_touch`, `let_go`, `DropDetector.fell`), and the
knocked-out test every 50 steps.

The table holds the addresses, as `rig.step.StepTable` (see its docstring): one argument
instead of twenty.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numba import carray

from handover_sim.errors import SimulationError
from handover_sim.human.hand import HumanHand
from handover_sim.human.kernels import TOUCH_SIZE, touch_elliptic
from handover_sim.human.labels import (D_SIZE, DROP_FELL, DROP_HELD, ROW_SIZE, DropDetector, FirmGraspLabeler,
                                       drop_step, push_row)
from handover_sim.mjdata import (C_DIM, C_EFC_ADDRESS, C_FRAME, C_FRICTION, C_GEOM, DATA_TABLE_SIZE, DataTable,
                                 any_pair, contact_rows, efc_forces, state_fine)
from handover_sim.numba_ext import b1_at, f64_at, i64_at, kernel
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.rig.step import TABLE_SIZE, after_physics
from handover_sim.robot.gripper import GRIP_SIZE, release_pending
from handover_sim.trial.outcome import CONTACT_FORCE_N, LabelWindow, window_needed

__all__ = ["TrialStep", "check_state", "end_step"]

# Slots of the table: addresses (A_*), sizes and flags.
A_RIG, A_CONTACTS, A_PART_CODE, A_PART, A_HAND, A_OBJECT, NGEOM = range(7)
A_SELECT, A_FORWARD, A_LOCAL, A_SCRATCH, CAPACITY, INDEX_GEOM, MIDDLE_GEOM = range(7, 14)
A_TOUCH, A_RING, RING_ROWS, A_CURSOR, A_FINGERS, A_FLOOR, A_GRIPPER = range(14, 21)
A_VALUES, STEPS, EVERY, MARGIN, MODE, OTHER_NOW = range(21, 27)
A_DROP, A_HAND_XMAT, A_OBJECT_POS, A_GRASP_POS = range(27, 31)
SIZE = 31
#: Values (float64): the step (s), the first-contact force (N), the label window's cap
#: time (s), the drop watch's settle time (s) and distance (m), its sums (`DropDetector.sums`).
V_DT, V_CONTACT, V_CAP, V_SETTLE, V_DROP, V_DOT, V_GEMV = range(7)
#: Mode bits: the rig's compiled F/T reading (a fault-free sensor), no first contact yet,
#: the labeler at every step from the first contact, released, fingers open (let go),
#: the touch filled by Python before the call (pyramidal cones: `HumanHand.touch`), the
#: drop watch in Python (numpy: `DropDetector.compiled` False).
RIG_AFTER, FIRST_PENDING, LABELS_ALWAYS, RELEASED, OPEN, PY_TOUCH, PY_DROP = 1, 2, 4, 8, 16, 32, 64
#: Answer bits: the human senses now (the touch is this step's), it touches something
#: other than the object, the first contact, the let-go, fell from the hand, landed on the
#: floor, a drop-watch step for Python (`DropDetector.update`).
SENSE, OTHER, FIRST_CONTACT, LET_GO, FELL, ON_FLOOR, DROP_WATCH = 1, 2, 4, 8, 16, 32, 64
#: Answers with nothing done: refill the F/T noise block; grow the hand's buffers.
NOISE, GROW = -1, -2


@kernel
def _touch(r: np.ndarray, c: np.ndarray, ints: np.ndarray, doubles: np.ndarray, out: np.ndarray) -> bool:
    """This step's touch into ``out``; whether the hand touches something else."""
    if r[MODE] & PY_TOUCH:
        return r[OTHER_NOW] != 0
    ngeom, capacity = r[NGEOM], r[CAPACITY]
    g, f, fr = c[C_GEOM], c[C_FRAME], c[C_FRICTION]
    return touch_elliptic(ints[:, g:g + 2], carray(i64_at(r[A_PART_CODE]), ngeom), carray(b1_at(r[A_HAND]), ngeom),
                          carray(b1_at(r[A_OBJECT]), ngeom), carray(i64_at(r[A_SELECT]), capacity),
                          carray(b1_at(r[A_FORWARD]), capacity), ints[:, c[C_EFC_ADDRESS]], ints[:, c[C_DIM]],
                          efc_forces(c), doubles[:, f:f + 9], doubles[:, fr:fr + 5],
                          carray(f64_at(r[A_LOCAL]), (capacity, 3)), r[INDEX_GEOM], r[MIDDLE_GEOM],
                          carray(f64_at(r[A_SCRATCH]), capacity), out)


@kernel
def end_step(r: np.ndarray) -> int:
    """After mj_step2 (see the module docstring); the answer's bits, or NOISE / GROW."""
    c = carray(i64_at(r[A_CONTACTS]), DATA_TABLE_SIZE)
    n, ints, doubles = contact_rows(c)
    if n > r[CAPACITY]:
        return GROW
    mode = r[MODE]
    if mode & RIG_AFTER and not after_physics(carray(i64_at(r[A_RIG]), TABLE_SIZE)):
        return NOISE
    steps = r[STEPS] + 1
    r[STEPS] = steps
    values = carray(f64_at(r[A_VALUES]), 7)
    t = steps * values[V_DT]
    ngeom = r[NGEOM]
    obj = carray(b1_at(r[A_OBJECT]), ngeom)
    g = c[C_GEOM]
    geom = ints[:, g:g + 2]
    out = carray(f64_at(r[A_TOUCH]), TOUCH_SIZE)
    answer, touched, other = 0, False, False
    if mode & FIRST_PENDING and n and any_pair(geom, carray(b1_at(r[A_PART]), ngeom), obj):
        other, touched = _touch(r, c, ints, doubles, out), True
        if out[0] + out[1] + out[2] > values[V_CONTACT]:  # HumanHand.felt_n > CONTACT_FORCE_N
            answer |= FIRST_CONTACT
            mode &= ~FIRST_PENDING
    if not mode & OPEN:
        released = (mode & RELEASED) != 0
        gripper = carray(f64_at(r[A_GRIPPER]), GRIP_SIZE)
        if not mode & FIRST_PENDING and window_needed((mode & LABELS_ALWAYS) != 0, t, values[V_CAP], released,
                                                     gripper, r[MARGIN]):
            if not touched:
                other, touched = _touch(r, c, ints, doubles, out), True
            push_row(carray(f64_at(r[A_RING]), (r[RING_ROWS], ROW_SIZE)), carray(i64_at(r[A_CURSOR]), 2), out)
        if released and not release_pending(gripper) and not (n and any_pair(geom, carray(b1_at(r[A_FINGERS]), ngeom),
                                                                              obj)):
            answer |= LET_GO
            mode |= OPEN
    elif mode & PY_DROP:
        answer |= DROP_WATCH
    else:  # the drop watch (`DropDetector.update`)
        held = drop_step(carray(f64_at(r[A_DROP]), D_SIZE), carray(f64_at(r[A_HAND_XMAT]), (3, 3)),
                         carray(f64_at(r[A_OBJECT_POS]), 3), carray(f64_at(r[A_GRASP_POS]), 3), values[V_SETTLE],
                         values[V_DROP], t, int(values[V_DOT]), int(values[V_GEMV]))
        if held == DROP_FELL:
            answer |= FELL
        elif held == DROP_HELD and n and any_pair(geom, carray(b1_at(r[A_FLOOR]), ngeom), obj):
            answer |= ON_FLOOR
    if steps % r[EVERY] == 0:
        if not touched:
            other = _touch(r, c, ints, doubles, out)
        answer |= SENSE | (OTHER if other else 0)
    r[MODE] = mode
    return answer


def check_state(data: mujoco.MjData, where: str, time_s: float, table: DataTable | None = None) -> None:
    """A `SimulationError` on a counted MuJoCo warning or a non-finite qpos / qvel (the
    trial's check every CHECK_EVERY steps); with the trial's `DataTable`, compiled
    first (`mjdata.state_fine`): the numbers below only to name what failed."""
    if table is not None and not state_fine(table.table):
        return
    # The counts as one array (iterating `data.warning` builds a struct per kind: 130 µs).
    numbers = data.warning.number
    if numbers.any():
        warnings = [mujoco.mjtWarning(i).name for i, n in enumerate(numbers) if n]
        raise SimulationError(f"MuJoCo warning {', '.join(warnings)} during {where} at t = {time_s:.3f} s")
    if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
        raise SimulationError(f"non-finite state during {where} at t = {time_s:.3f} s")


def _address(array: np.ndarray) -> int:
    if not array.flags.c_contiguous:
        raise ValueError("a trial-step array must be C-contiguous")
    return int(array.ctypes.data)


class TrialStep:
    """The table `end_step` reads for one trial (see the module docstring): built at the
    trial's start from its rig, hand, labeler, drop watch and label window; it keeps
    references to every array it points into."""

    def __init__(self, data: mujoco.MjData, rig: RobotRig, hand: HumanHand, object_geoms: set[int],
                 labeler: FirmGraspLabeler, drop: DropDetector, window: LabelWindow, every: int) -> None:
        self.hand, self.object_geoms, self._ft = hand, object_geoms, rig.ft
        self.contacts = DataTable(data)
        self.table = t = np.zeros(SIZE, np.int64)
        #: This step's touch (layout `human.kernels.TOUCH_*`), where `SENSE` says.
        self.touch = np.zeros(TOUCH_SIZE)
        self._values = np.array([rig.dt, CONTACT_FORCE_N, window.cap_s, drop.settle_s, drop.distance_m, *drop.sums],
                                float)
        part_code, part, hand_mask, obj, *_, index_geom, middle_geom = hand.touch_arrays(object_geoms)
        floor, _ = drop.masks
        hand_xmat, object_pos, grasp_pos = drop.frame_views(data)
        arrays = {A_RIG: rig.step_table, A_CONTACTS: self.contacts.table, A_PART_CODE: part_code, A_PART: part,
                  A_HAND: hand_mask, A_OBJECT: obj, A_TOUCH: self.touch, A_RING: labeler.ring,
                  A_CURSOR: labeler.cursor, A_FINGERS: rig.finger_mask, A_FLOOR: floor,
                  A_GRIPPER: rig.gripper.state, A_VALUES: self._values, A_DROP: drop.state,
                  A_HAND_XMAT: hand_xmat, A_OBJECT_POS: object_pos, A_GRASP_POS: grasp_pos}
        for slot, array in arrays.items():
            t[slot] = _address(array)
        self._keep = arrays
        t[NGEOM] = part_code.size
        t[INDEX_GEOM], t[MIDDLE_GEOM] = index_geom, middle_geom
        t[RING_ROWS], t[EVERY], t[MARGIN] = labeler.ring.shape[0], every, window.margin
        self._point_buffers()
        t[MODE] = (RIG_AFTER * rig.ft.fault_free | FIRST_PENDING | LABELS_ALWAYS * window.always
                   | PY_TOUCH * (not hand.elliptic) | PY_DROP * (not drop.compiled))
        #: What Python does before each call (None: nothing): the shadow of a contact
        #: table that is not `fast`, the touch for pyramidal cones.
        self.prepare = self._prepare if not (self.contacts.fast and hand.elliptic) else None

    def _point_buffers(self) -> None:
        buffers = self.hand.touch_arrays(self.object_geoms)[4:8]
        for slot, array in zip((A_SELECT, A_FORWARD, A_LOCAL, A_SCRATCH), buffers):
            self.table[slot] = _address(array)
        self.table[CAPACITY] = buffers[0].size
        self._buffers = buffers

    def again(self, answer: int) -> int:
        """After NOISE or GROW (nothing done): refill the F/T noise block, or grow the
        hand's buffers for this step's contacts, and call `end_step` again."""
        while answer < 0:
            if answer == NOISE:
                self._ft.refill_noise()
            else:
                self.hand.grow(2 * self.contacts.data.ncon)
                self._point_buffers()
            answer = end_step(self.table)
        return answer

    def released(self) -> None:
        """The release was commanded (latched)."""
        self.table[MODE] |= RELEASED

    def _prepare(self) -> None:
        self.contacts.refresh()
        if not self.hand.elliptic:
            self.touch[:] = self.hand.touch(self.object_geoms)
            self.table[OTHER_NOW] = self.hand.touching_other(self.object_geoms)  # the touch's own answer
