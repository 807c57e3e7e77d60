"""The 1 kHz arithmetic of the human hand, compiled with numba (the robot's lives with
its components: `robot.controller`, `robot.gripper`, `sensing.ft`, …, stepped by `rig.step`).

Each function is the per-step body of one class (the human hand's `HumanHand.touch` /
`HumanHand.apply`), written as plain loops over preallocated arrays so one call replaces
a few dozen small numpy calls (the Python overhead of those dominated the loop). The
classes keep the state and the slow-rate work; `tests/human/test_kernels.py` and
`tests/human/test_hand.py` check the kernels against numpy/MuJoCo references (the
hand's bit for bit).
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray

from handover_sim.mjdata import any_pair  # noqa: F401  (the contact-pair test, with the hand's masks)
from handover_sim.numba_ext import f64_at, i64_at, kernel


# ----------------------------------------------------------------- the human hand's touch
# `HumanHand.sense` and `FirmGraspLabeler.update` at 1 kHz (see `handover_sim.human.hand`):
# one pass over the step's contacts instead of a few dozen numpy calls on small arrays.
# The sums keep numpy's order (bincount and axis-0 sums run in contact order, a 1-D
# `sum` is numpy's pairwise sum), so the results are bit-identical to the numpy code.

#: Layout of the `out` vector of `hand_touch`.
TOUCH_PARTS = slice(0, 3)  # summed normal force on palm, thumb, fingers (N)
TOUCH_INDEX, TOUCH_MIDDLE = 3, 4  # normal force on each finger pad alone (N)
TOUCH_FORCE = slice(5, 8)  # Σ contact force of the hand on the object (world, N)
TOUCH_PUSH_THUMB = slice(8, 11)  # P_T = Σ N n over pressing thumb contacts
TOUCH_PUSH_FINGER = slice(11, 14)  # P_F, the same over the finger pads
TOUCH_MU = 14  # smallest friction over pressing thumb/finger contacts (inf if none)
TOUCH_COUNTS = slice(15, 18)  # pressing thumb, pressing finger, all palm contacts
TOUCH_SIZE = 18


@kernel
def _pairwise_block(a: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise sum of a[lo:lo+n] for n ≤ 128: sequential below 8 elements, else 8
    interleaved partial sums combined as a tree, then the remainder."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@kernel
def _pairwise_sum(a: np.ndarray, n: int) -> float:
    """numpy's pairwise summation of a[:n] (`np.add.reduce` on a contiguous float64): above
    128 elements the halves (the first a multiple of 8) are summed apart and added. Without
    recursion (numba's cache mishandles recursive functions): a stack of tasks, each a
    range to sum or (lo = −1) an addition of the last two partial sums."""
    if n <= 128:
        return _pairwise_block(a, 0, n)
    task_lo = np.empty(128, np.int64)
    task_n = np.empty(128, np.int64)
    values = np.empty(64)
    tasks, nvalues = 1, 0
    task_lo[0], task_n[0] = 0, n
    while tasks:
        tasks -= 1
        lo, m = task_lo[tasks], task_n[tasks]
        if lo < 0:
            nvalues -= 1
            values[nvalues - 1] = values[nvalues - 1] + values[nvalues]
        elif m <= 128:
            values[nvalues] = _pairwise_block(a, lo, m)
            nvalues += 1
        else:
            half = m // 2
            half -= half % 8
            task_lo[tasks], task_n[tasks] = -1, 0
            task_lo[tasks + 1], task_n[tasks + 1] = lo + half, m - half
            task_lo[tasks + 2], task_n[tasks + 2] = lo, half
            tasks += 3
    return values[0]


@kernel
def hand_select(geom: np.ndarray, part_code: np.ndarray, hand: np.ndarray, obj: np.ndarray,
                select: np.ndarray, forward: np.ndarray) -> tuple[int, bool]:
    """The contacts between a hand collision geom (`part_code` ≥ 0) and the object: their
    indices into `select`, whether the hand is geom1 into `forward`; also whether any hand
    geom touches something that is neither the object nor the hand. Returns (count, other)."""
    n = 0
    other = False
    for i in range(geom.shape[0]):
        g1, g2 = geom[i, 0], geom[i, 1]
        if part_code[g1] >= 0 and obj[g2]:
            select[n] = i
            forward[n] = True
            n += 1
        elif part_code[g2] >= 0 and obj[g1]:
            select[n] = i
            forward[n] = False
            n += 1
        if (hand[g1] and not (obj[g2] or hand[g2])) or (hand[g2] and not (obj[g1] or hand[g1])):
            other = True
    return n, other


@kernel
def hand_touch(n: int, select: np.ndarray, forward: np.ndarray, geom: np.ndarray, frame: np.ndarray,
               friction: np.ndarray, local: np.ndarray, part_code: np.ndarray, index_geom: int,
               middle_geom: int, scratch: np.ndarray, out: np.ndarray) -> None:
    """Sums over the `n` selected hand–object contacts into `out` (layout TOUCH_*).

    `local` holds each selected contact's force in its contact frame (normal, tangent,
    tangent: geom1 on geom2), `frame` MuJoCo's contact frames (rows: normal, tangents)."""
    for i in range(TOUCH_SIZE):
        out[i] = 0.0
    out[TOUCH_MU] = math.inf
    n_index = 0
    for k in range(n):
        c = select[k]
        sign = 1.0 if forward[k] else -1.0
        hand_geom = geom[c, 0] if forward[k] else geom[c, 1]
        part = part_code[hand_geom]
        normal_force = local[k, 0]
        out[part] += normal_force
        for i in range(3):
            f = (frame[c, i] * local[k, 0] + frame[c, 3 + i] * local[k, 1]) + frame[c, 6 + i] * local[k, 2]
            out[5 + i] += sign * f
        if part == 0:
            out[17] += 1.0
        elif normal_force > 0.0:
            base = 8 if part == 1 else 11
            for i in range(3):
                out[base + i] += normal_force * (sign * frame[c, i])
            out[15 if part == 1 else 16] += 1.0
            mu = friction[c, 0]
            if mu < out[TOUCH_MU]:
                out[TOUCH_MU] = mu
        if hand_geom == index_geom:
            scratch[n_index] = normal_force
            n_index += 1
    out[TOUCH_INDEX] = _pairwise_sum(scratch, n_index)
    n_middle = 0
    for k in range(n):
        c = select[k]
        if (geom[c, 0] if forward[k] else geom[c, 1]) == middle_geom:
            scratch[n_middle] = local[k, 0]
            n_middle += 1
    out[TOUCH_MIDDLE] = _pairwise_sum(scratch, n_middle)
    for i in range(3):
        out[5 + i] = -out[5 + i]


@kernel
def elliptic_local_forces(n: int, select: np.ndarray, address: np.ndarray, dim: np.ndarray,
                          efc_force: np.ndarray, local: np.ndarray) -> None:
    """Contact-frame forces of the selected contacts from `efc_force` (elliptic cones:
    rows normal, tangent, tangent; no rows → zero)."""
    for k in range(n):
        c = select[k]
        a = address[c]
        if a < 0:
            local[k, 0] = local[k, 1] = local[k, 2] = 0.0
            continue
        local[k, 0] = efc_force[a]
        if dim[c] >= 3:
            local[k, 1] = efc_force[a + 1]
            local[k, 2] = efc_force[a + 2]
        else:
            local[k, 1] = local[k, 2] = 0.0


@kernel
def hand_ctrl(target: np.ndarray, rest: np.ndarray, rpy: np.ndarray, pad_force: np.ndarray,
              lo: np.ndarray, hi: np.ndarray, pad_lo: np.ndarray, pad_hi: np.ndarray,
              arm_act: np.ndarray, pad_act: np.ndarray, ctrl: np.ndarray) -> None:
    """`HumanHand.apply`: ctrl = clip([target − rest, rpy]) and clip(pad forces), as np.clip
    (NaN passes through)."""
    for i in range(6):
        v = target[i] - rest[i] if i < 3 else rpy[i - 3]
        v = _clip(v, lo[i], hi[i])
        ctrl[arm_act[i]] = v
    for i in range(3):
        ctrl[pad_act[i]] = _clip(pad_force[i], pad_lo[i], pad_hi[i])


#: Slots of `HumanHand`'s apply table (addresses): rest, the arm's and the pads' ranges,
#: the actuator ids, data.ctrl; then nu.
H_REST, H_LO, H_HI, H_PAD_LO, H_PAD_HI, H_ARM_ACT, H_PAD_ACT, H_CTRL, H_NU = range(9)
HAND_TABLE_SIZE = 9


@kernel
def hand_ctrl_at(h: np.ndarray, target: np.ndarray, rpy: np.ndarray, pad_force: np.ndarray) -> None:
    """`hand_ctrl` with its fixed arrays read from the apply table (one argument, not eight)."""
    hand_ctrl(target, carray(f64_at(h[H_REST]), 3), rpy, pad_force, carray(f64_at(h[H_LO]), 6),
              carray(f64_at(h[H_HI]), 6), carray(f64_at(h[H_PAD_LO]), 3), carray(f64_at(h[H_PAD_HI]), 3),
              carray(i64_at(h[H_ARM_ACT]), 6), carray(i64_at(h[H_PAD_ACT]), 3), carray(f64_at(h[H_CTRL]), h[H_NU]))


@kernel
def _clip(v: float, lo: float, hi: float) -> float:
    """np.clip for one value: maximum then minimum, NaN propagating."""
    if v < lo:
        v = lo
    if v > hi:
        v = hi
    return v


@kernel
def hand_touch_elliptic(geom: np.ndarray, part_code: np.ndarray, hand: np.ndarray, obj: np.ndarray,
                        select: np.ndarray, forward: np.ndarray, address: np.ndarray, dim: np.ndarray,
                        efc_force: np.ndarray, frame: np.ndarray, friction: np.ndarray, local: np.ndarray,
                        index_geom: int, middle_geom: int, scratch: np.ndarray, out: np.ndarray) -> tuple[int, bool]:
    """`hand_select`, `elliptic_local_forces` and `hand_touch` in one call (one dispatch
    instead of three at 1 kHz; the same arithmetic). `out` is written only when some
    hand–object contact exists. Returns (count, other) as `hand_select`."""
    n, other = hand_select(geom, part_code, hand, obj, select, forward)
    if n:
        elliptic_local_forces(n, select, address, dim, efc_force, local)
        hand_touch(n, select, forward, geom, frame, friction, local, part_code, index_geom, middle_geom, scratch,
                   out)
    return n, other


@kernel
def no_touch(out: np.ndarray) -> None:
    """The touch of a step without a hand–object contact (Σ force is −0.0, as numpy's
    negated empty sum; µ is inf)."""
    for i in range(TOUCH_SIZE):
        out[i] = 0.0
    for i in range(3):
        out[5 + i] = -0.0
    out[TOUCH_MU] = math.inf


@kernel
def touch_elliptic(geom: np.ndarray, part_code: np.ndarray, hand: np.ndarray, obj: np.ndarray, select: np.ndarray,
                   forward: np.ndarray, address: np.ndarray, dim: np.ndarray, efc_force: np.ndarray,
                   frame: np.ndarray, friction: np.ndarray, local: np.ndarray, index_geom: int, middle_geom: int,
                   scratch: np.ndarray, out: np.ndarray) -> bool:
    """`HumanHand.touch` for elliptic cones: `hand_touch_elliptic` over the step's contacts
    (rows of ``geom``, none possible), `no_touch` without a hand–object contact. Returns
    whether the hand touches something else (``touching_other``)."""
    if geom.shape[0] == 0:
        no_touch(out)
        return False
    n, other = hand_touch_elliptic(geom, part_code, hand, obj, select, forward, address, dim, efc_force, frame,
                                   friction, local, index_geom, middle_geom, scratch, out)
    if not n:
        no_touch(out)
    return other
