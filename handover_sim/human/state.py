"""The synthetic human's state during a trial, grouped by what it is about.

`HumanAgent` (`handover_sim.human.agent`) owns one of each and is their only writer: a
primitive reads them through the agent's read-only view
(`handover_sim.human.primitives.base.AgentView`) and returns a `Command` that the agent
applies. `Press` is an immutable value, replaced whole; the others are mutable records
(slots: a typo'd attribute is an error, not a new attribute).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from handover_sim.human.phase import Phase, PhaseName

__all__ = ["AimState", "GripState", "HandIntent", "MotionState", "Press", "Progress", "TouchClock", "TrialRecord",
           "Waypoint"]

#: A waypoint of the hand's path: (grasp-centre target, wrist angles, speed m/s).
Waypoint = tuple[np.ndarray, np.ndarray, float]


def _zeros() -> np.ndarray:
    return np.zeros(3)


def _identity() -> np.ndarray:
    return np.eye(3)


@dataclass(slots=True)
class HandIntent:
    """The command being formed (`HandCommand` is a copy of it each update)."""

    #: The arm's impedance target: where the grasp centre is driven (world, m).
    target: np.ndarray = field(default_factory=_zeros)
    #: Wrist angles of the target (yaw, pitch, roll; rad).
    rpy: np.ndarray = field(default_factory=_zeros)
    #: Pad actuator forces (thumb, index, middle; N, negative opens); written in place.
    pads: np.ndarray = field(default_factory=_zeros)


@dataclass(slots=True)
class AimState:
    """Where the person believes the object is (`handover_sim.human.aim`)."""

    #: The aim pose: the announced pose plus the aim error, replaced by the felt pose.
    pos: np.ndarray = field(default_factory=_zeros)
    xmat: np.ndarray = field(default_factory=_identity)
    #: Where the object was last felt (None until touched).
    felt_pos: np.ndarray | None = None
    felt_xmat: np.ndarray | None = None
    #: The object pose in this update's sense (re-aimed at when groping finds nothing).
    sensed_pos: np.ndarray = field(default_factory=_zeros)
    sensed_xmat: np.ndarray = field(default_factory=_identity)
    #: Sideways groping offset accumulated by pad bumps in this primitive (m).
    grope_shift: np.ndarray = field(default_factory=_zeros)
    #: After the pause, draw back by the pre-grasp clearance before re-aiming.
    back_off: bool = False


@dataclass(slots=True)
class MotionState:
    """Where the target is moving (`handover_sim.human.motion`)."""

    #: The remaining path of a transport (replaced, never edited in place).
    waypoints: tuple[Waypoint, ...] = ()
    #: The goal of the current straight move (approach, rise, retreat, grasp slide; m).
    goal: np.ndarray = field(default_factory=_zeros)


class Press(NamedTuple):
    """A press being regulated (`handover_sim.human.forces`): its target is
    ``base + direction * (force_n / K_h + correction)``."""

    #: Where the hand touched (m); a grasp slides it over the face.
    base: np.ndarray
    #: Unit direction of the press (world).
    direction: np.ndarray
    #: The intended force (N).
    force_n: float
    #: The slow bounded correction toward the intended force (m).
    correction: float


#: No press yet.
NO_PRESS = Press(np.zeros(3), np.zeros(3), 0.0, 0.0)


@dataclass(slots=True)
class GripState:
    """Thumb against fingers (`handover_sim.human.forces`)."""

    #: Thumb and fingers have closed on the object.
    closed: bool = False
    #: The grip force being exerted (N per side).
    force_n: float = 0.0
    #: The pads' free closing force, set when they start to close (N).
    closing_force_n: float = 0.0
    #: The pads bumped into the robot: open fully for the rest of the trial.
    wide_open: bool = False
    #: (aim xmat, object facts, draw, wanted closure m) of the last pre-shape.
    preshape_cache: tuple[Any, ...] | None = None


@dataclass(slots=True)
class TouchClock:
    """When each kind of touch was last felt (s): a touch is new after a quiet time."""

    palm_s: float = -math.inf
    pads_s: float = -math.inf
    other_s: float = -math.inf


@dataclass(slots=True)
class Progress:
    """Where the trial is in its plan of primitives."""

    #: The primitive running ("" before the first) and its occurrence (a
    #: `handover_sim.human.primitives.base.Primitive`; not imported: it imports this module).
    primitive_name: str = ""
    primitive: Any = None
    #: Its phase and when that began (s); written only by `HumanAgent.enter`.
    phase: PhaseName = Phase.NONE
    t_phase: float = 0.0
    #: The primitives still to come.
    plan: list[str] = field(default_factory=list)
    #: When the trial began and the last update (s).
    t_start: float = 0.0
    t_last: float = 0.0


@dataclass(slots=True)
class TrialRecord:
    """What the trial loop reads back."""

    #: The primitives run, in order (a repeat of the running one is not added).
    sequence: list[str] = field(default_factory=list)
    #: (time s, primitive) at each change.
    events: list[tuple[float, str]] = field(default_factory=list)
    #: The participant requested intervention (patience exceeded).
    intervention: bool = False
