"""The robot's 1 kHz step in three compiled calls (`handover_sim.robot.rig.RobotRig`).

    begin_step       after mj_step1: TCP Jacobian and twist (ArmState), the peaks of the
                     observer force the policy is about to see
    before_physics   before mj_step2: controller torques (`kernels.control_step`), gripper
    after_physics    after mj_step2: F/T reading (no faults), momentum observer update

plus `clip_target` for a command's reach limits. The arithmetic is the components' own
(`kernels`, `ArmState`, `Gripper`, `ForceTorqueSensor`, `MomentumObserver`), bit for bit:
only the Python calls between them are gone.

Why a table of addresses: a numba call costs ~50 ns per array argument (unboxing), and a
step touches ~40 arrays (MuJoCo's and the components'). `StepTable` holds, once, the
address of each (every one of them lives as long as the rig and is only ever written in
place) plus a few integers and flags; each kernel takes the table alone and views the
memory with `carray`. The components keep owning their arrays and their own per-call
methods (used outside the rig and by the tests).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import carray, njit, types
from numba.extending import intrinsic

from handover_sim.robot import kernels

__all__ = ["NOISE_BLOCK", "StepTable", "arm_kinematics", "python_hypot"]

#: F/T noise rows drawn per refill (`ForceTorqueSensor`).
NOISE_BLOCK = 1024


@intrinsic
def _f64_at(typingctx, address):
    """The float64 pointer at an integer address."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))
    return types.CPointer(types.float64)(types.int64), codegen


@intrinsic
def _i64_at(typingctx, address):
    """The int64 pointer at an integer address."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int64)))
    return types.CPointer(types.int64)(types.int64), codegen


@intrinsic
def _fma(typingctx, a, b, c):
    """a·b + c rounded once (IEEE fused multiply-add, as compiled C with FMA contraction)."""
    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(fn, args)
    return types.float64(types.float64, types.float64, types.float64), codegen


# ------------------------------------------------------------------ arm kinematics
@njit(cache=True)
def arm_kinematics(cdof: np.ndarray, com: np.ndarray, point: np.ndarray, qvel: np.ndarray, jac: np.ndarray,
                   dof0: int, twist: np.ndarray) -> None:
    """The arm's columns of the TCP Jacobian into ``jac`` (6×nv, linear rows first) and the
    twist J q̇ into ``twist``.

    The Jacobian is MuJoCo's mj_jac (mj_jacSite) for the arm dofs, the same operations:
    rotation rows cdof[0:3], translation rows cdof[3:6] + cdof[0:3] × (point − subtree com
    of the root). The other columns are left as they are (zero: only the arm moves the TCP).
    The twist is numpy's ``jacobian @ qvel`` as OpenBLAS's dgemv_t computes it for 7
    columns (a 4-wide block, its products summed as (p0 + p2) + (p1 + p3), then the tail
    a4x4 + a5x5 + a6x6 with its products fused as C compiles it), so the bits are numpy's;
    `tests/robot/test_fused.py` checks both against MuJoCo and numpy."""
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
def _two_product(x: float, y: float) -> tuple[float, float]:
    z = x * y
    return z, _fma(x, y, -z)


@njit(cache=True)
def _norm2(ax: float, ay: float, max_e: int) -> float:
    """CPython's vector_norm (Modules/mathmodule.c) for two finite, non-negative numbers,
    the larger normal, with frexp exponent ``max_e``."""
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (ax * scale, ay * scale):  # lossless scaling
        hi, lo = _two_product(x, x)
        total = csum + hi  # fast two-sum, lossless
        frac2 += (csum - total) + hi
        csum = total
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_product(-h, h)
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
    largest = 0.0
    if ax > largest:
        largest = ax
    if ay > largest:
        largest = ay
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


def _address(array: np.ndarray, dtype=np.float64) -> int:
    if array.dtype != dtype or not array.flags.c_contiguous:
        raise ValueError(f"a step-table array must be C-contiguous {np.dtype(dtype).name}")
    return int(array.ctypes.data)


class StepTable:
    """The addresses and flags the fused kernels read (see the module docstring).

    Built from a rig's components once; it keeps references to every array it points
    into, so none is freed while the table lives."""

    def __init__(self, model, data, index, state, controller, gripper, ft, observer, peaks: np.ndarray) -> None:
        q0, d0, a0 = int(index.qpos[0]), int(index.dof[0]), int(index.actuators[0])
        left, right = (int(i) for i in index.finger_qpos)
        body = int(model.site_bodyid[index.tcp_site])
        ft_start = index.ft_force.start
        self.table = np.zeros(TABLE_SIZE, np.int64)
        #: A zero noise row, and the reach limits once a handover sets them.
        self._zero6, self.limits = np.zeros(6), np.zeros(LIM_SIZE)
        views = {
            A_CDOF: data.cdof[d0:d0 + 7], A_COM: data.subtree_com[model.body_rootid[body]],
            A_TCP_POS: data.site_xpos[index.tcp_site], A_TCP_MAT: data.site_xmat[index.tcp_site],
            A_FT_MAT: data.site_xmat[index.ft_site], A_QPOS: data.qpos[q0:q0 + 7], A_QVEL: data.qvel[d0:d0 + 7],
            A_BIAS: data.qfrc_bias[d0:d0 + 7], A_CTRL: data.ctrl[a0:a0 + 7],
            A_GRIP_CTRL: data.ctrl[index.gripper_actuator:index.gripper_actuator + 1],
            A_FINGER_L: data.qpos[left:left + 1], A_FINGER_R: data.qpos[right:right + 1],
            A_FT_RAW: data.sensordata[ft_start:ft_start + 6], A_JAC: state._jac_full, A_TWIST: state.twist,
            A_PEAKS: peaks, A_TARGET: controller.target, A_REFERENCE: controller.reference,
            A_DESIRED: controller.desired_velocity, A_ORIENT: controller.orientation, A_W: controller._w,
            A_C: controller._c, A_Z: controller._z, A_CTRL_GAINS: controller._gains, A_GRIPPER: gripper._state,
            A_FT_BLOCK: ft._block, A_FT_BIAS: ft.bias, A_FT_WRENCH: ft.wrench, A_FT_WORLD: ft._world,
            A_ZERO6: self._zero6, A_OBS_FORCE: observer.force, A_OBS_REF: observer._reference,
            A_OBS_WDT: observer._weight_dt, A_OBS_MAP: observer._momentum_map, A_OBS_GAINS: observer._gains,
            A_LIMITS: self.limits,
        }
        for slot, array in views.items():
            self.table[slot] = _address(array)
        self.table[A_FT_COUNT] = _address(ft._counts, np.int64)
        self.table[A_ARM_CLOCK] = _address(state._clock, np.int64)
        self.table[NV], self.table[DOF0] = model.nv, d0
        self.table[FT_NOISY] = int(ft._noisy)
        self._keep = (views, ft._counts, state._clock)

    def set_flag(self, slot: int, on: bool) -> None:
        self.table[slot] = int(on)

    def set_limits(self, limits) -> None:
        """Reach limits for `clip_target` (a `ReachLimits`), or None: r_d unlimited."""
        if limits is None:
            self.table[LIMITS_ON] = 0
            return
        lim = self.limits
        lim[LIM_LO:LIM_LO + 3], lim[LIM_HI:LIM_HI + 3] = limits.box_lo_m, limits.box_hi_m
        lim[LIM_SHOULDER:LIM_SHOULDER + 3], lim[LIM_WRIST:LIM_WRIST + 3] = limits.shoulder_m, limits.wrist_from_tcp_m
        lim[LIM_REACH] = limits.reach_m
        self.table[LIMITS_ON] = 1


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
    kernels.control_step(_v(t, A_TARGET, 3), _v(t, A_REFERENCE, 3), _v(t, A_DESIRED, 3), _v(t, A_TCP_POS, 3),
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
    kernels.force_world(_v(t, A_FT_RAW, 6), noise, _v(t, A_FT_BIAS, 3), _m(t, A_FT_MAT, 3, 3),
                        _v(t, A_FT_WRENCH, 6), world)
    counts[0] += 1
    if t[OBSERVING]:
        g = _v(t, A_OBS_GAINS, 2)
        kernels.observer_step(world, _v(t, A_OBS_FORCE, 3), _v(t, A_OBS_REF, 3), _v(t, A_OBS_WDT, 3),
                              _m(t, A_OBS_MAP, 3, 7), _v(t, A_QVEL, 7), g[0], g[1])
    return True


@njit(cache=True)
def _maximum(a: float, b: float) -> float:
    return a if (a >= b or a != a) else b  # np.maximum: NaN propagates


@njit(cache=True)
def _minimum(a: float, b: float) -> float:
    return a if (a <= b or a != a) else b  # np.minimum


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
        target[i] = _minimum(_maximum(reference[i], lim[LIM_LO + i]), lim[LIM_HI + i])
        arm = target[i] + lim[LIM_WRIST + i] - lim[LIM_SHOULDER + i]
        length2 += arm * arm
    reach = lim[LIM_REACH]
    return 1 if length2 >= reach * reach * (1.0 - REACH_MARGIN) else 0
