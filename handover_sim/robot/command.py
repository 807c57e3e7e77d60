"""What the trial gives the robot each step: one command (reference, release)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["RobotCommand"]


class RobotCommand(NamedTuple):
    """One step's command to the rig (see `handover_sim.rig.robot_rig.RobotRig.command`).

    ``reference_m`` is the desired reference r_d (world, m) before the rig's reach limits;
    ``release`` opens the gripper (latched by the rig: from then on the arm holds still
    while the fingers open, whatever later commands say). Immutable; a named tuple rather
    than a frozen dataclass because one is made every 1 kHz step (about half the cost).
    """

    reference_m: np.ndarray
    release: bool = False
