"""The phases of the human's primitives: what the hand is doing within one (the ground
truth's ``<primitive>.<phase>``). A `StrEnum`: each phase is its name as a string in
frames, recordings and events."""

from __future__ import annotations

from enum import StrEnum

__all__ = ["Phase"]


class Phase(StrEnum):
    """A primitive's phase (set only through the agent's `enter`)."""

    #: A primitive just begun, before it sets one.
    NONE = ""
    #: Moving along waypoints to the primitive's pre-pose, then the final approach.
    TRANSPORT = "transport"
    APPROACH = "approach"
    #: Stopped after an unexpected touch, before re-aiming.
    PAUSED = "paused"
    #: Pressing on the object along a direction (touch from below, lateral push, palm).
    PRESS = "press"
    #: Drawing back after a press.
    RETREAT = "retreat"
    #: Rising: under the object (touch from below), or lifting it (upward pull).
    RISE = "rise"
    #: Pulling up at the target force, then lowering back (upward pull).
    PULL = "pull"
    LOWER = "lower"
    #: The grasp: reacting to the touch, centring the pads, closing, squeezing, dwelling.
    REACT = "react"
    CENTRE = "centre"
    CLOSE = "close"
    SQUEEZE = "squeeze"
    DWELL = "dwell"
    #: Holding still (hold, give up).
    STILL = "still"
