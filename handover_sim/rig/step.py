"""The rig's 1 kHz step compiled into three calls over one table of addresses
(`handover_sim.rig.robot_rig.RobotRig`):

    begin_step       after mj_step1: the arm's Jacobian, twist and dynamics count
                     (`robot.model.arm_step`), the peaks of the observer force the policy
                     is about to see (`rig.peaks.force_peaks`)
    before_physics   before mj_step2: the controller's torques (`robot.controller.
                     control_step`), the gripper's servo (`robot.gripper.gripper_step`)
    after_physics    after mj_step2: the F/T reading with its noise (`sensing.ft.read_ft`),
                     the momentum observer (`sensing.observer.observer_step`)

plus `begin_through`, the first two in one call for a step where nothing acts between
them (no command, no human update: `RobotRig.begin_step(through=True)`), and
`clip_target`, a command's reference into the box (`robot.limits.clip_into_box`).
The step holds no arithmetic of its own: each call is the components' kernels in order,
on views of the table's memory; only the Python between them is gone.

Why a table of addresses (`StepTable`): a numba call costs ~50 ns per array argument and
a step touches ~40 arrays (MuJoCo's and the components'). Each component allocates its
arrays once and exposes them as a frozen struct (`ControllerArrays`, `FTArrays`, …)
behind a read-only property, so none can be rebound under the table; the table holds
their addresses, plus a few integers and flags; a step kernel takes the table alone and
views the memory with `carray`.
"""

from __future__ import annotations

import numpy as np
from numba import carray

from handover_sim.numba_ext import f64_at, i64_at, kernel
from handover_sim.rig.peaks import PEAKS_SIZE, force_peaks
from handover_sim.robot.controller import control_step
from handover_sim.robot.gripper import GRIP_SIZE, gripper_step
from handover_sim.robot.limits import LIM_SIZE, clip_into_box, pull_within_reach
from handover_sim.robot.model import arm_step
from handover_sim.sensing.ft import NOISE_BLOCK, read_ft
from handover_sim.sensing.observer import observer_step

__all__ = ["StepTable", "after_physics", "before_physics", "begin_step", "begin_through", "clip_target"]

# Slots of the step table: addresses (A_*), integers and flags.
A_CDOF, A_COM, A_TCP_POS, A_TCP_MAT, A_FT_MAT, A_QPOS, A_QVEL, A_BIAS, A_CTRL = range(9)
A_GRIP_CTRL, A_FINGER_L, A_FINGER_R, A_FT_RAW, A_JAC, NV, DOF0, A_TWIST, A_PEAKS = range(9, 18)
PEAKS_ON, A_TARGET, A_REFERENCE, A_DESIRED, A_ORIENT, A_W, A_C, A_Z, A_CTRL_GAINS = range(18, 27)
A_GRIPPER, FT_NOISY, A_FT_BLOCK, A_FT_COUNT, A_FT_BIAS, A_FT_WRENCH, A_FT_WORLD = range(27, 34)
OBSERVING, A_OBS_FORCE, A_OBS_REF, A_OBS_WDT, A_OBS_MAP, A_OBS_GAINS, A_LIMITS, LIMITS_ON = range(34, 42)
A_ARM_CLOCK = 42
TABLE_SIZE = 43
#: What `begin_step` leaves to Python (bits of its answer): the arm's dynamics refresh
#: (`ArmState.refresh_dynamics`), the peaks of a subnormal force (`fold_with_math_hypot`);
#: `begin_through`'s answer when it did `before_physics` too.
DYNAMICS_DUE, PEAKS_TO_PYTHON, BEFORE_DONE = 1, 2, 4


@kernel
def _v(t: np.ndarray, slot: int, n: int) -> np.ndarray:
    return carray(f64_at(t[slot]), n)


@kernel
def _m(t: np.ndarray, slot: int, rows: int, cols: int) -> np.ndarray:
    return carray(f64_at(t[slot]), (rows, cols))


@kernel
def begin_step(t: np.ndarray) -> int:
    """After mj_step1: `arm_step` and, once a handover started, `force_peaks`. Returns
    what is left to Python: DYNAMICS_DUE, PEAKS_TO_PYTHON (bits)."""
    left = 0
    if arm_step(_m(t, A_CDOF, 7, 6), _v(t, A_COM, 3), _v(t, A_TCP_POS, 3), _v(t, A_QVEL, 7),
                _m(t, A_JAC, 6, t[NV]), t[DOF0], _v(t, A_TWIST, 6), carray(i64_at(t[A_ARM_CLOCK]), 1)):
        left |= DYNAMICS_DUE
    if t[PEAKS_ON] and not force_peaks(_v(t, A_OBS_FORCE, 3), _v(t, A_PEAKS, PEAKS_SIZE)):
        left |= PEAKS_TO_PYTHON
    return left


@kernel
def before_physics(t: np.ndarray) -> None:
    """Before mj_step2: `control_step` (the gains folded), then `gripper_step`."""
    g = _v(t, A_CTRL_GAINS, 5)
    control_step(_v(t, A_TARGET, 3), _v(t, A_REFERENCE, 3), _v(t, A_DESIRED, 3), _v(t, A_TCP_POS, 3),
                 _m(t, A_ORIENT, 3, 3), _m(t, A_TCP_MAT, 3, 3), _v(t, A_QPOS, 7), _v(t, A_QVEL, 7),
                 _m(t, A_W, 7, 20), _v(t, A_C, 7), _v(t, A_BIAS, 7), _v(t, A_Z, 20), _v(t, A_CTRL, 7),
                 g[0], g[1], g[2], g[3], g[4])
    gripper_step(_v(t, A_GRIPPER, GRIP_SIZE), _v(t, A_FINGER_L, 1), _v(t, A_FINGER_R, 1), _v(t, A_GRIP_CTRL, 1))


@kernel
def begin_through(t: np.ndarray) -> int:
    """`begin_step`, then, if it left nothing to Python, `before_physics` (answer
    BEFORE_DONE); else its answer, `before_physics` not done."""
    left = begin_step(t)
    if left:
        return left
    before_physics(t)
    return BEFORE_DONE


@kernel
def after_physics(t: np.ndarray) -> bool:
    """After mj_step2: `read_ft` (a sensor without faults), then, if observing,
    `observer_step` (its map refreshed by Python). Returns False, having done nothing,
    when the noise block is used up: refill it and call again."""
    world = _v(t, A_FT_WORLD, 3)
    if not read_ft(_v(t, A_FT_RAW, 6), _m(t, A_FT_BLOCK, NOISE_BLOCK, 6), carray(i64_at(t[A_FT_COUNT]), 2),
                   t[FT_NOISY] != 0, _v(t, A_FT_BIAS, 3), _m(t, A_FT_MAT, 3, 3), _v(t, A_FT_WRENCH, 6), world, True):
        return False
    if t[OBSERVING]:
        g = _v(t, A_OBS_GAINS, 2)
        observer_step(world, _v(t, A_OBS_FORCE, 3), _v(t, A_OBS_REF, 3), _v(t, A_OBS_WDT, 3),
                      _m(t, A_OBS_MAP, 3, 7), _v(t, A_QVEL, 7), g[0], g[1])
    return True


@kernel
def clip_target(t: np.ndarray, reference) -> int:
    """r_d into the controller's target: when limits are set, `clip_into_box` and, where
    the wrist may be beyond its reach, `pull_within_reach`; else as given. Returns 0; 1
    when `ReachLimits.within_reach` must pull it in (in numpy); −1, having done nothing,
    for a reference that is not 3 long."""
    if len(reference) != 3:
        return -1
    target = _v(t, A_TARGET, 3)
    if not t[LIMITS_ON]:
        for i in range(3):
            target[i] = reference[i]
        return 0
    limits = _v(t, A_LIMITS, LIM_SIZE)
    if clip_into_box(limits, reference, target) and not pull_within_reach(limits, target):
        return 1
    return 0


def _address(array: np.ndarray, dtype=np.float64) -> int:
    if array.dtype != dtype or not array.flags.c_contiguous:
        raise ValueError(f"a step-table array must be C-contiguous {np.dtype(dtype).name}")
    return int(array.ctypes.data)


class StepTable:
    """The addresses and flags the step kernels read (see the module docstring).

    Built once per rig from its components' array structs (each allocated once by its
    component and never rebound); it keeps references to every array it points into, so
    none is freed while the table lives. It owns the force peaks and the reach limits the
    kernels read."""

    def __init__(self, model, data, index, state, controller, gripper, ft, observer) -> None:
        q0, d0, a0 = int(index.qpos[0]), int(index.dof[0]), int(index.actuators[0])
        left, right = (int(i) for i in index.finger_qpos)
        body = int(model.site_bodyid[index.tcp_site])
        ft_start = index.ft_force.start
        arm, ctrl, sensor, obs = state.arrays, controller.arrays, ft.arrays, observer.arrays
        self.table = np.zeros(TABLE_SIZE, np.int64)
        #: Peaks of the observer force since the handover started (layout `rig.peaks`).
        self.peaks = np.zeros(PEAKS_SIZE)
        #: The reach limits `clip_target` reads (`ReachLimits.packed`), once set.
        self.limits = np.zeros(LIM_SIZE)
        views = {
            A_CDOF: data.cdof[d0:d0 + 7], A_COM: data.subtree_com[model.body_rootid[body]],
            A_TCP_POS: data.site_xpos[index.tcp_site], A_TCP_MAT: data.site_xmat[index.tcp_site],
            A_FT_MAT: data.site_xmat[index.ft_site], A_QPOS: data.qpos[q0:q0 + 7], A_QVEL: data.qvel[d0:d0 + 7],
            A_BIAS: data.qfrc_bias[d0:d0 + 7], A_CTRL: data.ctrl[a0:a0 + 7],
            A_GRIP_CTRL: data.ctrl[index.gripper_actuator:index.gripper_actuator + 1],
            A_FINGER_L: data.qpos[left:left + 1], A_FINGER_R: data.qpos[right:right + 1],
            A_FT_RAW: data.sensordata[ft_start:ft_start + 6], A_JAC: arm.jacobian_full, A_TWIST: arm.twist,
            A_PEAKS: self.peaks, A_TARGET: ctrl.target, A_REFERENCE: ctrl.reference,
            A_DESIRED: ctrl.desired_velocity, A_ORIENT: ctrl.orientation, A_W: ctrl.w, A_C: ctrl.c, A_Z: ctrl.z,
            A_CTRL_GAINS: ctrl.gains, A_GRIPPER: gripper.state, A_FT_BLOCK: sensor.block, A_FT_BIAS: sensor.bias,
            A_FT_WRENCH: sensor.wrench, A_FT_WORLD: sensor.world, A_OBS_FORCE: obs.force, A_OBS_REF: obs.reference,
            A_OBS_WDT: obs.weight_dt, A_OBS_MAP: obs.momentum_map, A_OBS_GAINS: obs.gains, A_LIMITS: self.limits,
        }
        for slot, array in views.items():
            self.table[slot] = _address(array)
        self.table[A_FT_COUNT] = _address(sensor.counts, np.int64)
        self.table[A_ARM_CLOCK] = _address(arm.clock, np.int64)
        self.table[NV], self.table[DOF0] = model.nv, d0
        self.table[FT_NOISY] = int(ft.noisy)
        self._keep = (views, sensor.counts, arm.clock)

    def set_flag(self, slot: int, on: bool) -> None:
        self.table[slot] = int(on)

    def set_limits(self, limits) -> None:
        """Reach limits for `clip_target` (a `ReachLimits`), or None: r_d unlimited."""
        if limits is None:
            self.table[LIMITS_ON] = 0
            return
        self.limits[:] = limits.packed
        self.table[LIMITS_ON] = 1
