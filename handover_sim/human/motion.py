"""How the human's hand moves: rate-limited motion of the impedance target along
waypoints (transport to a pre-pose, slowing to the approach speed near the goal).

`Motion` is mixed into `HumanAgent`: its methods read the agent's state (``hand``, a
`HandIntent`; ``motion``, a `MotionState`; ``constants``; ``draw``) and *return* the
next target, wrist angles and remaining path; they write nothing (a primitive puts
what they return into its `Command`, which the agent applies). The front face and
bottom of the object come from `handover_sim.human.aim.AimGeometry`.
"""

from __future__ import annotations

import math

import numpy as np

from handover_sim.human.hand_model import PALM_FACE_OFFSET_M
from handover_sim.human.state import Waypoint

# A waypoint is reached when the target is within this distance / angle.
REACHED_M = 1e-4
REACHED_RAD = 1e-3
# Lateral distance (m) in front of the object's face used to go around it.
AROUND_M = 0.08


class Motion:
    """Target motion of the hand (world, m; wrist angles yaw, pitch, roll in rad)."""

    def waypoints_to(self, goal: np.ndarray, rpy: np.ndarray, speed: float) -> list[Waypoint]:
        """Path from the current target to ``goal``. A palm-forward goal is approached from
        the front at its height: the hand first backs off to the goal's distance if it is
        closer to the object, or comes to ``slowdown_distance_m`` in front of the goal if
        it is farther, then moves straight in. A change of wrist orientation happens out
        in front of the object (and, turning palm up, below its bottom)."""
        here, here_rpy = self.hand.target, self.hand.rpy
        slowdown = self.constants.slowdown_distance_m
        points = []
        if rpy[1] != here_rpy[1]:
            out_x = self.front_x() + PALM_FACE_OFFSET_M + AROUND_M
            if here[0] < out_x:
                points.append((np.array([out_x, here[1], here[2]]), here_rpy.copy(), speed))
            low = min(goal[2], self.bottom_z() - 0.06) if rpy[1] > 0 else goal[2]
            points.append((np.array([out_x, goal[1], low]), rpy.copy(), speed))
        elif rpy[1] == 0.0:
            if here[0] < goal[0]:
                points.append((np.array([goal[0], here[1], here[2]]), rpy.copy(), speed))
            elif here[0] > goal[0] + slowdown:
                points.append((goal + np.array([slowdown, 0.0, 0.0]), rpy.copy(), speed))
        points.append((goal.copy(), rpy.copy(), speed))
        return points

    def moved(self, goal: np.ndarray, rpy: np.ndarray, speed: float, dt: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """(target, wrist angles, there): the hand's target after a rate-limited move of
        ``dt`` toward (goal, rpy) from where it is; ``there`` when it arrived."""
        return move(self.hand.target, self.hand.rpy, goal, rpy, speed, dt, self.constants.rotation_speed_rad_per_s)

    def along_path(self, dt: float) -> tuple[np.ndarray, np.ndarray, tuple[Waypoint, ...], bool]:
        """(target, wrist angles, remaining waypoints, done) after following the path for
        ``dt``; the last waypoint is approached slowing down to the approach speed over
        ``slowdown_distance_m``."""
        target, rpy, path = self.hand.target, self.hand.rpy, self.motion.waypoints
        c = self.constants
        rotation = c.rotation_speed_rad_per_s
        i, n = 0, len(path)
        while i < n:
            goal, goal_rpy, speed = path[i]
            if i == n - 1:
                slow = self.draw.approach_speed_m_per_s
                dist = _norm(goal - target)
                speed = max(slow, min(speed, slow + (speed - slow) * dist / max(c.slowdown_distance_m, 1e-6)))
            target, rpy, there = move(target, rpy, goal, goal_rpy, speed, dt, rotation)
            if not there:
                return target, rpy, (path[i:] if i else path), False
            i += 1
            dt = 0.0
        return target, rpy, (), True


def move(target: np.ndarray, rpy: np.ndarray, goal: np.ndarray, goal_rpy: np.ndarray, speed: float, dt: float,
         rotation_speed: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """Rate-limited motion of (target, rpy) toward (goal, goal_rpy) for ``dt``: the new
    (target, rpy) (new arrays) and whether they arrived."""
    delta = goal - target
    dist = _norm(delta)
    step = speed * dt
    target = goal.copy() if dist <= step else target + delta * (step / dist)
    drpy = goal_rpy - rpy
    ang = _max_abs(drpy)
    rstep = rotation_speed * dt
    rpy = goal_rpy.copy() if ang <= rstep else rpy + drpy * (rstep / ang)
    return target, rpy, _norm(goal - target) < REACHED_M and _max_abs(goal_rpy - rpy) < REACHED_RAD


def _norm(v: np.ndarray) -> float:
    """``np.linalg.norm`` of a 1-D float vector without its wrapper: numpy computes it as
    sqrt(v·v) (the same dot, the same correctly rounded root), so the value is identical."""
    return math.sqrt(v.dot(v))


def _max_abs(v: np.ndarray) -> float:
    """``max(|v|)`` of a 3-vector in plain floats (exact, as numpy's)."""
    a, b, c = v.tolist()
    return max(abs(a), abs(b), abs(c))
