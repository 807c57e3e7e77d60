"""Where the human aims: the geometry of the object as the person believes it to be.

The agent keeps an aim pose (``aim.pos``, ``aim.xmat`` of its `AimState`: the announced
object pose plus the person's aim error, replaced by the felt pose once touched) and
plans every pre-pose from it and the object facts it was told
(`handover_sim.human.plan.ObjectFacts`). `AimGeometry` holds those computations (read
only); it is mixed into `HumanAgent`, which owns the state it reads (``aim``, ``obj``,
``constants``, ``draw``: the palm tilt and edge offset of a touch from below are drawn
once per trial).
"""

from __future__ import annotations

import math

import numpy as np

from handover_sim.human.hand_model import PALM_FACE_OFFSET_M, PALM_HALF_HEIGHT_M, grasp_kind, stack_half_height_m, top_clearance_m
from handover_sim.human.hand import HumanSense
#: Wrist angles of the palm facing the object's front face (−x).
PALM_FORWARD = np.zeros(3)
#: Direction of a press into the object's front face.
INTO_FACE = np.array([-1.0, 0.0, 0.0])
#: Direction of a press up under the object.
UP = np.array([0.0, 0.0, 1.0])


class AimGeometry:
    """Pre-poses and grasp points from the aim pose (world frame, m / rad)."""

    def grasp_point(self) -> np.ndarray:
        cx, cy, _ = self.obj.region_centre_m
        return self.aim.pos + self.aim.xmat @ np.array([cx, cy, self.draw.grasp_height_m])

    def region_centre(self) -> np.ndarray:
        return self.aim.pos + self.aim.xmat @ np.asarray(self.obj.region_centre_m)

    def half_extents(self) -> np.ndarray:
        """Half extents of the receiver's region along the world axes (m)."""
        return np.abs(self.aim.xmat) @ np.asarray(self.obj.region_half_m)

    def front_x(self) -> float:
        """World x of the region's face toward the person (+x)."""
        return float(self.region_centre()[0] + self.half_extents()[0])

    def bottom_z(self) -> float:
        return float(self.aim.pos[2])

    def front_prepose(self) -> np.ndarray:
        g = self.grasp_point()
        return np.array([self.front_x() + PALM_FACE_OFFSET_M + self.constants.pregrasp_clearance_m, g[1], g[2]])

    def approach_goal(self) -> np.ndarray:
        """Where the palm would touch the expected face, plus the groping depth."""
        g = self.grasp_point()
        return np.array([self.front_x() - PALM_FACE_OFFSET_M - self.constants.search_depth_m, g[1], g[2]])

    def palm_up(self) -> np.ndarray:
        """Wrist angles of the touch from below: palm up, tilted toward the person."""
        return np.array([0.0, math.pi / 2 + self.draw.palm_tilt_rad, 0.0])

    def below_prepose(self) -> np.ndarray:
        """Grasp-centre target that puts the palm's raised edge (toward −x, the robot)
        at the contact point: ``contact_offset_m`` behind the object's axis, clearance
        below its bottom, so the palm slopes down toward the person under the object and
        a released object tips off it away from the robot. With pitch θ = π/2 + tilt the
        palm normal is (sin t, 0, cos t), the hand's z axis (cos t, 0, −sin t) and its x
        axis (−sin t, 0, −cos t); the raised edge is the palm's −z edge."""
        centre = self.region_centre()
        t = self.draw.palm_tilt_rad
        # The edge stays under the bottom: at most 80 % of the region's half depth out.
        offset = min(self.draw.contact_offset_m, 0.8 * self.half_extents()[0])
        edge = np.array([centre[0] - offset, centre[1], self.bottom_z() - self.constants.below_clearance_m])
        face = edge + PALM_HALF_HEIGHT_M * np.array([math.cos(t), 0.0, -math.sin(t)])
        return face + PALM_FACE_OFFSET_M * np.array([math.sin(t), 0.0, math.cos(t)])

    def adjusted_grasp(self, sense: HumanSense) -> np.ndarray:
        """Where the hand grasps after touching the object's face: where it touched,
        centred on the object sideways and moved into the receiver's height band only
        if it touched outside it (world, m). Computed once from the felt pose."""
        local = sense.object_xmat.T @ (sense.grasp_pos_m - sense.object_pos_m)
        lo, hi = self.band()
        dz = float(np.clip(local[2], lo, hi) - local[2]) if lo < hi else float(hi - local[2])
        centre_y = float((sense.object_pos_m + sense.object_xmat @ np.asarray(self.obj.region_centre_m))[1])
        goal = sense.grasp_pos_m.copy()
        goal[1], goal[2] = centre_y, goal[2] + dz
        return goal

    def band(self) -> tuple[float, float]:
        """Heights of the grasp centre (object frame) that keep the pads in the band."""
        return grasp_band(self.obj)


def grasp_band(obj) -> tuple[float, float]:
    """Heights of the grasp centre (object frame) that keep the pads in the object's
    receiver band ``obj.human_z_m``: the centre at least a quarter of the closing pads'
    height above the band's bottom, their top inside the band (the pads of the band's
    grasp, `hand_model.grasp_kind`). Where the two cross (a band shorter than 1.5 half
    heights) the top wins: the pads stay clear of the robot's fingers above."""
    lo, hi = obj.human_z_m
    kind = grasp_kind(lo, hi)
    half = stack_half_height_m(kind)
    return lo + 0.5 * half, hi - half - top_clearance_m(kind)
