"""The phases of the human's primitives: what the hand is doing within one (the ground
truth's ``<primitive>.<phase>``). Typed string values, not an `Enum`: a phase is tested
at the agent's rate many times per update, and an enum member's lookup costs ~15× a
class attribute's in CPython 3.11; frames, recordings and events keep the strings."""

from __future__ import annotations

from typing import Final, Literal

__all__ = ["PHASES", "Phase", "PhaseName"]

#: What a phase is, for type checkers.
PhaseName = Literal["", "transport", "approach", "paused", "press", "retreat", "rise", "pull", "lower", "react",
                    "centre", "close", "squeeze", "dwell", "still"]


class Phase:
    """A primitive's phases (set only through the agent's ``enter``)."""

    #: A primitive just begun, before it sets one.
    NONE: Final = ""
    #: Moving along waypoints to the primitive's pre-pose, then the final approach.
    TRANSPORT: Final = "transport"
    APPROACH: Final = "approach"
    #: Stopped after an unexpected touch, before re-aiming.
    PAUSED: Final = "paused"
    #: Pressing on the object along a direction (touch from below, lateral push, palm).
    PRESS: Final = "press"
    #: Drawing back after a press.
    RETREAT: Final = "retreat"
    #: Rising: under the object (touch from below), or lifting it (upward pull).
    RISE: Final = "rise"
    #: Pulling up at the target force, then lowering back (upward pull).
    PULL: Final = "pull"
    LOWER: Final = "lower"
    #: The grasp: reacting to the touch, centring the pads, closing, squeezing, dwelling.
    REACT: Final = "react"
    CENTRE: Final = "centre"
    CLOSE: Final = "close"
    SQUEEZE: Final = "squeeze"
    DWELL: Final = "dwell"
    #: Holding still (hold, give up).
    STILL: Final = "still"


#: Every phase.
PHASES: frozenset[str] = frozenset(value for name, value in vars(Phase).items() if name.isupper())
