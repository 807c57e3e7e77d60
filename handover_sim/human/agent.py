"""The synthetic human receiver's behaviour: a stochastic state machine over behaviour
primitives (docs/human.md §3).

``HumanAgent.step`` maps what the human feels (``HumanSense``: its own contacts with the
object, its hand pose and, while touching, the object pose) to a ``HandCommand``: the
arm's impedance target and the pad forces. It never applies a force itself: every force
the robot feels comes from MuJoCo contacts of the hand driven toward that target.

A trial is a sequence of primitives (`handover_sim.human.primitives`, one file each)
drawn at ``reset`` from the participant's profile (`handover_sim.human.plan`):
``reach`` toward the announced object location with an aim error (the pads pre-shaped
to the object's width when a grasp comes next), then 0–3 explorations
(``touch_from_below`` / ``lateral_push``, chosen with the person's probabilities), then
``firm_grasp``; in the grasp the person alternates ``hold`` and, with probability
``p_pull`` after each still period, ``upward_pull``. Past the person's patience the
agent switches to ``give_up`` and reports ``intervention``. With ``behaviour=NAME`` the
trial uses only that primitive's plan (for ``upward_pull``: grasp, then a sustained pull).

This module sequences the primitives and handles touches; the aim geometry
(`handover_sim.human.aim`), the target motion (`handover_sim.human.motion`) and the
force regulation and grip–load coupling (`handover_sim.human.forces`) are mixed in.

Every number a trial uses is drawn from the person's ranges with the ``rng`` given at
construction, at ``reset`` (trial-level values) or when a primitive starts (its
duration), so the same seed and the same sensed history give the same trajectory.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from handover_sim.errors import ConfigError
import handover_sim.human.primitives as registry
from handover_sim.human.aim import PALM_FORWARD, AimGeometry
from handover_sim.human.behaviours import BehaviourLibrary
from handover_sim.human.forces import Forces
from handover_sim.human.hand import HandCommand, HumanSense
from handover_sim.human.motion import REACHED_RAD, Motion
from handover_sim.human.plan import ObjectFacts, TrialDraw, draw_trial
from handover_sim.human.primitives.base import Primitive
from handover_sim.human.profile import ParticipantProfile
from handover_sim.human.phase import PHASES, Phase, PhaseName

__all__ = ["HumanAgent", "ObjectFacts", "TrialDraw"]


class HumanAgent(AimGeometry, Motion, Forces):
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
        if behaviour is not None and behaviour not in registry.OVERRIDES:
            raise ConfigError(f"unknown behaviour override {behaviour!r}; valid: {list(registry.OVERRIDES)}",
                              field="behaviour")
        self.profile, self.library, self.rng = profile, library, rng
        self.obj = obj if isinstance(obj, ObjectFacts) else ObjectFacts.from_spec(obj)
        #: The primitive the trial is restricted to, or None.
        self.override = behaviour
        #: The arm's translational stiffness K_h (N/m) and the agent constants.
        self.k = profile.arm.stiffness_n_per_m
        self.c = library.agent
        # Trial record (read by the trial loop).
        self.sequence: list[str] = []
        self.events: list[tuple[float, str]] = []
        self.intervention = False
        self.draw: TrialDraw | None = None
        # Sequencing: the primitive running, its phase and when that began, what follows.
        self.name = ""
        self._phase, self._t_phase = Phase.NONE, 0.0
        self.primitive: Primitive | None = None
        self.plan: list[str] = []
        self.t0 = self.t_prev = 0.0
        # Aim (aim.py): where the person believes the object is; where it was last felt.
        self.aim_pos = np.zeros(3)
        self.aim_xmat = np.eye(3)
        self.felt_pos: np.ndarray | None = None
        self.felt_xmat: np.ndarray | None = None
        self._truth_pos, self._truth_xmat = np.zeros(3), np.eye(3)
        self.tilt_rad = self.offset_m = 0.0
        self.grope_shift = np.zeros(3)
        self.back_off = False
        # Motion (motion.py): the impedance target, wrist angles, waypoints, a goal.
        self.target = np.zeros(3)
        self.rpy = np.zeros(3)
        self.waypoints: list[tuple[np.ndarray, np.ndarray, float]] = []
        self.goal = np.zeros(3)
        # Forces (forces.py): pads, grip, and the press being regulated.
        self.pads = np.zeros(3)
        self.grip_n = self.close_n = 0.0
        self.gripping = False
        self.wide_open = False
        self.press_base = np.zeros(3)
        self.press_dir = np.zeros(3)
        self.press_n = self.press_correction = 0.0
        # Touch debouncing: when each kind of touch was last felt (s).
        self._last_palm = self._last_pads = self._last_other = -math.inf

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
        self.draw = draw_trial(self.profile, self.c, self.obj, self.rng, self.override)
        plan = list(self.draw.plan)
        self.tilt_rad = self.draw.palm_tilt_rad
        self.offset_m = self.draw.contact_offset_m
        self.t0 = self.t_prev = float(t_s)
        self.target = np.asarray(hand_pos_m, float).copy()
        self.rpy = np.zeros(3)
        self.pads = np.full(3, -self.c.open_force_n)
        self.grip_n = 0.0
        self.gripping = False
        self.wide_open = False
        self.aim_pos = np.asarray(object_pos_m, float) + np.asarray(self.draw.aim_error_m)
        self.aim_xmat = np.eye(3) if object_xmat is None else np.asarray(object_xmat, float).reshape(3, 3).copy()
        self.felt_pos = None
        self.felt_xmat = None
        self._last_palm = self._last_pads = self._last_other = -math.inf
        self._truth_pos, self._truth_xmat = self.aim_pos.copy(), self.aim_xmat.copy()
        self.plan = plan[1:]
        self.sequence, self.events = [], []
        self.intervention = False
        self.name = ""
        self.start_primitive("reach", t_s, first=plan[1])

    # ------------------------------------------------------------------ sequencing

    def goal_for(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Pre-pose (grasp-centre target, wrist angles) of primitive ``name``."""
        return registry.get_primitive(name).prepose(self)

    def start_primitive(self, name: str, t: float, *, first: str | None = None, moving: bool = True) -> None:
        """Begin primitive ``name``: it draws its values; with ``moving`` the hand also
        starts to its pre-pose (a primitive begun by a touch sets its phase itself)."""
        cls = registry.get_primitive(name)
        self.name = name
        self.enter(Phase.NONE, t)
        self.grope_shift = np.zeros(3)
        self.back_off = False
        if not self.sequence or self.sequence[-1] != name:
            self.sequence.append(name)
            self.events.append((float(t), name))
        if name != "reach" and self.felt_pos is not None:
            # A new primitive aims at where the object was last felt.
            self.aim_pos, self.aim_xmat = self.felt_pos.copy(), self.felt_xmat.copy()
        if cls.opens_pads:
            self.pads[:] = -self.c.open_force_n
        self.primitive = cls(self)
        self.primitive.start(t)
        if moving and cls.transports:
            goal, rpy = self.goal_for(first if name == "reach" else name)
            self.go(self.waypoints_to(goal, rpy, self.draw.reach_speed_m_per_s), Phase.TRANSPORT, t)

    def next_primitive(self, t: float) -> None:
        """The primitive after the current one finished."""
        if self.plan:
            self.start_primitive(self.plan.pop(0), t)
        else:
            self.start_primitive(self.primitive.next(), t)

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
            self.start_primitive("give_up", t)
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
        if new_touch and self.phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.RISE) and not self.gripping:
            self._touched(t, sense)
        elif bumped and self.phase in (Phase.TRANSPORT, Phase.APPROACH) and not self.gripping:
            self._bumped_robot(t, sense)
        self.update_grip(sense, dt)
        self.primitive.step(t, dt, sense)
        if self._preshaping():
            # Pads that bumped into the robot's fingers open fully for the rest of the trial.
            self.wide_open = self.wide_open or sense.touching_other
            self.pads[:] = -self.c.open_force_n if self.wide_open else self.preshape_forces(sense)
        damping = self.draw.hold_damping_ratio / self.profile.arm.damping_ratio if self.gripping else 1.0
        # Built without the frozen dataclass's __init__ (4 object.__setattr__ calls at
        # 1 kHz), as `HumanHand.sense` builds its HumanSense; tests/human/test_agent.py
        # checks it equals the constructor's.
        command = object.__new__(HandCommand)
        command.__dict__.update(target_pos_m=self.target.copy(), target_rpy_rad=self.rpy.copy(),
                                pad_force_n=self.pads.copy(), damping_scale=damping)
        return command

    def _preshaping(self) -> bool:
        """The hand is on its way to a grasp that pre-shapes the pads (or touched and is
        not yet closing)."""
        upcoming = self.name == "reach" and self.plan and registry.get_primitive(self.plan[0]).preshapes
        return bool(upcoming or self.primitive.preshapes) and not self.gripping and self.phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.PAUSED, Phase.REACT, Phase.CENTRE)

    # ------------------------------------------------------------------ touches

    def _touched(self, t: float, sense: HumanSense) -> None:
        """A touch while moving toward the object (the object moves too: the robot
        brings it). The person stops where the hand is; if the palm touched the side it
        meant to touch, the intended primitive continues from there, otherwise the hand
        pauses and then re-aims at the object where it is felt."""
        self.aim_pos, self.aim_xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
        if self.name == "reach":
            # The reach ends at the touch: the intended primitive starts from here.
            self.start_primitive(self.plan.pop(0), t, moving=False)
        thr = self.c.contact_threshold_n
        front = self.primitive.faces_front
        if sense.touching_other and front:
            # The hand met the robot's fingers together with the object (a thin object
            # held just above where the person takes it): they move off the gripper,
            # lower, before touching again.
            self._bumped_robot(t, sense)
            return
        palm_forward = abs(self.rpy[1]) < REACHED_RAD and sense.hand_xmat[0, 0] > 0.9
        palm_up = self.rpy[1] > 0.0
        from_above = sense.force_on_hand_n[2] < -0.5 * float(np.linalg.norm(sense.force_on_hand_n))
        if sense.palm_n > thr and palm_forward and front:
            self.palm_on_face(t, sense)
        elif sense.palm_n > thr and palm_up and self.primitive.on_palm_up_touch(t, sense, from_above):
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
            self.enter(Phase.PAUSED, t)

    def _bumped_robot(self, t: float, sense: HumanSense) -> None:
        """The hand ran into the robot (a hard thing that is not the object): it draws
        back by the pre-grasp clearance at once, and after the pause re-aims a groping
        step lower (the gripper holds the object from above)."""
        if self.name == "reach":
            self.start_primitive(self.plan.pop(0), t, moving=False)
        self.aim_pos = self.aim_pos - np.array([0.0, 0.0, self.c.grope_step_m])
        self.target = sense.grasp_pos_m + np.array([self.c.pregrasp_clearance_m, 0.0, 0.0])
        self.enter(Phase.PAUSED, t)

    def palm_on_face(self, t: float, sense: HumanSense) -> None:
        """The palm touched the object's face: the primitive decides what follows."""
        self.aim_pos, self.aim_xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
        self.primitive.on_palm_face(t, sense)

    # ------------------------------------------------------- shared primitive steps

    def paused(self, t: float) -> bool:
        """After an unexpected touch: still, then re-aim the primitive at the felt
        object from where the hand is. True while paused."""
        if self.phase != Phase.PAUSED:
            return False
        if t - self.t_phase >= self.c.touch_pause_s:
            goal, rpy = self.goal_for(self.name)
            waypoints = self.waypoints_to(goal, rpy, self.draw.reach_speed_m_per_s)
            if self.back_off:
                back = self.target + np.array([self.c.pregrasp_clearance_m, 0.0, 0.0])
                waypoints.insert(0, (back, self.rpy.copy(), self.draw.reach_speed_m_per_s))
                self.back_off = False
            self.go(waypoints, Phase.TRANSPORT, t)
        return True

    def approach(self, t: float, dt: float, sense: HumanSense) -> None:
        """Transport to the pre-pose, then approach (−x) slowly until the palm touches
        (``_touched`` takes over). Nothing felt ``search_depth_m`` past the expected
        face → grope (re-aim)."""
        if self.paused(t):
            return
        if self.phase == Phase.TRANSPORT:
            if self.transport(dt):
                self.goal = self.approach_goal()
                self.enter(Phase.APPROACH, t)
        elif self.phase == Phase.APPROACH:
            if sense.palm_n > self.c.contact_threshold_n:
                self.palm_on_face(t, sense)
            elif self.move(self.goal, PALM_FORWARD, self.draw.approach_speed_m_per_s, dt):
                self.regrope(t)

    def regrope(self, t: float) -> None:
        """Nothing where expected: grope until the object is found (re-aim at it)."""
        self.aim_pos = self._truth_pos.copy()
        self.aim_xmat = self._truth_xmat.copy()
        self.pads[:] = -self.c.open_force_n
        self.gripping = False
        goal, rpy = self.goal_for(self.name)
        self.go(self.waypoints_to(goal, rpy, self.draw.reach_speed_m_per_s), Phase.TRANSPORT, t)

    # ----------------------------------------------------------------- reporting

    @property
    def behaviour(self) -> str:
        """The primitive running now."""
        return self.name

    @property
    def phase(self) -> PhaseName:
        """The running primitive's phase (set by `enter` only)."""
        return self._phase

    @property
    def t_phase(self) -> float:
        """When the phase began (s)."""
        return self._t_phase

    def enter(self, phase: PhaseName, t: float) -> None:
        """The running primitive enters ``phase`` (a `Phase`) at ``t`` (the one writer of the phase)."""
        if phase not in PHASES:
            raise ValueError(f"unknown phase {phase!r}; known: {sorted(PHASES)}")
        self._phase, self._t_phase = phase, t

    @property
    def phase_name(self) -> str:
        """``<primitive>.<phase>`` for recorders (e.g. ``firm_grasp.squeeze``)."""
        return f"{self.name}.{self.phase}" if self.phase else self.name

    @property
    def grasping(self) -> bool:
        """True once thumb and fingers have closed on the object."""
        return self.gripping
