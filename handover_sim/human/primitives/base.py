"""The protocol of a behaviour primitive of the synthetic human (docs/human.md §2).

A primitive is one class in one file of this folder, registered by name in
`handover_sim.human.primitives` (the registry). The class declares

- ``name``: the primitive's name in plans, events, result rows and content files;
- ``Params``: its parameters dataclass (every field a `Range`), i.e. the section of this
  name in the behaviour library (``scenarios/behaviours.toml``: the allowed bounds) and
  in every participant profile (the person's sub-range). ``None``: no parameters. A
  section may be left out of a file when every field of ``Params`` has a default;
- ``override_plan``: the plan after the reach when a trial is restricted to it
  (``behaviour = NAME``); ``None``: it cannot be forced;
- ``trial_values`` / ``draw_rank``: trial-level values drawn once at the trial start
  (``TrialDraw`` value name, ``Params`` field), in the order of ``draw_rank``;
- what the agent does around it: ``opens_pads`` (open the pads when it starts),
  ``transports`` (move to its pre-pose when it starts), ``faces_front`` (a palm-forward
  approach of the object's front face), ``preshapes`` (pads pre-shaped to the object on
  the way); ``released_during``, how a report names a release during it.

One instance runs one occurrence of the primitive. It is built with the agent's
read-only view (`AgentView`: the agent's constants, profile, trial draw, clock and
phase, and its typed state, `handover_sim.human.state`) and keeps its own values as
attributes of ``self``. ``start`` draws its values (the view's ``rng``, in a fixed
order: part of the trial's result) and ``step`` advances it; touches during its
approach are handed to ``on_palm_face`` / ``on_palm_up_touch``. Each returns a
`Command` (or None: nothing changes): the next phase and the hand target, wrist angles,
pads, aim, press, path or grip it asks for, and what the agent does then (`Then`: the
next primitive, a regrope, the palm-on-face touch). The agent applies it; a primitive
never writes another object's attributes (tests/human/test_primitives.py checks every
primitive's source). The view's motion and force methods (`handover_sim.human.motion`,
`handover_sim.human.forces`) compute a next target or press without writing it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Final, Protocol

import numpy as np

from handover_sim.human.aim import INTO_FACE, PALM_FORWARD
from handover_sim.human.hand import HumanSense
from handover_sim.human.phase import Phase, PhaseName
from handover_sim.human.state import AimState, GripState, HandIntent, MotionState, Press, Waypoint

__all__ = ["AgentView", "Command", "Primitive", "Then", "press", "pull_or_hold"]


class Then:
    """What the agent does after applying a `Command` (plain strings, as `Phase`)."""

    #: Start the next primitive (the plan's, else the running one's ``next``).
    NEXT: Final = "next"
    #: Nothing where expected: re-aim at the object where it is and transport again.
    REGROPE: Final = "regrope"
    #: The palm touched the object's face: re-aim at it, then the primitive's ``on_palm_face``.
    PALM_ON_FACE: Final = "palm_on_face"


@dataclass(slots=True, kw_only=True)
class Command:
    """What a primitive asks of the agent for one update; None fields stay as they are.
    The agent sets the fields, then enters ``phase`` (at the update's time), then does
    ``then``."""

    #: The phase to enter (`Phase`).
    phase: PhaseName | None = None
    #: The hand's impedance target (m), wrist angles (rad) and pad forces (N: three, or
    #: one for all pads).
    target: np.ndarray | None = None
    rpy: np.ndarray | None = None
    pads: np.ndarray | float | None = None
    #: The goal of a straight move and the path of a transport.
    goal: np.ndarray | None = None
    waypoints: tuple[Waypoint, ...] | None = None
    #: The press to regulate from now on.
    press: Press | None = None
    #: A new aim pose (position, rotation matrix).
    aim: tuple[np.ndarray, np.ndarray] | None = None
    #: Whether the hand draws back before re-aiming after a pause.
    back_off: bool | None = None
    #: The pads start closing with this force (N).
    closing_force_n: float | None = None
    #: Thumb and fingers closed on the object: the grip starts at the closing force.
    gripped: bool = False
    #: The pads open fully for the rest of the trial.
    wide_open: bool = False
    #: `Then`: what follows.
    then: str | None = None


class AgentView(Protocol):
    """What a primitive reads of the agent (`HumanAgent` is one). Read only: the state
    records are the agent's; a primitive returns a `Command` instead of writing them."""

    @property
    def constants(self) -> Any:
        """The library's `handover_sim.human.behaviours.AgentConstants` (not imported:
        behaviours.py reads the registry, which imports this module)."""
    @property
    def profile(self) -> Any: ...
    @property
    def rng(self) -> np.random.Generator: ...
    @property
    def override(self) -> str | None: ...
    @property
    def stiffness_n_per_m(self) -> float: ...
    @property
    def draw(self) -> Any: ...
    @property
    def behaviour(self) -> str: ...
    @property
    def phase(self) -> PhaseName: ...
    @property
    def t_phase(self) -> float: ...
    @property
    def hand(self) -> HandIntent: ...
    @property
    def aim(self) -> AimState: ...
    @property
    def motion(self) -> MotionState: ...
    @property
    def press_state(self) -> Press: ...
    @property
    def grip(self) -> GripState: ...

    def prepose_of(self, name: str) -> tuple[np.ndarray, np.ndarray]: ...
    def front_prepose(self) -> np.ndarray: ...
    def below_prepose(self) -> np.ndarray: ...
    def approach_goal(self) -> np.ndarray: ...
    def palm_up(self) -> np.ndarray: ...
    def band(self) -> tuple[float, float]: ...
    def adjusted_grasp(self, sense: HumanSense) -> np.ndarray: ...
    def waypoints_to(self, goal: np.ndarray, rpy: np.ndarray, speed: float) -> list[Waypoint]: ...
    def moved(self, goal: np.ndarray, rpy: np.ndarray, speed: float, dt: float) -> tuple[np.ndarray, np.ndarray, bool]: ...
    def along_path(self, dt: float) -> tuple[np.ndarray, np.ndarray, tuple[Waypoint, ...], bool]: ...
    def pressing(self, sense: HumanSense, direction: np.ndarray, force_n: float) -> tuple[Press, np.ndarray]: ...
    def regulated(self, press: Press, felt_n: float, dt: float) -> tuple[Press, np.ndarray]: ...
    def slid_to_goal(self, press: Press, dt: float) -> tuple[Press, bool]: ...
    def closing_force_n(self) -> float: ...


class Primitive:
    """Base class of the behaviour primitives (override ``step`` at least)."""

    name: ClassVar[str] = ""
    Params: ClassVar[type | None] = None
    override_plan: ClassVar[tuple[str, ...] | None] = None
    trial_values: ClassVar[tuple[tuple[str, str], ...]] = ()
    #: Lower ranks draw their trial values first. The order of the built-in primitives
    #: is the order of the original agent (same seed → same trial); a new primitive
    #: draws after them, so registering one leaves every existing trial unchanged.
    draw_rank: ClassVar[int] = 1000
    #: How a report names a release during this primitive ("released during …"); empty:
    #: a still primitive, not blamed (the one before it is).
    released_during: ClassVar[str] = ""
    opens_pads: ClassVar[bool] = False
    transports: ClassVar[bool] = False
    faces_front: ClassVar[bool] = False
    preshapes: ClassVar[bool] = False

    def __init__(self, view: AgentView) -> None:
        #: The agent this occurrence runs in, read only.
        self.view = view
        #: How long the primitive's steady part lasts (s); ∞ when a trial is restricted.
        self.duration = math.inf

    @property
    def params(self) -> Any:
        """This participant's parameters of the primitive (its ``Params``)."""
        return self.view.profile.params[self.name]

    @classmethod
    def prepose(cls, view: AgentView) -> tuple[np.ndarray, np.ndarray]:
        """Pre-pose (grasp-centre target, wrist angles) the hand transports to."""
        return view.front_prepose(), PALM_FORWARD.copy()

    def start(self, t: float) -> Command | None:
        """Begin at ``t``: draw this occurrence's values; may ask for a phase."""
        return None

    def step(self, t: float, dt: float, sense: HumanSense) -> Command | None:
        """Advance to ``t`` (``dt`` since the last step) given the human's ``sense``."""
        raise NotImplementedError

    def on_palm_face(self, t: float, sense: HumanSense) -> Command:
        """The palm touched the object's front face (``faces_front`` primitives)."""
        return press(self.view, sense, INTO_FACE, self.view.constants.palm_touch_force_n, Phase.PRESS)

    def on_palm_up_touch(self, t: float, sense: HumanSense, from_above: bool) -> Command | None:
        """The upturned palm touched the object (``from_above``: pressed down on it):
        the command when handled, None to pause and re-aim."""
        return None

    def next(self) -> str:
        """The primitive that follows when the plan is done."""
        return "hold"

    # ------------------------------------------------ shared steps of the primitives

    def resume(self, t: float) -> Command | None:
        """Paused after an unexpected touch: still for ``touch_pause_s``, then re-aim the
        primitive at the felt object from where the hand is (None while still)."""
        v = self.view
        if not t - v.t_phase >= v.constants.touch_pause_s:
            return None
        speed = v.draw.reach_speed_m_per_s
        goal, rpy = v.prepose_of(v.behaviour)
        waypoints = v.waypoints_to(goal, rpy, speed)
        if not v.aim.back_off:
            return Command(waypoints=tuple(waypoints), phase=Phase.TRANSPORT)
        back = v.hand.target + np.array([v.constants.pregrasp_clearance_m, 0.0, 0.0])
        waypoints.insert(0, (back, v.hand.rpy.copy(), speed))
        return Command(waypoints=tuple(waypoints), back_off=False, phase=Phase.TRANSPORT)

    def approach(self, t: float, dt: float, sense: HumanSense) -> Command | None:
        """Transport to the pre-pose, then approach (−x) slowly until the palm touches (the
        agent's touch handling takes over). Nothing felt ``search_depth_m`` past the
        expected face → grope (re-aim). Paused → `resume`."""
        v = self.view
        phase = v.phase
        if phase == Phase.PAUSED:
            return self.resume(t)
        if phase == Phase.TRANSPORT:
            return self.transport(dt, v.approach_goal, Phase.APPROACH)
        if phase == Phase.APPROACH:
            if sense.palm_n > v.constants.contact_threshold_n:
                return Command(then=Then.PALM_ON_FACE)
            target, rpy, there = v.moved(v.motion.goal, PALM_FORWARD, v.draw.approach_speed_m_per_s, dt)
            return Command(target=target, rpy=rpy, then=Then.REGROPE if there else None)
        return None

    def transport(self, dt: float, goal_there: Callable[[], np.ndarray], phase_there: PhaseName) -> Command:
        """Follow the path to the pre-pose; once there, the straight move to
        ``goal_there()`` begins in ``phase_there``."""
        target, rpy, waypoints, done = self.view.along_path(dt)
        if done:
            return Command(target=target, rpy=rpy, waypoints=waypoints, goal=goal_there(), phase=phase_there)
        return Command(target=target, rpy=rpy, waypoints=waypoints)

    def keep_pressing(self, t: float, dt: float, felt_n: float, retreat_by: np.ndarray) -> Command:
        """Regulate the press for ``duration``, then retreat by ``retreat_by`` from the target."""
        v = self.view
        state, target = v.regulated(v.press_state, felt_n, dt)
        if t - v.t_phase >= self.duration:
            return Command(press=state, target=target, goal=target + retreat_by, phase=Phase.RETREAT)
        return Command(press=state, target=target)

    def retreat(self, dt: float) -> Command:
        """Draw back to ``motion.goal`` at the reach speed, then the next primitive."""
        v = self.view
        target, rpy, there = v.moved(v.motion.goal, v.hand.rpy, v.draw.reach_speed_m_per_s, dt)
        return Command(target=target, rpy=rpy, then=Then.NEXT if there else None)


def press(view: AgentView, sense: HumanSense, direction: np.ndarray, force_n: float, phase: PhaseName,
          **fields: Any) -> Command:
    """The command of a press along ``direction`` from where the hand touched with
    ``force_n``, entering ``phase`` (``fields``: more of the `Command`)."""
    state, target = view.pressing(sense, direction, force_n)
    return Command(press=state, target=target, phase=phase, **fields)


def pull_or_hold(view: AgentView) -> str:
    """After a still grasp: an upward pull with the person's ``p_pull``, else another
    hold (always a hold when the trial is restricted to ``firm_grasp``)."""
    if view.override == "firm_grasp":
        return "hold"
    return "upward_pull" if view.rng.random() < view.profile.tendencies.p_pull else "hold"
