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

This module sequences the primitives, handles touches and owns the agent's state,
grouped by what it is about (`handover_sim.human.state`: ``hand``, ``aim``, ``motion``,
``press_state``, ``grip``, ``touch``, ``progress``, ``record``). A primitive reads it
through the agent as its read-only view (`handover_sim.human.primitives.base.AgentView`)
and returns a `Command`; `apply` is where the state changes. The aim geometry
(`handover_sim.human.aim`), the target motion (`handover_sim.human.motion`) and the
force regulation and grip–load coupling (`handover_sim.human.forces`) are mixed in.

Every number a trial uses is drawn from the person's ranges with the ``rng`` given at
construction, at ``reset`` (trial-level values) or when a primitive starts (its
duration), so the same seed and the same sensed history give the same trajectory.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from handover_sim.errors import ConfigError
import handover_sim.human.primitives as registry
from handover_sim.human.aim import AimGeometry
from handover_sim.human.behaviours import AgentConstants, BehaviourLibrary
from handover_sim.human.forces import Forces
from handover_sim.human.hand import HandCommand, HumanSense
from handover_sim.human.motion import REACHED_RAD, Motion
from handover_sim.human.plan import ObjectFacts, TrialDraw, draw_trial
from handover_sim.human.primitives.base import Command, Primitive, Then
from handover_sim.human.profile import ParticipantProfile
from handover_sim.human.phase import PHASES, Phase, PhaseName
from handover_sim.human.state import (NO_PRESS, AimState, GripState, HandIntent, MotionState, Press, Progress,
                                      TouchClock, TrialRecord)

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
        # Who, what and with which draws (fixed for the agent's life).
        self.profile, self.library, self.rng = profile, library, rng
        self.obj = obj if isinstance(obj, ObjectFacts) else ObjectFacts.from_spec(obj)
        #: The primitive the trial is restricted to, or None.
        self.override = behaviour
        #: The arm's translational stiffness K_h (N/m).
        self.stiffness_n_per_m: float = profile.arm.stiffness_n_per_m
        #: The agent constants of the behaviour library (``[agent]``).
        self.constants: AgentConstants = library.agent
        #: The trial draw (set by `reset`).
        self.draw: TrialDraw | None = None
        # The trial's state, by concern (handover_sim.human.state); written only here.
        self.record = TrialRecord()
        self.progress = Progress()
        self.hand = HandIntent()
        self.aim = AimState()
        self.motion = MotionState()
        self.press_state: Press = NO_PRESS
        self.grip = GripState()
        self.touch = TouchClock()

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
        c = self.constants
        self.draw = draw_trial(self.profile, c, self.obj, self.rng, self.override)
        plan = list(self.draw.plan)
        t = float(t_s)
        self.hand = HandIntent(target=np.asarray(hand_pos_m, float).copy(), rpy=np.zeros(3),
                               pads=np.full(3, -c.open_force_n))
        self.grip = GripState()
        aim_pos = np.asarray(object_pos_m, float) + np.asarray(self.draw.aim_error_m)
        aim_xmat = np.eye(3) if object_xmat is None else np.asarray(object_xmat, float).reshape(3, 3).copy()
        self.aim = AimState(pos=aim_pos, xmat=aim_xmat, sensed_pos=aim_pos.copy(), sensed_xmat=aim_xmat.copy())
        self.motion = MotionState()
        self.press_state = NO_PRESS
        self.touch = TouchClock()
        self.progress = Progress(plan=plan[1:], t_start=t, t_last=t)
        self.record = TrialRecord()
        self.start_primitive("reach", t_s, first=plan[1])

    # ------------------------------------------------------------------ sequencing

    def prepose_of(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Pre-pose (grasp-centre target, wrist angles) of primitive ``name``."""
        return registry.get_primitive(name).prepose(self)

    def start_primitive(self, name: str, t: float, *, first: str | None = None, moving: bool = True) -> None:
        """Begin primitive ``name``: it draws its values; with ``moving`` the hand also
        starts to its pre-pose (a primitive begun by a touch sets its phase itself)."""
        cls = registry.get_primitive(name)
        progress, record, aim = self.progress, self.record, self.aim
        progress.primitive_name = name
        self.enter(Phase.NONE, t)
        aim.grope_shift = np.zeros(3)
        aim.back_off = False
        if not record.sequence or record.sequence[-1] != name:
            record.sequence.append(name)
            record.events.append((float(t), name))
        if name != "reach" and aim.felt_pos is not None:
            # A new primitive aims at where the object was last felt.
            aim.pos, aim.xmat = aim.felt_pos.copy(), aim.felt_xmat.copy()
        if cls.opens_pads:
            self.hand.pads[:] = -self.constants.open_force_n
        progress.primitive = cls(self)
        self.apply(progress.primitive.start(t), t, None)
        if moving and cls.transports:
            goal, rpy = self.prepose_of(first if name == "reach" else name)
            self.go(self.waypoints_to(goal, rpy, self.draw.reach_speed_m_per_s), Phase.TRANSPORT, t)

    def next_primitive(self, t: float) -> None:
        """The primitive after the current one finished."""
        plan = self.progress.plan
        self.start_primitive(plan.pop(0) if plan else self.progress.primitive.next(), t)

    def go(self, waypoints, phase: PhaseName, t: float) -> None:
        """Follow ``waypoints`` (see `Motion.along_path`) in ``phase`` from ``t``."""
        self.motion.waypoints = tuple(waypoints)
        self.enter(phase, t)

    # ------------------------------------------------------------------------ step

    def step(self, t_s: float, sense: HumanSense) -> HandCommand:
        """Advance to ``t_s`` given what the hand feels; returns the new command."""
        t = float(t_s)
        progress, c, aim, touch = self.progress, self.constants, self.aim, self.touch
        dt = max(0.0, t - progress.t_last)
        progress.t_last = t
        thr = c.contact_threshold_n
        palm, pads = sense.palm_n > thr, sense.thumb_n + sense.finger_n > thr
        if not self.record.intervention and t - progress.t_start >= self.draw.patience_s:
            self.record.intervention = True
            self.start_primitive("give_up", t)
        aim.sensed_pos, aim.sensed_xmat = sense.object_pos_m, sense.object_xmat
        if palm or pads:
            aim.felt_pos, aim.felt_xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
        other = sense.touching_other
        # A touch is new when that part has felt nothing for the debounce time (a
        # sliding or resting contact flickers below the threshold between steps).
        quiet = c.touch_debounce_s
        new_touch = (palm and t - touch.palm_s > quiet) or (pads and t - touch.pads_s > quiet)
        bumped = other and t - touch.other_s > quiet and not (palm or pads)
        touch.palm_s = t if palm else touch.palm_s
        touch.pads_s = t if pads else touch.pads_s
        touch.other_s = t if other else touch.other_s
        grip = self.grip
        if new_touch and progress.phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.RISE) and not grip.closed:
            self._touched(t, sense)
        elif bumped and progress.phase in (Phase.TRANSPORT, Phase.APPROACH) and not grip.closed:
            self._bumped_robot(t, sense)
        self.update_grip(sense, dt)
        self.apply(progress.primitive.step(t, dt, sense), t, sense)
        hand = self.hand
        if self._preshaping():
            # Pads that bumped into the robot's fingers open fully for the rest of the trial.
            grip.wide_open = grip.wide_open or sense.touching_other
            hand.pads[:] = -c.open_force_n if grip.wide_open else self.preshape_forces(sense)
        damping = self.draw.hold_damping_ratio / self.profile.arm.damping_ratio if grip.closed else 1.0
        # Built without the frozen dataclass's __init__ (4 object.__setattr__ calls at
        # 1 kHz), as `HumanHand.sense` builds its HumanSense; tests/human/test_agent.py
        # checks it equals the constructor's.
        command = object.__new__(HandCommand)
        command.__dict__.update(target_pos_m=hand.target.copy(), target_rpy_rad=hand.rpy.copy(),
                                pad_force_n=hand.pads.copy(), damping_scale=damping)
        return command

    def apply(self, command: Command | None, t: float, sense: HumanSense | None) -> None:
        """Apply a primitive's `Command` at ``t``: its fields, then its phase, then its
        `Then` (the one place a primitive's wishes change the agent's state)."""
        if command is None:
            return
        hand = self.hand
        if command.aim is not None:
            self.aim.pos, self.aim.xmat = command.aim
        if command.target is not None:
            hand.target = command.target
        if command.rpy is not None:
            hand.rpy = command.rpy
        if command.pads is not None:
            hand.pads[:] = command.pads
        if command.goal is not None:
            self.motion.goal = command.goal
        if command.waypoints is not None:
            self.motion.waypoints = command.waypoints
        if command.press is not None:
            self.press_state = command.press
        if command.back_off is not None:
            self.aim.back_off = command.back_off
        if command.closing_force_n is not None:
            self.grip.closing_force_n = command.closing_force_n
        if command.gripped:
            self.grip.closed = True
            self.grip.force_n = self.grip.closing_force_n
        if command.wide_open:
            self.grip.wide_open = True
        if command.phase is not None:
            self.enter(command.phase, t)
        then = command.then
        if then is None:
            return
        if then == Then.NEXT:
            self.next_primitive(t)
        elif then == Then.REGROPE:
            self.regrope(t)
        elif then == Then.PALM_ON_FACE:
            self.palm_on_face(t, sense)
        else:
            raise ValueError(f"unknown Then {then!r}")

    def _preshaping(self) -> bool:
        """The hand is on its way to a grasp that pre-shapes the pads (or touched and is
        not yet closing)."""
        progress = self.progress
        upcoming = progress.primitive_name == "reach" and progress.plan and registry.get_primitive(progress.plan[0]).preshapes
        return bool(upcoming or progress.primitive.preshapes) and not self.grip.closed and progress.phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.PAUSED, Phase.REACT, Phase.CENTRE)

    # ------------------------------------------------------------------ touches

    def _touched(self, t: float, sense: HumanSense) -> None:
        """A touch while moving toward the object (the object moves too: the robot
        brings it). The person stops where the hand is; if the palm touched the side it
        meant to touch, the intended primitive continues from there, otherwise the hand
        pauses and then re-aims at the object where it is felt."""
        aim = self.aim
        aim.pos, aim.xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
        if self.progress.primitive_name == "reach":
            # The reach ends at the touch: the intended primitive starts from here.
            self.start_primitive(self.progress.plan.pop(0), t, moving=False)
        c = self.constants
        thr = c.contact_threshold_n
        primitive = self.progress.primitive
        front = primitive.faces_front
        if sense.touching_other and front:
            # The hand met the robot's fingers together with the object (a thin object
            # held just above where the person takes it): they move off the gripper,
            # lower, before touching again.
            self._bumped_robot(t, sense)
            return
        rpy = self.hand.rpy
        palm_forward = abs(rpy[1]) < REACHED_RAD and sense.hand_xmat[0, 0] > 0.9
        palm_up = rpy[1] > 0.0
        from_above = sense.force_on_hand_n[2] < -0.5 * float(np.linalg.norm(sense.force_on_hand_n))
        if sense.palm_n > thr and palm_forward and front:
            self.palm_on_face(t, sense)
            return
        if sense.palm_n > thr and palm_up:
            command = primitive.on_palm_up_touch(t, sense, from_above)
            if command is not None:
                self.apply(command, t, sense)
                return
        # A finger or the thumb bumped into the object: it lies on that pad's side,
        # so the next try aims a groping step that way (the hand's y axis). After
        # the pause the hand first draws back by the pre-grasp clearance, so the
        # pads clear the face before it moves sideways to the new pre-pose.
        if sense.thumb_n + sense.finger_n > thr:
            side = 1.0 if sense.finger_n > sense.thumb_n else -1.0
            aim.grope_shift = aim.grope_shift + side * c.grope_step_m * sense.hand_xmat[:, 1]
            aim.pos = aim.pos + aim.grope_shift
        self.hand.target = sense.grasp_pos_m.copy()
        aim.back_off = True
        self.enter(Phase.PAUSED, t)

    def _bumped_robot(self, t: float, sense: HumanSense) -> None:
        """The hand ran into the robot (a hard thing that is not the object): it draws
        back by the pre-grasp clearance at once, and after the pause re-aims a groping
        step lower (the gripper holds the object from above)."""
        if self.progress.primitive_name == "reach":
            self.start_primitive(self.progress.plan.pop(0), t, moving=False)
        c = self.constants
        self.aim.pos = self.aim.pos - np.array([0.0, 0.0, c.grope_step_m])
        self.hand.target = sense.grasp_pos_m + np.array([c.pregrasp_clearance_m, 0.0, 0.0])
        self.enter(Phase.PAUSED, t)

    def palm_on_face(self, t: float, sense: HumanSense) -> None:
        """The palm touched the object's face: re-aim at it; the primitive decides what follows."""
        self.aim.pos, self.aim.xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
        self.apply(self.progress.primitive.on_palm_face(t, sense), t, sense)

    def regrope(self, t: float) -> None:
        """Nothing where expected: grope until the object is found (re-aim at it)."""
        aim = self.aim
        aim.pos = aim.sensed_pos.copy()
        aim.xmat = aim.sensed_xmat.copy()
        self.hand.pads[:] = -self.constants.open_force_n
        self.grip.closed = False
        goal, rpy = self.prepose_of(self.progress.primitive_name)
        self.go(self.waypoints_to(goal, rpy, self.draw.reach_speed_m_per_s), Phase.TRANSPORT, t)

    # ----------------------------------------------------------------- reporting

    @property
    def behaviour(self) -> str:
        """The primitive running now."""
        return self.progress.primitive_name

    @property
    def primitive(self) -> Primitive | None:
        """The running primitive's occurrence."""
        return self.progress.primitive

    @property
    def phase(self) -> PhaseName:
        """The running primitive's phase (set by `enter` only)."""
        return self.progress.phase

    @property
    def t_phase(self) -> float:
        """When the phase began (s)."""
        return self.progress.t_phase

    def enter(self, phase: PhaseName, t: float) -> None:
        """The running primitive enters ``phase`` (a `Phase`) at ``t`` (the one writer of the phase)."""
        if phase not in PHASES:
            raise ValueError(f"unknown phase {phase!r}; known: {sorted(PHASES)}")
        self.progress.phase, self.progress.t_phase = phase, t

    @property
    def phase_name(self) -> str:
        """``<primitive>.<phase>`` for recorders (e.g. ``firm_grasp.squeeze``)."""
        name = self.progress.primitive_name
        phase = self.progress.phase
        return f"{name}.{phase}" if phase else name

    @property
    def grasping(self) -> bool:
        """True once thumb and fingers have closed on the object."""
        return self.grip.closed

    # The trial loop's names (handover_sim.trial.loop reads them).

    @property
    def sequence(self) -> list[str]:
        """The primitives run, in order."""
        return self.record.sequence

    @property
    def events(self) -> list[tuple[float, str]]:
        """(time s, primitive) at each change."""
        return self.record.events

    @property
    def intervention(self) -> bool:
        """The participant requested intervention."""
        return self.record.intervention

    @property
    def c(self) -> AgentConstants:
        """The agent constants (``constants``), under the name the trial loop reads."""
        return self.constants
