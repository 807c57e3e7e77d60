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
from dataclasses import dataclass, field

import mujoco
import numpy as np

from handover_sim.numba_ext import SUM_NUMPY, kernel, sum3, sum3_modes

__all__ = ["LIM_SIZE", "REACH_MARGIN", "SHOULDER_BODY", "WORKSPACE_HALF_EXTENT_M", "WRIST_BODY", "WRIST_REACH_M",
           "ReachLimits", "clip_into_box", "pull_within_reach"]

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
#: Layout of `ReachLimits.packed`: box low, box high, shoulder, wrist − TCP, reach, how
#: numpy sums the wrist's distance here (`numba_ext.sum3_modes`).
LIM_LO, LIM_HI, LIM_SHOULDER, LIM_WRIST, LIM_REACH, LIM_SUM, LIM_SIZE = 0, 3, 6, 9, 12, 13, 14
#: Relative margin of `clip_into_box`'s reach test: within it the exact (numpy) test decides.
REACH_MARGIN = 1e-9


@kernel
def clip_into_box(lim: np.ndarray, reference: np.ndarray, target: np.ndarray) -> int:
    """The reference (3,) clipped into the box of ``lim`` (`ReachLimits.packed`) into
    ``target``: np.minimum(np.maximum(·, lo), hi), NaN kept. Returns 1 when the wrist may
    then be beyond its reach (within `REACH_MARGIN`): `pull_within_reach` decides on the
    target as written; 0 when it is surely within."""
    length2 = 0.0
    for i in range(3):
        x, lo, hi = reference[i], lim[LIM_LO + i], lim[LIM_HI + i]
        x = x if (x >= lo or x != x) else lo  # np.maximum, then np.minimum (NaN propagates)
        target[i] = x if (x <= hi or x != x) else hi
        arm = target[i] + lim[LIM_WRIST + i] - lim[LIM_SHOULDER + i]
        length2 += arm * arm
    reach = lim[LIM_REACH]
    return 1 if length2 >= reach * reach * (1.0 - REACH_MARGIN) else 0


@kernel
def pull_within_reach(lim: np.ndarray, target: np.ndarray) -> bool:
    """`ReachLimits.within_reach` on ``lim`` (`ReachLimits.packed`): the target (3,) pulled
    in, in place, so the wrist stays within reach of the shoulder: numpy's arithmetic
    element by element, its ``arm.dot(arm)`` as numpy's BLAS sums it here (`sum3`; the
    rig's tests check it against numpy). False, having done nothing, where that sum is
    not one `sum3` knows (SUM_NUMPY): numpy then."""
    mode = int(lim[LIM_SUM])
    if mode == SUM_NUMPY:
        return False
    a0 = target[0] + lim[LIM_WRIST] - lim[LIM_SHOULDER]
    a1 = target[1] + lim[LIM_WRIST + 1] - lim[LIM_SHOULDER + 1]
    a2 = target[2] + lim[LIM_WRIST + 2] - lim[LIM_SHOULDER + 2]
    length = math.sqrt(sum3(a0, a0, a1, a1, a2, a2, mode))
    reach = lim[LIM_REACH]
    if length > reach:
        scale = reach / length
        target[0] = lim[LIM_SHOULDER] + a0 * scale - lim[LIM_WRIST]
        target[1] = lim[LIM_SHOULDER + 1] + a1 * scale - lim[LIM_WRIST + 1]
        target[2] = lim[LIM_SHOULDER + 2] + a2 * scale - lim[LIM_WRIST + 2]
    return True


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
    #: All of it as one vector (layout ``LIM_*``), what `clip_into_box` reads.
    packed: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        packed = np.zeros(LIM_SIZE)
        packed[LIM_LO:LIM_LO + 3], packed[LIM_HI:LIM_HI + 3] = self.box_lo_m, self.box_hi_m
        packed[LIM_SHOULDER:LIM_SHOULDER + 3], packed[LIM_WRIST:LIM_WRIST + 3] = self.shoulder_m, self.wrist_from_tcp_m
        packed[LIM_REACH], packed[LIM_SUM] = self.reach_m, sum3_modes()[0]
        packed.flags.writeable = False
        object.__setattr__(self, "packed", packed)

    @classmethod
    def measure(cls, model: mujoco.MjModel, data: mujoco.MjData, tcp_m: np.ndarray, *, centre_m: np.ndarray,
                half_extent_m: np.ndarray, reach_m: float = WRIST_REACH_M) -> "ReachLimits":
        """The limits for the posture in ``data`` (TCP at ``tcp_m``) and a box around ``centre_m``."""
        centre, half = np.asarray(centre_m, dtype=float), np.asarray(half_extent_m, dtype=float)
        return cls(box_lo_m=centre - half, box_hi_m=centre + half,
                   shoulder_m=data.xpos[model.body(SHOULDER_BODY).id].copy(),
                   wrist_from_tcp_m=data.xpos[model.body(WRIST_BODY).id] - tcp_m, reach_m=float(reach_m))

    def apply(self, reference_m: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``reference_m`` (broadcast to 3, as numpy would) clipped into the box, then
        pulled within reach, written to ``out`` (3,)."""
        reference = np.broadcast_to(np.asarray(reference_m, dtype=float), (3,))
        if clip_into_box(self.packed, reference, out):
            self.within_reach(out)
        return out

    def within_reach(self, target: np.ndarray) -> None:
        """Pull a TCP target (3,) in (in place) so the wrist stays within `reach_m` of the
        shoulder (`pull_within_reach`, or numpy where it cannot give numpy's sum)."""
        if pull_within_reach(self.packed, target):
            return
        arm = target + self.wrist_from_tcp_m - self.shoulder_m
        length = math.sqrt(arm.dot(arm))  # np.linalg.norm's own formula, without its wrapper
        if length > self.reach_m:
            target[:] = self.shoulder_m + arm * (self.reach_m / length) - self.wrist_from_tcp_m

    def wrist_distance_m(self, target: np.ndarray) -> float:
        """Shoulder-to-wrist distance with the TCP at ``target`` (m)."""
        return float(np.linalg.norm(np.asarray(target) + self.wrist_from_tcp_m - self.shoulder_m))
