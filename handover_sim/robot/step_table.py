"""The table of addresses the fused rig step reads (`handover_sim.robot.fused`): built
once per rig from its components (see `fused` for why addresses).
"""

from __future__ import annotations

import numpy as np

from handover_sim.robot.fused import (
    A_ARM_CLOCK, A_BIAS, A_C, A_CDOF, A_COM, A_CTRL, A_CTRL_GAINS, A_DESIRED, A_FINGER_L, A_FINGER_R, A_FT_BIAS,
    A_FT_BLOCK, A_FT_COUNT, A_FT_MAT, A_FT_RAW, A_FT_WORLD, A_FT_WRENCH, A_GRIP_CTRL, A_GRIPPER, A_JAC, A_LIMITS,
    A_OBS_FORCE, A_OBS_GAINS, A_OBS_MAP, A_OBS_REF, A_OBS_WDT, A_ORIENT, A_PEAKS, A_QPOS, A_QVEL, A_REFERENCE,
    A_TARGET, A_TCP_MAT, A_TCP_POS, A_TWIST, A_W, A_Z, A_ZERO6, DOF0, FT_NOISY, LIM_HI, LIM_LO, LIM_REACH,
    LIM_SHOULDER, LIM_SIZE, LIM_WRIST, LIMITS_ON, NV, TABLE_SIZE)

__all__ = ["StepTable"]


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
