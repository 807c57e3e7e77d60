"""The synthetic human receiver's behaviour: a stochastic state machine (DESIGN.md §5).

``HumanAgent.step`` maps what the human feels (``HumanSense``: its own contacts with the
object, its hand pose and, while touching, the object pose) to a ``HandCommand``: the
arm's impedance target and the pad forces. It never applies a force itself: every force
the robot feels comes from MuJoCo contacts of the hand driven toward that target.

A trial is a sequence of primitives drawn at ``reset`` from the participant's profile:
``reach`` toward the announced object location with an aim error (the pads pre-shaped
to the object's width when a grasp comes next), then 0–3
explorations (``touch_from_below`` / ``lateral_push``, chosen with the person's
probabilities), then ``firm_grasp``; in the grasp the person alternates ``hold`` and,
with probability ``p_pull`` after each still period, ``upward_pull``. Past the
person's patience the agent switches to ``give_up`` and reports ``intervention``.
With ``behaviour=NAME`` the trial uses only that primitive (for ``upward_pull``: grasp,
then a sustained pull).

Every number a trial uses is drawn from the person's ranges with the ``rng`` given at
construction, at ``reset`` (trial-level values) or when a primitive starts (its
duration), so the same seed and the same sensed history give the same trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from handover_sim.errors import ConfigError
from handover_sim.human.behaviours import OVERRIDES, BehaviourLibrary
from handover_sim.human.hand import (
    FINGER_DAMPING_N_S_PER_M,
    PALM_FACE_OFFSET_M,
    PALM_HALF_HEIGHT_M,
    PAD_TRAVEL_M,
    HandCommand,
    HumanSense,
)
from handover_sim.human.population import ParticipantProfile

GRAVITY_M_PER_S2 = 9.81


@dataclass(frozen=True, kw_only=True)
class ObjectFacts:
    """What the human knows about the object it was told about (object frame: origin
    at the lowest point, z up)."""

    name: str
    mass_kg: float
    #: Sliding µ of the object's surface (objects carry contact priority, so it counts).
    friction: float
    #: Centre and half extents of the receiver's region (box around the human grasp
    #: parts within the human band), m.
    region_centre_m: tuple[float, float, float]
    region_half_m: tuple[float, float, float]
    #: The receiver's height band [lo, hi] (m).
    human_z_m: tuple[float, float]
    #: Half of the object's bounding box (object frame, m): what the open hand must clear.
    half_size_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def from_spec(cls, spec: Any) -> "ObjectFacts":
        """From a catalogue ``ObjectSpec`` (``handover_sim.objects``)."""
        from handover_sim.objects.geometry import human_grasp_box

        centre, half = human_grasp_box(spec)
        return cls(
            name=spec.name,
            mass_kg=float(spec.mass_kg),
            friction=float(spec.friction),
            region_centre_m=tuple(float(v) for v in centre),
            region_half_m=tuple(float(v) for v in half),
            human_z_m=(float(spec.human_grasp.z_min_m), float(spec.human_grasp.z_max_m)),
            half_size_m=tuple(0.5 * float(v) for v in spec.size_m),
        )


@dataclass(frozen=True, kw_only=True)
class TrialDraw:
    """Trial-level values drawn at ``reset`` (stored for the result row)."""

    aim_error_m: tuple[float, float, float]
    grasp_height_m: float
    weight_estimate_n: float
    reach_speed_m_per_s: float
    approach_speed_m_per_s: float
    grip_load_ratio: float
    grip_speed_m_per_s: float
    squeeze_time_s: float
    grasp_dwell_s: float
    aperture_margin_m: float
    reaction_s: float
    hold_damping_ratio: float
    pull_load_ratio: float
    pull_lift_m: float
    pull_min_force_n: float
    patience_s: float
    palm_tilt_rad: float
    contact_offset_m: float
    plan: tuple[str, ...]


# Finger pads extend ±0.0195 m in z around the grasp centre (assets/human_hand.xml).
_PAD_HALF_HEIGHT_M = 0.0195
# A waypoint is reached when the target is within this distance / angle.
_REACHED_M = 1e-4
_REACHED_RAD = 1e-3
# Lateral distance (m) in front of the object's face used to go around it.
_AROUND_M = 0.08
_PALM_FORWARD = np.zeros(3)


class HumanAgent:
    """One participant receiving one object, as a state machine over primitives."""

    def __init__(
        self,
        profile: ParticipantProfile,
        library: BehaviourLibrary,
        obj: Any,
        rng: np.random.Generator,
        *,
        behaviour: str | None = None,
    ) -> None:
        if behaviour is not None and behaviour not in OVERRIDES:
            raise ConfigError(f"unknown behaviour override {behaviour!r}; valid: {list(OVERRIDES)}", field="behaviour")
        self.profile, self.library, self.rng = profile, library, rng
        self.obj = obj if isinstance(obj, ObjectFacts) else ObjectFacts.from_spec(obj)
        self.override = behaviour
        self.k = profile.arm.stiffness_n_per_m
        self.c = library.agent
        self.sequence: list[str] = []
        self.events: list[tuple[float, str]] = []
        self.intervention = False
        self.draw: TrialDraw | None = None

    # ------------------------------------------------------------------------ reset

    def reset(
        self,
        *,
        t_s: float,
        hand_pos_m: np.ndarray,
        object_pos_m: np.ndarray,
        object_xmat: np.ndarray | None = None,
    ) -> None:
        """Start a trial at ``t_s`` with the hand's grasp centre at ``hand_pos_m``.

        ``object_pos_m``/``object_xmat`` are the announced object pose (what the person
        was told, world); the person aims at it with their own error until touch tells
        them where the object really is.
        """
        p, rng = self.profile, self.rng
        sigma = p.reach.error_sigma_m.draw(rng)
        error = rng.normal(0.0, 1.0, 3) * sigma
        z_lo, z_hi = self._band()
        grasp_z = z_hi if z_lo >= z_hi else z_lo + (z_hi - z_lo) * rng.random()
        weight = self.obj.mass_kg * GRAVITY_M_PER_S2 * (
            1.0 + self.c.weight_estimate_error * (2.0 * rng.random() - 1.0)
        )
        values = dict(
            reach_speed_m_per_s=p.reach.speed_m_per_s.draw(rng),
            approach_speed_m_per_s=p.reach.approach_speed_m_per_s.draw(rng),
            grip_load_ratio=p.firm_grasp.grip_load_ratio.draw(rng),
            grip_speed_m_per_s=p.firm_grasp.grip_speed_m_per_s.draw(rng),
            squeeze_time_s=p.firm_grasp.squeeze_time_s.draw(rng),
            grasp_dwell_s=p.firm_grasp.dwell_s.draw(rng),
            aperture_margin_m=p.firm_grasp.aperture_margin_m.draw(rng),
            reaction_s=p.firm_grasp.reaction_s.draw(rng),
            hold_damping_ratio=p.firm_grasp.hold_damping_ratio.draw(rng),
            pull_load_ratio=p.upward_pull.load_ratio.draw(rng),
            pull_lift_m=p.upward_pull.lift_m.draw(rng),
            pull_min_force_n=p.upward_pull.min_force_n.draw(rng),
            patience_s=p.give_up.patience_s.draw(rng),
        )
        tfb = p.touch_from_below
        values.update(palm_tilt_rad=tfb.palm_tilt_rad.draw(rng), contact_offset_m=tfb.contact_offset_m.draw(rng))
        plan = ["reach"] + self._draw_plan()
        self.draw = TrialDraw(
            aim_error_m=tuple(float(e) for e in error),
            grasp_height_m=float(grasp_z),
            weight_estimate_n=float(weight),
            plan=tuple(plan),
            **values,
        )
        self.tilt_rad = self.draw.palm_tilt_rad
        self.offset_m = self.draw.contact_offset_m
        self.t0 = self.t_prev = float(t_s)
        self.target = np.asarray(hand_pos_m, float).copy()
        self.rpy = np.zeros(3)
        self.pads = np.full(3, -self.c.open_force_n)
        self.grip_n = 0.0
        self.gripping = False
        self.wide_open = False
        self.aim_pos = np.asarray(object_pos_m, float) + error
        self.aim_xmat = np.eye(3) if object_xmat is None else np.asarray(object_xmat, float).reshape(3, 3).copy()
        self.felt_pos: np.ndarray | None = None
        self.felt_xmat: np.ndarray | None = None
        self._last_palm = self._last_pads = self._last_other = -math.inf
        self._truth_pos, self._truth_xmat = self.aim_pos.copy(), self.aim_xmat.copy()
        self.plan = plan[1:]
        self.sequence, self.events = [], []
        self.intervention = False
        self.name = ""
        self._start("reach", t_s, first=plan[1])

    def _draw_plan(self) -> list[str]:
        if self.override == "firm_grasp":
            return ["firm_grasp"]
        if self.override == "upward_pull":
            return ["firm_grasp", "upward_pull"]
        if self.override in ("touch_from_below", "lateral_push"):
            return [self.override]
        tend = self.profile.tendencies
        explorations: list[str] = []
        u = self.rng.random()
        if u < tend.p_touch_from_below:
            explorations.append("touch_from_below")
        elif u < tend.p_touch_from_below + tend.p_lateral_push:
            explorations.append("lateral_push")
        share = tend.p_touch_from_below + tend.p_lateral_push
        while explorations and len(explorations) < 3 and self.rng.random() < tend.p_explore_again and share > 0:
            v = self.rng.random() * share
            explorations.append("touch_from_below" if v < tend.p_touch_from_below else "lateral_push")
        return explorations + ["firm_grasp"]

    # ------------------------------------------------------------------ geometry

    def _grasp_point(self) -> np.ndarray:
        cx, cy, _ = self.obj.region_centre_m
        return self.aim_pos + self.aim_xmat @ np.array([cx, cy, self.draw.grasp_height_m])

    def _region_centre(self) -> np.ndarray:
        return self.aim_pos + self.aim_xmat @ np.asarray(self.obj.region_centre_m)

    def _half_extents(self) -> np.ndarray:
        """Half extents of the receiver's region along the world axes (m)."""
        return np.abs(self.aim_xmat) @ np.asarray(self.obj.region_half_m)

    def _front_x(self) -> float:
        """World x of the region's face toward the person (+x)."""
        return float(self._region_centre()[0] + self._half_extents()[0])

    def _bottom_z(self) -> float:
        return float(self.aim_pos[2])

    def _front_prepose(self) -> np.ndarray:
        g = self._grasp_point()
        return np.array([self._front_x() + PALM_FACE_OFFSET_M + self.c.pregrasp_clearance_m, g[1], g[2]])

    def _palm_up(self) -> np.ndarray:
        """Wrist angles of the touch from below: palm up, tilted toward the person."""
        return np.array([0.0, math.pi / 2 + self.tilt_rad, 0.0])

    def _below_prepose(self) -> np.ndarray:
        """Grasp-centre target that puts the palm's raised edge (toward −x, the robot)
        at the contact point: ``contact_offset_m`` behind the object's axis, clearance
        below its bottom, so the palm slopes down toward the person under the object and
        a released object tips off it away from the robot. With pitch θ = π/2 + tilt the
        palm normal is (sin t, 0, cos t), the hand's z axis (cos t, 0, −sin t) and its x
        axis (−sin t, 0, −cos t); the raised edge is the palm's −z edge."""
        centre = self._region_centre()
        t = self.tilt_rad
        # The edge stays under the bottom: at most 80 % of the region's half depth out.
        offset = min(self.offset_m, 0.8 * self._half_extents()[0])
        edge = np.array([centre[0] - offset, centre[1], self._bottom_z() - self.c.below_clearance_m])
        face = edge + PALM_HALF_HEIGHT_M * np.array([math.cos(t), 0.0, -math.sin(t)])
        return face + PALM_FACE_OFFSET_M * np.array([math.sin(t), 0.0, math.cos(t)])

    def _waypoints_to(self, goal: np.ndarray, rpy: np.ndarray, speed: float) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """Path from the current target to ``goal``. A palm-forward goal is approached from
        the front at its height: the hand first backs off to the goal's distance if it is
        closer to the object, or comes to ``slowdown_distance_m`` in front of the goal if
        it is farther, then moves straight in. A change of wrist orientation happens out
        in front of the object (and, turning palm up, below its bottom)."""
        here = self.target
        points = []
        if rpy[1] != self.rpy[1]:
            out_x = self._front_x() + PALM_FACE_OFFSET_M + _AROUND_M
            if here[0] < out_x:
                points.append((np.array([out_x, here[1], here[2]]), self.rpy.copy(), speed))
            low = min(goal[2], self._bottom_z() - 0.06) if rpy[1] > 0 else goal[2]
            points.append((np.array([out_x, goal[1], low]), rpy.copy(), speed))
        elif rpy[1] == 0.0:
            if here[0] < goal[0]:
                points.append((np.array([goal[0], here[1], here[2]]), rpy.copy(), speed))
            elif here[0] > goal[0] + self.c.slowdown_distance_m:
                points.append((goal + np.array([self.c.slowdown_distance_m, 0.0, 0.0]), rpy.copy(), speed))
        points.append((goal.copy(), rpy.copy(), speed))
        return points

    def _goal_for(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Pre-pose (grasp-centre target, wrist angles) of a primitive."""
        if name == "touch_from_below":
            return self._below_prepose(), self._palm_up()
        return self._front_prepose(), _PALM_FORWARD.copy()

    def _adjusted_grasp(self, sense: HumanSense) -> np.ndarray:
        """Where the hand grasps after touching the object's face: where it touched,
        centred on the object sideways and moved into the receiver's height band only
        if it touched outside it (world, m). Computed once from the felt pose."""
        local = sense.object_xmat.T @ (sense.grasp_pos_m - sense.object_pos_m)
        lo, hi = self._band()
        dz = float(np.clip(local[2], lo, hi) - local[2]) if lo < hi else float(hi - local[2])
        centre_y = float((sense.object_pos_m + sense.object_xmat @ np.asarray(self.obj.region_centre_m))[1])
        goal = sense.grasp_pos_m.copy()
        goal[1], goal[2] = centre_y, goal[2] + dz
        return goal

    def _band(self) -> tuple[float, float]:
        """Heights of the grasp centre (object frame) that keep the pads in the band."""
        lo, hi = self.obj.human_z_m
        return lo + 0.5 * _PAD_HALF_HEIGHT_M, hi - _PAD_HALF_HEIGHT_M

    # ------------------------------------------------------------------ sequencing

    def _start(self, name: str, t: float, *, first: str | None = None, moving: bool = True) -> None:
        """Begin primitive ``name``: draw its values; with ``moving`` also start the
        transport to its pre-pose (a primitive begun by a touch sets its phase itself)."""
        self.name, self.phase, self.t_phase = name, "", t
        self.grope_shift = np.zeros(3)
        self.back_off = False
        if not self.sequence or self.sequence[-1] != name:
            self.sequence.append(name)
            self.events.append((float(t), name))
        if name != "reach" and self.felt_pos is not None:
            # A new primitive aims at where the object was last felt.
            self.aim_pos, self.aim_xmat = self.felt_pos.copy(), self.felt_xmat.copy()
        d = self.draw
        if name in ("firm_grasp", "lateral_push", "touch_from_below"):
            self.pads[:] = -self.c.open_force_n
        if name == "lateral_push":
            self.duration = math.inf if self.override else self.profile.lateral_push.duration_s.draw(self.rng)
            self.push_n = self.profile.lateral_push.force_n.draw(self.rng)
        elif name == "touch_from_below":
            self.duration = math.inf if self.override else self.profile.touch_from_below.duration_s.draw(self.rng)
            self.preload_n = self.profile.touch_from_below.preload_n.draw(self.rng)
        elif name == "upward_pull":
            pull = self.profile.upward_pull
            self.rise_s = pull.rise_time_s.draw(self.rng)
            self.duration = math.inf if self.override else pull.hold_s.draw(self.rng)
            self.pull_base = self.target.copy()
            self.pull_n = max(d.pull_load_ratio * d.weight_estimate_n, d.pull_min_force_n)
            # First guess of the lift for the pull force; the regulation corrects it.
            self.lift0 = max(d.pull_lift_m, self.pull_n / self.k)
            self.lift_correction = 0.0
            self.phase = "rise"
        elif name == "hold":
            self.duration = math.inf if self.override == "firm_grasp" else self.profile.hold.dwell_s.draw(self.rng)
            self.phase = "still"
        elif name == "give_up":
            self.phase = "still"
        if moving and name in ("reach", "firm_grasp", "lateral_push", "touch_from_below"):
            goal, rpy = self._goal_for(first if name == "reach" else name)
            self._go(self._waypoints_to(goal, rpy, d.reach_speed_m_per_s), "transport", t)

    def _go(self, waypoints, phase: str, t: float) -> None:
        self.waypoints = list(waypoints)
        self.phase, self.t_phase = phase, t

    def _next(self, t: float) -> None:
        """The primitive after the current one finished."""
        if self.plan:
            self._start(self.plan.pop(0), t)
            return
        if self.name in ("firm_grasp", "hold") and self.override != "firm_grasp":
            pull = self.rng.random() < self.profile.tendencies.p_pull
            self._start("upward_pull" if pull else "hold", t)
        else:
            self._start("hold", t)

    # ------------------------------------------------------------------------ step

    def step(self, t_s: float, sense: HumanSense) -> HandCommand:
        """Advance to ``t_s`` given what the hand feels; returns the new command."""
        t = float(t_s)
        dt = max(0.0, t - self.t_prev)
        self.t_prev = t
        thr = self.c.contact_threshold_n
        palm, pads = sense.palm_n > thr, sense.thumb_n + sense.finger_n > thr
        if not self.intervention and t - self.t0 >= self.draw.patience_s:
            self.intervention = True
            self._start("give_up", t)
        self._truth_pos, self._truth_xmat = sense.object_pos_m, sense.object_xmat
        if palm or pads:
            self.felt_pos, self.felt_xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
        other = sense.touching_other
        # A touch is new when that part has felt nothing for the debounce time (a
        # sliding or resting contact flickers below the threshold between steps).
        quiet = self.c.touch_debounce_s
        new_touch = (palm and t - self._last_palm > quiet) or (pads and t - self._last_pads > quiet)
        bumped = other and t - self._last_other > quiet and not (palm or pads)
        self._last_palm = t if palm else self._last_palm
        self._last_pads = t if pads else self._last_pads
        self._last_other = t if other else self._last_other
        if new_touch and self.phase in ("transport", "approach", "rise") and not self.gripping:
            self._touched(t, sense)
        elif bumped and self.phase in ("transport", "approach") and not self.gripping:
            self._bumped_robot(t, sense)
        self._update_grip(sense, dt)
        getattr(self, f"_step_{self.name}")(t, dt, sense)
        if self._preshaping():
            # Pads that bumped into the robot's fingers open fully for the rest of the trial.
            self.wide_open = self.wide_open or sense.touching_other
            self.pads[:] = -self.c.open_force_n if self.wide_open else self._preshape_forces(sense)
        damping = self.draw.hold_damping_ratio / self.profile.arm.damping_ratio if self.gripping else 1.0
        return HandCommand(target_pos_m=self.target.copy(), target_rpy_rad=self.rpy.copy(),
                           pad_force_n=self.pads.copy(), damping_scale=damping)

    def _preshaping(self) -> bool:
        """The hand is on its way to a firm grasp (or touched and not yet closing)."""
        upcoming = self.name == "reach" and self.plan and self.plan[0] == "firm_grasp"
        return (upcoming or self.name == "firm_grasp") and not self.gripping and self.phase in (
            "transport", "approach", "paused", "react", "centre")

    def _preshape_forces(self, sense: HumanSense) -> np.ndarray:
        """Pad forces that hold each pad ``aperture_margin_m`` outside the object's side
        along the hand's y axis with a bounded position loop. The side is the wider of
        the receiver's region and the whole object: the 7 cm pads reach past a handle to
        the body behind it."""
        c = self.c
        whole = float((np.abs(self.aim_xmat) @ np.asarray(self.obj.half_size_m))[1])
        half_width = max(float(self._half_extents()[1]), whole)
        wanted = float(np.clip(PAD_TRAVEL_M - half_width - self.draw.aperture_margin_m, 0.0, PAD_TRAVEL_M))
        error = wanted - np.asarray(sense.pad_closure_m, float)
        return np.clip(c.preshape_gain_n_per_m * error, -c.preshape_force_n, c.preshape_force_n)

    def _touched(self, t: float, sense: HumanSense) -> None:
        """A touch while moving toward the object (the object moves too: the robot
        brings it). The person stops where the hand is; if the palm touched the side it
        meant to touch, the intended primitive continues from there, otherwise the hand
        pauses and then re-aims at the object where it is felt."""
        self.aim_pos, self.aim_xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
        if self.name == "reach":
            # The reach ends at the touch: the intended primitive starts from here.
            self._start(self.plan.pop(0), t, moving=False)
        thr = self.c.contact_threshold_n
        if sense.touching_other and self.name in ("firm_grasp", "lateral_push"):
            # The hand met the robot's fingers together with the object (a thin object
            # held just above where the person takes it): they move off the gripper,
            # lower, before touching again.
            self._bumped_robot(t, sense)
            return
        palm_forward = abs(self.rpy[1]) < _REACHED_RAD and sense.hand_xmat[0, 0] > 0.9
        palm_up = self.rpy[1] > 0.0
        from_above = sense.force_on_hand_n[2] < -0.5 * float(np.linalg.norm(sense.force_on_hand_n))
        if sense.palm_n > thr and palm_forward and self.name in ("firm_grasp", "lateral_push"):
            self._palm_on_face(t, sense)
        elif sense.palm_n > thr and palm_up and from_above and self.name == "touch_from_below":
            self._press(t, sense, np.array([0.0, 0.0, 1.0]), self.preload_n, "press")
        elif sense.palm_n > thr and palm_up and self.name == "firm_grasp" and self.phase == "transport":
            # Leaving a touch from below to grasp: the object the robot lowers onto the
            # upturned palm is where the person just felt it, so the hand goes on around.
            return
        else:
            # A finger or the thumb bumped into the object: it lies on that pad's side,
            # so the next try aims a groping step that way (the hand's y axis). After
            # the pause the hand first draws back by the pre-grasp clearance, so the
            # pads clear the face before it moves sideways to the new pre-pose.
            if sense.thumb_n + sense.finger_n > thr:
                side = 1.0 if sense.finger_n > sense.thumb_n else -1.0
                self.grope_shift = self.grope_shift + side * self.c.grope_step_m * sense.hand_xmat[:, 1]
                self.aim_pos = self.aim_pos + self.grope_shift
            self.target = sense.grasp_pos_m.copy()
            self.back_off = True
            self.phase, self.t_phase = "paused", t

    def _bumped_robot(self, t: float, sense: HumanSense) -> None:
        """The hand ran into the robot (a hard thing that is not the object): it draws
        back by the pre-grasp clearance at once, and after the pause re-aims a groping
        step lower (the gripper holds the object from above)."""
        if self.name == "reach":
            self._start(self.plan.pop(0), t, moving=False)
        self.aim_pos = self.aim_pos - np.array([0.0, 0.0, self.c.grope_step_m])
        self.target = sense.grasp_pos_m + np.array([self.c.pregrasp_clearance_m, 0.0, 0.0])
        self.phase, self.t_phase = "paused", t

    def _palm_on_face(self, t: float, sense: HumanSense) -> None:
        """The palm touched the object's face: light touch, then grasp where touched
        (firm grasp), or press with the push force (lateral push)."""
        self.aim_pos, self.aim_xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
        into = np.array([-1.0, 0.0, 0.0])
        if self.name == "firm_grasp":
            self.goal = self._adjusted_grasp(sense)
            self._press(t, sense, into, self.c.palm_touch_force_n, "react")
        else:
            self._press(t, sense, into, self.push_n, "press")

    def _slide_to_goal(self, dt: float) -> bool:
        """Move the press base over the face (not into it) toward the grasp goal at the
        approach speed; True once there."""
        delta = self.goal - self.press_base
        delta[0] = 0.0
        dist, step = float(np.linalg.norm(delta)), self.draw.approach_speed_m_per_s * dt
        self.press_base = self.press_base + (delta if dist <= step else delta * (step / dist))
        return dist <= step

    def _begin_close(self, t: float) -> None:
        self.close_n = self.draw.grip_speed_m_per_s * FINGER_DAMPING_N_S_PER_M
        # Equal free closing speed of all pads: v = F / damping.
        self.pads[:] = self.close_n
        self.phase, self.t_phase = "close", t

    def _press(self, t: float, sense: HumanSense, direction: np.ndarray, force_n: float, phase: str) -> None:
        """Press along ``direction`` from where the hand touched with ``force_n``."""
        self.press_base = sense.grasp_pos_m.copy()
        self.press_dir, self.press_n, self.press_correction = direction, float(force_n), 0.0
        self.target = self.press_base + direction * (self.press_n / self.k)
        self.phase, self.t_phase = phase, t

    def _regulate_press(self, felt_n: float, dt: float) -> None:
        """Target of a press: the force's spring offset plus a slow, bounded correction
        toward the intended force while the part touches (held when contact is lost)."""
        c = self.c
        if felt_n > c.contact_threshold_n:
            # Along a horizontal press (palm on a face, lateral push) the person yields
            # quickly to an object the robot brings on; a vertical press is corrected
            # slowly, so the robot's vertical probes meet the arm's impedance.
            tau = c.force_regulation_time_s if abs(self.press_dir[2]) > 0.5 else c.face_regulation_time_s
            self.press_correction += (self.press_n - felt_n) / self.k * dt / max(tau, 1e-6)
            self.press_correction = float(np.clip(self.press_correction, -c.force_regulation_range_m,
                                                  c.force_regulation_range_m))
        self.target = self.press_base + self.press_dir * (self.press_n / self.k + self.press_correction)

    def _move(self, goal: np.ndarray, rpy: np.ndarray, speed: float, dt: float) -> bool:
        """Rate-limited target motion toward (goal, rpy); True when there."""
        delta = goal - self.target
        dist = float(np.linalg.norm(delta))
        step = speed * dt
        self.target = goal.copy() if dist <= step else self.target + delta * (step / dist)
        drpy = rpy - self.rpy
        ang = float(np.max(np.abs(drpy)))
        rstep = self.c.rotation_speed_rad_per_s * dt
        self.rpy = rpy.copy() if ang <= rstep else self.rpy + drpy * (rstep / ang)
        return float(np.linalg.norm(goal - self.target)) < _REACHED_M and float(np.max(np.abs(rpy - self.rpy))) < _REACHED_RAD

    def _transport(self, dt: float) -> bool:
        """Follow the waypoints; the last one is approached slowing down to the
        approach speed over ``slowdown_distance_m``."""
        while self.waypoints:
            goal, rpy, speed = self.waypoints[0]
            if len(self.waypoints) == 1:
                slow = self.draw.approach_speed_m_per_s
                dist = float(np.linalg.norm(goal - self.target))
                speed = max(slow, min(speed, slow + (speed - slow) * dist / max(self.c.slowdown_distance_m, 1e-6)))
            if not self._move(goal, rpy, speed, dt):
                return False
            self.waypoints.pop(0)
            dt = 0.0
        return True

    def _update_grip(self, sense: HumanSense, dt: float) -> None:
        """Grip follows the felt load with the person's margin (grip-load coupling)."""
        if not self.gripping:
            return
        d, c = self.draw, self.c
        load = max(d.weight_estimate_n, abs(float(sense.force_on_hand_n[2])))
        wanted = min(max(d.grip_load_ratio * load / (2.0 * self.obj.friction), c.grip_min_n), c.grip_max_n)
        if self.phase == "squeeze":
            ramp = min(1.0, (sense.t_s - self.t_phase) / max(d.squeeze_time_s, 1e-6))
            wanted = self.close_n + (wanted - self.close_n) * ramp
        alpha = min(1.0, dt / max(c.grip_time_constant_s, 1e-6))
        self.grip_n += (wanted - self.grip_n) * alpha
        self.pads[:] = self._pad_forces(self.grip_n, sense)

    def _pad_forces(self, grip_n: float, sense: HumanSense) -> np.ndarray:
        """Thumb pushes ``grip_n``; the finger pads that touch share it (a finger that
        misses the object keeps closing gently), so the sides balance."""
        thr = self.c.contact_threshold_n
        index, middle = sense.index_n > thr, sense.middle_n > thr
        if index == middle:
            return np.array([grip_n, 0.5 * grip_n, 0.5 * grip_n])
        light = min(self.close_n, 0.5 * grip_n)
        return np.array([grip_n, grip_n if index else light, grip_n if middle else light])

    # ----------------------------------------------------------------- primitives

    def _paused(self, t: float) -> bool:
        """After an unexpected touch: still, then re-aim the primitive at the felt
        object from where the hand is. True while paused."""
        if self.phase != "paused":
            return False
        if t - self.t_phase >= self.c.touch_pause_s:
            goal, rpy = self._goal_for(self.name)
            waypoints = self._waypoints_to(goal, rpy, self.draw.reach_speed_m_per_s)
            if self.back_off:
                back = self.target + np.array([self.c.pregrasp_clearance_m, 0.0, 0.0])
                waypoints.insert(0, (back, self.rpy.copy(), self.draw.reach_speed_m_per_s))
                self.back_off = False
            self._go(waypoints, "transport", t)
        return True

    def _step_reach(self, t: float, dt: float, sense: HumanSense) -> None:
        if self._transport(dt):
            self._next(t)

    def _approach_goal(self) -> np.ndarray:
        """Where the palm would touch the expected face, plus the groping depth."""
        g = self._grasp_point()
        return np.array([self._front_x() - PALM_FACE_OFFSET_M - self.c.search_depth_m, g[1], g[2]])

    def _approach(self, t: float, dt: float, sense: HumanSense) -> None:
        """Transport to the pre-pose, then approach (−x) slowly until the palm touches
        (``_touched`` takes over). Nothing felt ``search_depth_m`` past the expected
        face → grope (re-aim)."""
        if self._paused(t):
            return
        if self.phase == "transport":
            if self._transport(dt):
                self.goal = self._approach_goal()
                self.phase, self.t_phase = "approach", t
        elif self.phase == "approach":
            if sense.palm_n > self.c.contact_threshold_n:
                self._palm_on_face(t, sense)
            elif self._move(self.goal, _PALM_FORWARD, self.draw.approach_speed_m_per_s, dt):
                self._regrope(t)

    def _regrope(self, t: float) -> None:
        """Nothing where expected: grope until the object is found (re-aim at it)."""
        self.aim_pos = self._truth_pos.copy()
        self.aim_xmat = self._truth_xmat.copy()
        self.pads[:] = -self.c.open_force_n
        self.gripping = False
        goal, rpy = self._goal_for(self.name)
        self._go(self._waypoints_to(goal, rpy, self.draw.reach_speed_m_per_s), "transport", t)

    def _step_firm_grasp(self, t: float, dt: float, sense: HumanSense) -> None:
        """transport/approach (pads pre-shaped) → touch → react (light palm touch for the
        reaction time) → [centre: slide into the band if the touch was far outside it] →
        close (pads at grip speed, centring) → squeeze (grip ramps to the load-coupled
        force; the arm co-contracts to its hold damping) → dwell → hold / upward pull."""
        thr = self.c.contact_threshold_n
        if self.phase in ("transport", "approach", "paused"):
            self._approach(t, dt, sense)
            return
        if self.phase == "react":
            # The object is in the hand: after the reaction time the fingers close, the
            # hand centring sideways on the object while they do; a grasp height farther
            # than ``close_in_place_m`` from the touch is reached first by sliding.
            if t - self.t_phase >= self.draw.reaction_s:
                if abs(float(self.goal[2] - self.press_base[2])) <= self.c.close_in_place_m:
                    self._begin_close(t)
                else:
                    self.phase, self.t_phase = "centre", t
            self._regulate_press(sense.palm_n, dt)
            return
        if self.phase == "centre":
            # Still for a moment, then slide lightly over the face to the grasp point
            # chosen at the touch (the person does not chase a yielding object), then close.
            if t - self.t_phase >= self.c.touch_pause_s and self._slide_to_goal(dt):
                self._begin_close(t)
            self._regulate_press(sense.palm_n, dt)
            return
        if self.phase == "close":
            self._slide_to_goal(dt)
            self._regulate_press(sense.palm_n, dt)
            if sense.touching_other and not (sense.thumb_n > thr and sense.finger_n > thr):
                # The pads closed on something that is not the object (the robot's
                # fingers above the receiver's part): open and grasp a step lower.
                self.pads[:] = -self.c.open_force_n
                self.wide_open = True
                self.goal = self.press_base.copy()
                self.goal[2] = max(self.goal[2] - 0.5 * self.c.grope_step_m, self.aim_pos[2] + self._band()[0])
                self.phase, self.t_phase = "centre", t
            elif sense.thumb_n > thr and sense.finger_n > thr:
                # Gripped: stop pressing, hold the hand where it is.
                self.gripping = True
                self.grip_n = self.close_n
                self.target = sense.grasp_pos_m.copy()
                self.phase, self.t_phase = "squeeze", t
            elif t - self.t_phase > self.c.close_timeout_s:
                self._regrope(t)
        elif self.phase == "squeeze":
            if t - self.t_phase >= self.draw.squeeze_time_s:
                self.phase, self.t_phase = "dwell", t
        elif self.phase == "dwell" and t - self.t_phase >= self.draw.grasp_dwell_s:
            self._next(t)

    def _step_lateral_push(self, t: float, dt: float, sense: HumanSense) -> None:
        if self.phase in ("transport", "approach", "paused"):
            self._approach(t, dt, sense)
            return
        if self.phase == "press":
            self._regulate_press(sense.palm_n, dt)
            if t - self.t_phase >= self.duration:
                self.goal = self.target + np.array([self.c.pregrasp_clearance_m, 0.0, 0.0])
                self.phase, self.t_phase = "retreat", t
        elif self.phase == "retreat":
            if self._move(self.goal, self.rpy, self.draw.reach_speed_m_per_s, dt):
                self._next(t)

    def _step_touch_from_below(self, t: float, dt: float, sense: HumanSense) -> None:
        c = self.c
        if self._paused(t):
            return
        if self.phase == "transport":
            if self._transport(dt):
                b = self._below_prepose()
                self.goal = b + np.array([0.0, 0.0, c.below_clearance_m + c.search_depth_m])
                self.phase, self.t_phase = "rise", t
            return
        if self.phase == "rise":
            if sense.palm_n > c.contact_threshold_n:
                self.aim_pos, self.aim_xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
                self._press(t, sense, np.array([0.0, 0.0, 1.0]), self.preload_n, "press")
            elif self._move(self.goal, self._palm_up(), self.draw.approach_speed_m_per_s, dt):
                self._regrope(t)
        elif self.phase == "press":
            self._regulate_press(sense.palm_n, dt)
            if t - self.t_phase >= self.duration:
                self.goal = self.target - np.array([0.0, 0.0, 0.05])
                self.phase, self.t_phase = "retreat", t
        elif self.phase == "retreat":
            if self._move(self.goal, self.rpy, self.draw.reach_speed_m_per_s, dt):
                self._next(t)

    def _step_upward_pull(self, t: float, dt: float, sense: HumanSense) -> None:
        """Lift the target so the hand pulls with ``pull_load_ratio`` × the expected
        weight (at least ``pull_min_force_n``): a first-guess lift, slowly corrected by
        the felt pull (the robot yields under the pull, so a fixed lift would pull less)."""
        c = self.c
        s = min(1.0, (t - self.t_phase) / max(self.rise_s, 1e-6))
        if self.phase in ("rise", "pull"):
            wanted = self.pull_n * (s if self.phase == "rise" else 1.0)
            pulled = -float(sense.force_on_hand_n[2])
            self.lift_correction += (wanted - pulled) / self.k * dt / max(c.force_regulation_time_s, 1e-6)
            base_lift = self.lift0 * (s if self.phase == "rise" else 1.0)
            lift = float(np.clip(base_lift + self.lift_correction, 0.0, c.pull_lift_max_m))
            self.lift_correction = lift - base_lift
            self.lift = lift
            self.target = self.pull_base + np.array([0.0, 0.0, lift])
            if self.phase == "rise" and s >= 1.0:
                self.phase, self.t_phase = "pull", t
            elif self.phase == "pull" and t - self.t_phase >= self.duration:
                self.phase, self.t_phase = "lower", t
        elif self.phase == "lower":
            self.target = self.pull_base + np.array([0.0, 0.0, self.lift * (1.0 - s)])
            if s >= 1.0:
                self._next(t)

    def _step_hold(self, t: float, dt: float, sense: HumanSense) -> None:
        if t - self.t_phase >= self.duration:
            self._next(t)

    def _step_give_up(self, t: float, dt: float, sense: HumanSense) -> None:
        return

    # ----------------------------------------------------------------- reporting

    @property
    def behaviour(self) -> str:
        """The primitive running now."""
        return self.name

    @property
    def phase_name(self) -> str:
        """``<primitive>.<phase>`` for recorders (e.g. ``firm_grasp.squeeze``)."""
        return f"{self.name}.{self.phase}" if self.phase else self.name

    @property
    def grasping(self) -> bool:
        """True once thumb and fingers have closed on the object."""
        return self.gripping
