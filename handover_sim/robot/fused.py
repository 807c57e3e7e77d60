"""The robot's per-step arithmetic, compiled, and the rig's 1 kHz step in three calls
(`handover_sim.robot.rig.RobotRig`):

    begin_step       after mj_step1: TCP Jacobian and twist (`ArmState`), the dynamics
                     countdown, the peaks of the observer force the policy is about to see
    before_physics   before mj_step2: controller torques (`control_step`), the gripper
    after_physics    after mj_step2: F/T reading (no faults), momentum observer update

plus `clip_target` for a command's reach limits. Each is the components' own arithmetic
(`CartesianController`, `Gripper`, `ForceTorqueSensor`, `MomentumObserver`, which call
the same kernels one by one), bit for bit; only the Python between them is gone. All of
it is in this one file because numba's cache is per file: a cached function does not see
a change to another file's function it calls.

Why a table of addresses (`step_table.StepTable`): a numba call costs ~50 ns per array
argument and a step touches ~40 arrays (MuJoCo's and the components'), each living as
long as the rig and only ever written in place. The table holds their addresses once,
plus a few integers and flags; a step kernel takes the table alone and views the memory
with `carray`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, njit

from handover_sim.robot.numba_ext import f64_at as _f64_at
from handover_sim.robot.numba_ext import fma as _fma
from handover_sim.robot.numba_ext import i64_at as _i64_at

__all__ = ["NOISE_BLOCK", "arm_kinematics", "control_step", "force_world", "observer_step", "python_hypot",
           "rotation_error"]

#: F/T noise rows drawn per refill (`ForceTorqueSensor`).
NOISE_BLOCK = 1024


# ------------------------------------------------------------------ controller and sensing
@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def force_world(raw: np.ndarray, noise: np.ndarray, bias: np.ndarray, site_rotation: np.ndarray,
                wrench: np.ndarray, out: np.ndarray) -> None:
    """F/T reading + noise (+ force bias) into `wrench` (site frame); the force part
    rotated into the world frame into `out`."""
    for i in range(6):
        wrench[i] = raw[i] + noise[i]
    for i in range(3):
        wrench[i] += bias[i]
    for i in range(3):
        out[i] = site_rotation[i, 0] * wrench[0] + site_rotation[i, 1] * wrench[1] + site_rotation[i, 2] * wrench[2]


@njit(cache=True)
def observer_step(force_world: np.ndarray, force: np.ndarray, reference: np.ndarray, weight_dt: np.ndarray,
                  momentum_map: np.ndarray, qvel: np.ndarray, dt: float, gain: float) -> None:
    """Momentum observer step: reference += dt (F_FT + r) + m g dt; r = K (P q̇ − reference)."""
    for i in range(3):
        reference[i] += dt * (force_world[i] + force[i]) + weight_dt[i]
    for i in range(3):
        momentum = 0.0
        for j in range(7):
            momentum += momentum_map[i, j] * qvel[j]
        force[i] = gain * (momentum - reference[i])


# ------------------------------------------------------------------ arm kinematics
@njit(cache=True)
def arm_kinematics(cdof: np.ndarray, com: np.ndarray, point: np.ndarray, qvel: np.ndarray, jac: np.ndarray,
                   dof0: int, twist: np.ndarray) -> None:
    """The arm's columns of the TCP Jacobian into ``jac`` (6×nv, linear rows first; the
    others stay zero) and the twist J q̇ into ``twist``. The Jacobian is mj_jacSite's
    operations (rotation rows cdof[0:3], translation rows cdof[3:6] + cdof[0:3] × (point −
    root subtree com)); the twist is numpy's ``jacobian @ qvel`` as OpenBLAS's dgemv_t sums
    7 columns (a 4-wide block as (p0 + p2) + (p1 + p3), then a4x4 + a5x5 + a6x6 with C's
    fused multiply-adds). `tests/robot/test_fused.py` checks both bit for bit."""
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
        tail = _fma(jac[r, dof0 + 6], qvel[6], _fma(jac[r, dof0 + 4], qvel[4], jac[r, dof0 + 5] * qvel[5]))
        head = 0.0 + ((p0 + p2) + (p1 + p3))
        twist[r] = head + tail


# ------------------------------------------------------------------ the force peaks
@njit(cache=True)
def _norm2(ax: float, ay: float, max_e: int) -> float:
    """CPython's vector_norm (Modules/mathmodule.c) for two finite, non-negative numbers,
    the larger normal, with frexp exponent ``max_e``."""
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (ax * scale, ay * scale):  # lossless scaling
        hi = x * x
        lo = _fma(x, x, -hi)  # the exact square is hi + lo
        total = csum + hi  # fast two-sum, lossless
        frac2 += (csum - total) + hi
        csum = total
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi = -h * h
    lo = _fma(-h, h, -hi)
    total = csum + hi
    frac2 += (csum - total) + hi
    csum = total
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)  # differential correction
    return h / scale


#: The smallest normal double: below it `python_hypot` leaves the answer to Python.
_DBL_MIN = 2.2250738585072014e-308


@njit(cache=True)
def python_hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` bit for bit when the larger of |x|, |y| is a normal number, 0,
    inf or NaN (CPython's own algorithm; libm's hypot can differ in the last bit). For a
    subnormal one it returns −1: CPython rounds those differently; ask it."""
    ax, ay = abs(x), abs(y)
    found_nan = ax != ax or ay != ay
    largest = ax if ax > 0.0 else 0.0  # CPython's max loop from 0.0: NaN never the largest
    largest = ay if ay > largest else largest
    if math.isinf(largest):
        return largest
    if found_nan:
        return math.nan
    if largest == 0.0:
        return largest
    if largest < _DBL_MIN:
        return -1.0
    return _norm2(ax, ay, math.frexp(largest)[1])


@njit(cache=True)
def force_peaks(force: np.ndarray, peaks: np.ndarray) -> bool:
    """Fold a force (world, N) into the peaks [magnitude, up (+z), down (−z), lateral]:
    `trial.outcome.OutcomeWatch.force`'s numbers (max keeps the old value on ties/NaN).
    False, having done nothing, for a subnormal lateral part (`python_hypot`)."""
    fx, fy, fz = force[0], force[1], force[2]
    lateral = python_hypot(fx, fy)
    if lateral < 0.0:
        return False
    magnitude = math.sqrt(fz * fz + lateral * lateral)
    if magnitude > peaks[0]:
        peaks[0] = magnitude
    if fz > peaks[1]:
        peaks[1] = fz
    if -fz > peaks[2]:
        peaks[2] = -fz
    if lateral > peaks[3]:
        peaks[3] = lateral
    return True


# ------------------------------------------------------------------ the gripper
#: Layout of `Gripper`'s state vector.
GRIP_COMMAND, GRIP_GOAL, GRIP_OPEN_IN, GRIP_STEP, GRIP_OPEN_M, GRIP_SIZE = 0, 1, 2, 3, 4, 5


@njit(cache=True)
def gripper_step(state: np.ndarray, left: np.ndarray, right: np.ndarray, ctrl: np.ndarray) -> None:
    """`Gripper.apply`: count down a pending release (then the servo target jumps to the
    fingers' mean position and the goal to open), move the target one step, write ctrl."""
    if state[GRIP_OPEN_IN] >= 0.0:
        state[GRIP_OPEN_IN] -= 1.0
        if state[GRIP_OPEN_IN] <= 0.0:
            state[GRIP_OPEN_IN] = -1.0
            state[GRIP_COMMAND] = (left[0] + right[0]) / 2.0
            state[GRIP_GOAL] = state[GRIP_OPEN_M]
    step = state[GRIP_STEP]
    move = state[GRIP_GOAL] - state[GRIP_COMMAND]
    if -step > move:  # max(move, −step), then min(·, step), as Python's max/min
        move = -step
    if step < move:
        move = step
    state[GRIP_COMMAND] += move
    ctrl[0] = state[GRIP_COMMAND]


# ------------------------------------------------------------------ the table
# Slots of the step table: addresses (A_*), integers and flags.
A_CDOF, A_COM, A_TCP_POS, A_TCP_MAT, A_FT_MAT, A_QPOS, A_QVEL, A_BIAS, A_CTRL = range(9)
A_GRIP_CTRL, A_FINGER_L, A_FINGER_R, A_FT_RAW, A_JAC, NV, DOF0, A_TWIST, A_PEAKS = range(9, 18)
PEAKS_ON, A_TARGET, A_REFERENCE, A_DESIRED, A_ORIENT, A_W, A_C, A_Z, A_CTRL_GAINS = range(18, 27)
A_GRIPPER, FT_NOISY, A_FT_BLOCK, A_FT_COUNT, A_FT_BIAS, A_FT_WRENCH, A_FT_WORLD, A_ZERO6 = range(27, 35)
OBSERVING, A_OBS_FORCE, A_OBS_REF, A_OBS_WDT, A_OBS_MAP, A_OBS_GAINS, A_LIMITS, LIMITS_ON = range(35, 43)
A_ARM_CLOCK = 43
TABLE_SIZE = 44
#: What `begin_step` leaves to Python (bits of its answer).
DYNAMICS_DUE, PEAKS_TO_PYTHON = 1, 2
#: Layout of the limits vector: box low, box high, shoulder, wrist − TCP, reach.
LIM_LO, LIM_HI, LIM_SHOULDER, LIM_WRIST, LIM_REACH, LIM_SIZE = 0, 3, 6, 9, 12, 13
#: Relative margin of `clip_target`'s reach test: within it the exact (numpy) test decides.
REACH_MARGIN = 1e-9


@njit(cache=True)
def _v(t: np.ndarray, slot: int, n: int) -> np.ndarray:
    return carray(_f64_at(t[slot]), n)


@njit(cache=True)
def _m(t: np.ndarray, slot: int, rows: int, cols: int) -> np.ndarray:
    return carray(_f64_at(t[slot]), (rows, cols))


@njit(cache=True)
def begin_step(t: np.ndarray) -> int:
    """After mj_step1: `arm_kinematics`, the count towards the next dynamics refresh
    (`ArmState.tick`) and, once a handover started, the force peaks. Returns what is left
    to Python: DYNAMICS_DUE (call `ArmState.tick`, which refreshes), PEAKS_TO_PYTHON
    (fold this force in Python: `force_peaks`)."""
    arm_kinematics(_m(t, A_CDOF, 7, 6), _v(t, A_COM, 3), _v(t, A_TCP_POS, 3), _v(t, A_QVEL, 7),
                   _m(t, A_JAC, 6, t[NV]), t[DOF0], _v(t, A_TWIST, 6))
    left = 0
    clock = carray(_i64_at(t[A_ARM_CLOCK]), 1)
    if clock[0] == 0:
        left |= DYNAMICS_DUE
    else:
        clock[0] -= 1
    if t[PEAKS_ON] and not force_peaks(_v(t, A_OBS_FORCE, 3), _v(t, A_PEAKS, 4)):
        left |= PEAKS_TO_PYTHON
    return left


@njit(cache=True)
def before_physics(t: np.ndarray) -> None:
    """Before mj_step2: `CartesianController.apply` (gains folded), then `Gripper.apply`."""
    g = _v(t, A_CTRL_GAINS, 5)
    control_step(_v(t, A_TARGET, 3), _v(t, A_REFERENCE, 3), _v(t, A_DESIRED, 3), _v(t, A_TCP_POS, 3),
                         _m(t, A_ORIENT, 3, 3), _m(t, A_TCP_MAT, 3, 3), _v(t, A_QPOS, 7), _v(t, A_QVEL, 7),
                         _m(t, A_W, 7, 20), _v(t, A_C, 7), _v(t, A_BIAS, 7), _v(t, A_Z, 20), _v(t, A_CTRL, 7),
                         g[0], g[1], g[2], g[3], g[4])
    gripper_step(_v(t, A_GRIPPER, GRIP_SIZE), _v(t, A_FINGER_L, 1), _v(t, A_FINGER_R, 1), _v(t, A_GRIP_CTRL, 1))


@njit(cache=True)
def after_physics(t: np.ndarray) -> bool:
    """After mj_step2: the F/T reading without faults (`ForceTorqueSensor.force_world`),
    then, if observing, `MomentumObserver.update` (map refreshed). Returns False, having
    done nothing, when the noise block is used up: refill it and call again."""
    counts = carray(_i64_at(t[A_FT_COUNT]), 2)  # readings, noise cursor
    if t[FT_NOISY]:
        if counts[1] == NOISE_BLOCK:
            return False
        noise = _m(t, A_FT_BLOCK, NOISE_BLOCK, 6)[counts[1]]
        counts[1] += 1
    else:
        noise = _v(t, A_ZERO6, 6)
    world = _v(t, A_FT_WORLD, 3)
    force_world(_v(t, A_FT_RAW, 6), noise, _v(t, A_FT_BIAS, 3), _m(t, A_FT_MAT, 3, 3),
                        _v(t, A_FT_WRENCH, 6), world)
    counts[0] += 1
    if t[OBSERVING]:
        g = _v(t, A_OBS_GAINS, 2)
        observer_step(world, _v(t, A_OBS_FORCE, 3), _v(t, A_OBS_REF, 3), _v(t, A_OBS_WDT, 3),
                              _m(t, A_OBS_MAP, 3, 7), _v(t, A_QVEL, 7), g[0], g[1])
    return True


@njit(cache=True)
def clip_target(t: np.ndarray, reference) -> int:
    """r_d into the controller's target: clipped into the box (`ReachLimits.apply`'s
    np.minimum(np.maximum(·, lo), hi)) when limits are set, else as given. Returns 1 when
    the wrist may be beyond its reach (within `REACH_MARGIN`): `ReachLimits.within_reach`
    decides then, on the target as written; −1 for a reference that is not 3 long."""
    if len(reference) != 3:
        return -1
    target = _v(t, A_TARGET, 3)
    if not t[LIMITS_ON]:
        for i in range(3):
            target[i] = reference[i]
        return 0
    lim = _v(t, A_LIMITS, LIM_SIZE)
    length2 = 0.0
    for i in range(3):
        x, lo, hi = reference[i], lim[LIM_LO + i], lim[LIM_HI + i]
        x = x if (x >= lo or x != x) else lo  # np.maximum, then np.minimum (NaN propagates)
        target[i] = x if (x <= hi or x != x) else hi
        arm = target[i] + lim[LIM_WRIST + i] - lim[LIM_SHOULDER + i]
        length2 += arm * arm
    reach = lim[LIM_REACH]
    return 1 if length2 >= reach * reach * (1.0 - REACH_MARGIN) else 0
