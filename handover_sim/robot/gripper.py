"""The Franka Hand: grasp and release commands, and its per-step servo (`gripper_step`,
compiled; the rig's step calls it)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from handover_sim.numba_ext import kernel
from handover_sim.robot.model import FINGER_OPEN_M, RobotIndex

__all__ = ["GRIPPER_LATENCY_S", "GRIP_COMMAND", "GRIP_GOAL", "GRIP_OPEN_IN", "GRIP_OPEN_M", "GRIP_SIZE", "GRIP_STEP",
           "Gripper", "gripper_step", "opens_within", "release_pending"]

#: Layout of `Gripper`'s state vector.
GRIP_COMMAND, GRIP_GOAL, GRIP_OPEN_IN, GRIP_STEP, GRIP_OPEN_M, GRIP_SIZE = 0, 1, 2, 3, 4, 5


@kernel
def gripper_step(state: np.ndarray, left: np.ndarray, right: np.ndarray, ctrl: np.ndarray) -> None:
    """One gripper step: count down a pending release (then the servo target jumps to the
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


@kernel
def release_pending(state: np.ndarray) -> bool:
    """A release was commanded and the fingers have not started to open yet."""
    return state[GRIP_OPEN_IN] >= 0.0


@kernel
def opens_within(state: np.ndarray, steps: int) -> bool:
    """The fingers started to open, or start within ``steps`` steps (after a release)."""
    return not release_pending(state) or int(state[GRIP_OPEN_IN]) <= steps


#: The Franka Hand's release command latency (s): see `Gripper` for the measurements
#: behind it. An experiment file's `[robot] gripper_latency_s` (RobotSettings) sets it.
GRIPPER_LATENCY_S = 0.75


class Gripper:
    """Franka Hand commands: close at constant speed until the 70 N force limit
    holds the object, open at constant speed.

    The servo target (half-opening per finger) moves at `speed_mps`. A release takes
    effect `release_latency_s` after it is commanded: the Franka Hand is driven through
    its own non-real-time command interface, and users measure 0.5–1 s from a move or
    grasp command to the start of the motion (libfranka issues 177 and 226, franky
    issue 76: `move_async` blocks ~0.5 s, gello issue 54: 0.5–1 s); we take 0.75 s, the
    middle of that range. (Until session 3 it was 0.5 s, the low end; on the 12-person
    calibration draw the middle raised force_thr's success on direct grasps, whose
    grip is still building 0.5 s after the first touch. Pilot-side figures are in the
    issue 6 closing note.) Then the squeeze stops at once (the target jumps to the fingers'
    position) and the fingers open to 0.08 m.
    """

    def __init__(self, model: mujoco.MjModel, index: RobotIndex, *, speed_mps: float = 0.05,
                 release_latency_s: float = GRIPPER_LATENCY_S) -> None:
        if not (math.isfinite(release_latency_s) and release_latency_s >= 0):
            raise ValueError(f"release_latency_s must be a finite number ≥ 0, got {release_latency_s!r}")
        self.index = index
        self.dt = float(model.opt.timestep)
        self.speed = speed_mps
        self.release_latency_s = release_latency_s
        # The state as one vector (`gripper_step` advances it, in the rig's compiled step):
        # servo target, goal, steps until a pending release (−1: none), the target's move
        # per step, the open half-opening.
        self._state = np.zeros(GRIP_SIZE)
        self._state[GRIP_OPEN_IN] = -1.0
        self._state[GRIP_STEP] = self.speed * self.dt
        self._state[GRIP_OPEN_M] = FINGER_OPEN_M
        self.command = FINGER_OPEN_M
        self.goal = FINGER_OPEN_M

    @property
    def state(self) -> np.ndarray:
        """The state vector `gripper_step` advances (layout ``GRIP_*``; read-only: the
        array is fixed, its contents not)."""
        return self._state

    @property
    def command(self) -> float:
        """The servo target, half-opening per finger (m)."""
        return float(self._state[GRIP_COMMAND])

    @command.setter
    def command(self, value: float) -> None:
        self._state[GRIP_COMMAND] = value

    @property
    def goal(self) -> float:
        """Where the servo target is moving (m): 0 squeezing, FINGER_OPEN_M opening."""
        return float(self._state[GRIP_GOAL])

    @goal.setter
    def goal(self, value: float) -> None:
        self._state[GRIP_GOAL] = value

    @property
    def _open_in(self) -> int | None:
        steps = self._state[GRIP_OPEN_IN]
        return None if steps < 0 else int(steps)

    @_open_in.setter
    def _open_in(self, steps: int | None) -> None:
        self._state[GRIP_OPEN_IN] = -1.0 if steps is None else float(steps)

    def set_opening(self, data: mujoco.MjData, opening_m: float) -> None:
        """Place fingers and servo at an opening (m) instantly, e.g. at scene setup."""
        half = min(max(opening_m / 2.0, 0.0), FINGER_OPEN_M)
        data.qpos[self.index.finger_qpos] = half
        self.command = self.goal = half
        data.ctrl[self.index.gripper_actuator] = half

    def close(self) -> None:
        """Squeeze: drive the target to fully closed; the force limit sets the grip."""
        self.goal = 0.0

    def grasp(self, width_m: float) -> None:
        """Grasp an object of known width (the Franka grasp action): the servo target
        jumps 5 mm inside the object, where the 140 N tendon force limit is already
        reached (kp · 4 mm), so the full grasp force acts from the first step."""
        self.command = max(width_m / 2.0 - 0.005, 0.0)
        self.goal = 0.0

    def open(self, data: mujoco.MjData, *, immediately: bool = False) -> None:
        """Release: after the command latency (or now), stop squeezing and open."""
        self._open_in = 0 if immediately else round(self.release_latency_s / self.dt)
        if self._open_in == 0:
            self._start_opening(data)

    def _start_opening(self, data: mujoco.MjData) -> None:
        self._open_in = None
        self.command = float(data.qpos[self.index.finger_qpos].mean())
        self.goal = FINGER_OPEN_M

    @property
    def is_open(self) -> bool:
        return self.goal == FINGER_OPEN_M

    @property
    def release_latency_steps(self) -> int:
        """Steps from a release command to the fingers starting to open."""
        return round(self.release_latency_s / self.dt)

    def opens_within(self, steps: int) -> bool:
        """The fingers started to open, or start within ``steps`` steps (after a release)."""
        return opens_within(self._state, steps)

    @property
    def release_pending(self) -> bool:
        """A release was commanded and the fingers have not started to open yet."""
        return release_pending(self._state)
