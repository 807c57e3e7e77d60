"""The arm's reach during a handover: the operational box and the wrist reach limit.

Both act on the reference r_d a policy asks for, in this order:

1. the operational box: r_d is clipped into a box around the start-pose centre (the
   experiment's `[robot] workspace_half_extent_m`, default `WORKSPACE_HALF_EXTENT_M`). The paper guided participants back by voice
   when their hand left the robot's operational range; the robot itself never leaves it;
2. the wrist reach: r_d is pulled in towards the shoulder so the wrist (joint 7,
   `WRIST_BODY`) stays within `[robot] wrist_reach_m` (default `WRIST_REACH_M`) of the shoulder (joint 2, `SHOULDER_BODY`).
   The orientation is held during a handover, so the wrist's offset from the TCP is
   constant; it is measured once the object is grasped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["SHOULDER_BODY", "WORKSPACE_HALF_EXTENT_M", "WRIST_BODY", "WRIST_REACH_M", "ReachLimits"]

#: Farthest the wrist (joint 7, fr3_link7) may be taken from the shoulder (joint 2,
#: fr3_link2) (m). Holding an object from above, the wrist sits 0.24 m over the TCP;
#: beyond ≈ 0.78 m the elbow is straight (joint 4 at its limit), the IK finds no posture
#: and the operational-space controller saturates and drops the arm (6 of the 8 pilot
#: active_sensing trials with the mug and the drill before this limit). Side grasps
#: keep the wrist within 0.56 m of the shoulder in the whole workspace box, so the
#: limit never binds for them.
WRIST_REACH_M = 0.75
#: The robot's operational range: r_d is kept in this box around the start-pose centre
#: (half extents x, y, z, m). The paper guided participants back by voice when their
#: hand left the robot's operational range; the robot itself never leaves it. The
#: extents are well beyond the start-pose box (±0.03, ±0.05, ±0.03 m), room to meet the hand.
WORKSPACE_HALF_EXTENT_M = (0.15, 0.20, 0.15)
#: The body at the shoulder joint (joint 2) and the one at the wrist (joint 7).
SHOULDER_BODY = "fr3_link2"
WRIST_BODY = "fr3_link7"


@dataclass(frozen=True, eq=False)
class ReachLimits:
    """The operational box (world, m) and the wrist geometry the reach limit needs."""

    box_lo_m: np.ndarray
    box_hi_m: np.ndarray
    #: Shoulder position (world, m), fixed (the base does not move).
    shoulder_m: np.ndarray
    #: Wrist minus TCP (world, m), constant while the orientation is held.
    wrist_from_tcp_m: np.ndarray
    reach_m: float = WRIST_REACH_M

    @classmethod
    def measure(cls, model: mujoco.MjModel, data: mujoco.MjData, tcp_m: np.ndarray, *, centre_m: np.ndarray,
                half_extent_m: np.ndarray, reach_m: float = WRIST_REACH_M) -> "ReachLimits":
        """The limits for the posture in ``data`` (TCP at ``tcp_m``) and a box around ``centre_m``."""
        centre, half = np.asarray(centre_m, dtype=float), np.asarray(half_extent_m, dtype=float)
        return cls(box_lo_m=centre - half, box_hi_m=centre + half,
                   shoulder_m=data.xpos[model.body(SHOULDER_BODY).id].copy(),
                   wrist_from_tcp_m=data.xpos[model.body(WRIST_BODY).id] - tcp_m, reach_m=float(reach_m))

    def apply(self, reference_m: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``reference_m`` clipped into the box, then pulled within reach, written to ``out``."""
        # np.clip's numbers (it is min(max(x, lo), hi), NaN kept) without its wrappers (1 kHz).
        np.minimum(np.maximum(reference_m, self.box_lo_m, out=out), self.box_hi_m, out=out)
        self.within_reach(out)
        return out

    def within_reach(self, target: np.ndarray) -> None:
        """Pull a TCP target in (in place) so the wrist stays within `reach_m` of the shoulder."""
        arm = target + self.wrist_from_tcp_m - self.shoulder_m
        length = math.sqrt(arm.dot(arm))  # np.linalg.norm's own formula, without its wrapper
        if length > self.reach_m:
            target[:] = self.shoulder_m + arm * (self.reach_m / length) - self.wrist_from_tcp_m

    def wrist_distance_m(self, target: np.ndarray) -> float:
        """Shoulder-to-wrist distance with the TCP at ``target`` (m)."""
        return float(np.linalg.norm(np.asarray(target) + self.wrist_from_tcp_m - self.shoulder_m))
