"""How the human's hand moves: rate-limited motion of the impedance target along
waypoints (transport to a pre-pose, slowing to the approach speed near the goal).

`Motion` is mixed into `HumanAgent`, which owns the state it reads and writes
(``target``, ``rpy``, ``waypoints``, ``phase``, ``t_phase``, ``c``, ``draw``); the
front face and bottom of the object come from `handover_sim.human.aim.AimGeometry`.
"""

from __future__ import annotations

import math

import numpy as np

from handover_sim.human.hand_model import PALM_FACE_OFFSET_M
from handover_sim.human.phase import PhaseName

# A waypoint is reached when the target is within this distance / angle.
REACHED_M = 1e-4
REACHED_RAD = 1e-3
# Lateral distance (m) in front of the object's face used to go around it.
AROUND_M = 0.08

Waypoint = tuple[np.ndarray, np.ndarray, float]


class Motion:
    """Target motion of the hand (world, m; wrist angles yaw, pitch, roll in rad)."""

    def waypoints_to(self, goal: np.ndarray, rpy: np.ndarray, speed: float) -> list[Waypoint]:
        """Path from the current target to ``goal``. A palm-forward goal is approached from
        the front at its height: the hand first backs off to the goal's distance if it is
        closer to the object, or comes to ``slowdown_distance_m`` in front of the goal if
        it is farther, then moves straight in. A change of wrist orientation happens out
        in front of the object (and, turning palm up, below its bottom)."""
        here = self.target
        points = []
        if rpy[1] != self.rpy[1]:
            out_x = self.front_x() + PALM_FACE_OFFSET_M + AROUND_M
            if here[0] < out_x:
                points.append((np.array([out_x, here[1], here[2]]), self.rpy.copy(), speed))
            low = min(goal[2], self.bottom_z() - 0.06) if rpy[1] > 0 else goal[2]
            points.append((np.array([out_x, goal[1], low]), rpy.copy(), speed))
        elif rpy[1] == 0.0:
            if here[0] < goal[0]:
                points.append((np.array([goal[0], here[1], here[2]]), rpy.copy(), speed))
            elif here[0] > goal[0] + self.c.slowdown_distance_m:
                points.append((goal + np.array([self.c.slowdown_distance_m, 0.0, 0.0]), rpy.copy(), speed))
        points.append((goal.copy(), rpy.copy(), speed))
        return points

    def go(self, waypoints, phase: PhaseName, t: float) -> None:
        """Follow ``waypoints`` (see `transport`) in ``phase`` from ``t``."""
        self.waypoints = list(waypoints)
        self.enter(phase, t)

    def move(self, goal: np.ndarray, rpy: np.ndarray, speed: float, dt: float) -> bool:
        """Rate-limited target motion toward (goal, rpy); True when there."""
        delta = goal - self.target
        dist = _norm(delta)
        step = speed * dt
        self.target = goal.copy() if dist <= step else self.target + delta * (step / dist)
        drpy = rpy - self.rpy
        ang = _max_abs(drpy)
        rstep = self.c.rotation_speed_rad_per_s * dt
        self.rpy = rpy.copy() if ang <= rstep else self.rpy + drpy * (rstep / ang)
        return _norm(goal - self.target) < REACHED_M and _max_abs(rpy - self.rpy) < REACHED_RAD

    def transport(self, dt: float) -> bool:
        """Follow the waypoints; the last one is approached slowing down to the
        approach speed over ``slowdown_distance_m``."""
        while self.waypoints:
            goal, rpy, speed = self.waypoints[0]
            if len(self.waypoints) == 1:
                slow = self.draw.approach_speed_m_per_s
                dist = _norm(goal - self.target)
                speed = max(slow, min(speed, slow + (speed - slow) * dist / max(self.c.slowdown_distance_m, 1e-6)))
            if not self.move(goal, rpy, speed, dt):
                return False
            self.waypoints.pop(0)
            dt = 0.0
        return True


def _norm(v: np.ndarray) -> float:
    """``np.linalg.norm`` of a 1-D float vector without its wrapper: numpy computes it as
    sqrt(v·v) (the same dot, the same correctly rounded root), so the value is identical."""
    return math.sqrt(v.dot(v))


def _max_abs(v: np.ndarray) -> float:
    """``max(|v|)`` of a 3-vector in plain floats (exact, as numpy's)."""
    a, b, c = v.tolist()
    return max(abs(a), abs(b), abs(c))
