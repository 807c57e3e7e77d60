"""The robot's settings an experiment file may vary (`[robot]`): the gripper's command
latency, the wrist reach limit and the operational box.

Defaults are the values every published run used (each is documented where its
constant is defined), so a run without a `[robot]` table reproduces the paper
protocol's table. The trial job carries these settings; the rig, its gripper and its
reach limits take them from the job.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from handover_sim.config import check
from handover_sim.robot.gripper import GRIPPER_LATENCY_S
from handover_sim.robot.limits import WORKSPACE_HALF_EXTENT_M, WRIST_REACH_M

__all__ = ["RobotSettings"]


@dataclass(frozen=True, kw_only=True)
class RobotSettings:
    """`[robot]`: settings of the rig the paper does not give."""

    #: Time from the release command to the fingers starting to open (s); default
    #: 0.75 s, the middle of the 0.5–1 s users measure on the Franka Hand
    #: (`robot.gripper.GRIPPER_LATENCY_S`).
    gripper_latency_s: float = GRIPPER_LATENCY_S
    #: Farthest the wrist may be taken from the shoulder (m); default 0.75 m, short of
    #: the straight elbow (`robot.limits.WRIST_REACH_M`).
    wrist_reach_m: float = WRIST_REACH_M
    #: The operational box: r_d is kept within these half extents (x, y, z, m) around
    #: the start-pose centre; default (0.15, 0.20, 0.15) m
    #: (`robot.limits.WORKSPACE_HALF_EXTENT_M`).
    workspace_half_extent_m: tuple[float, float, float] = WORKSPACE_HALF_EXTENT_M

    def __post_init__(self) -> None:
        def number(value) -> bool:
            return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)

        latency = self.gripper_latency_s
        check(number(latency) and 0 <= latency <= 5, "gripper_latency_s",
              f"must be in [0, 5] s (a Franka Hand takes 0.5–1 s), got {latency!r}")
        reach = self.wrist_reach_m
        check(number(reach) and 0.3 <= reach <= 0.855, "wrist_reach_m",
              f"must be in [0.3, 0.855] m (the FR3 reaches 0.855 m), got {reach!r}")
        half = tuple(self.workspace_half_extent_m)
        object.__setattr__(self, "workspace_half_extent_m", half)
        check(len(half) == 3 and all(number(h) and 0.01 <= h <= 0.5 for h in half), "workspace_half_extent_m",
              f"needs 3 half extents [x, y, z], each in [0.01, 0.5] m (the FR3 reaches 0.855 m), got {list(half)!r}")
