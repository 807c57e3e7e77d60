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

One instance runs one occurrence of the primitive: ``start`` draws its values (the
agent's ``rng``, in a fixed order: part of the trial's result) and ``step`` advances
it; touches during its approach are handed to ``on_palm_face`` / ``on_palm_up_touch``.
It drives the hand only through the agent's motion and force methods
(`handover_sim.human.motion`, `handover_sim.human.forces`) and moves between its phases
(`handover_sim.human.phase.Phase`) with the agent's ``enter`` (the phase is read-only).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from handover_sim.human.aim import INTO_FACE, PALM_FORWARD
from handover_sim.human.phase import Phase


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

    def __init__(self, agent: Any) -> None:
        #: The `HumanAgent` this occurrence runs in.
        self.agent = agent
        #: How long the primitive's steady part lasts (s); ∞ when a trial is restricted.
        self.duration = math.inf

    @property
    def params(self) -> Any:
        """This participant's parameters of the primitive (its ``Params``)."""
        return self.agent.profile.params[self.name]

    @classmethod
    def prepose(cls, agent: Any) -> tuple[np.ndarray, np.ndarray]:
        """Pre-pose (grasp-centre target, wrist angles) the hand transports to."""
        return agent.front_prepose(), PALM_FORWARD.copy()

    def start(self, t: float) -> None:
        """Begin at ``t``: draw this occurrence's values; may set the agent's phase."""

    def step(self, t: float, dt: float, sense: Any) -> None:
        """Advance to ``t`` (``dt`` since the last step) given the human's ``sense``."""
        raise NotImplementedError

    def on_palm_face(self, t: float, sense: Any) -> None:
        """The palm touched the object's front face (``faces_front`` primitives)."""
        self.agent.press(t, sense, INTO_FACE, self.agent.c.palm_touch_force_n, Phase.PRESS)

    def on_palm_up_touch(self, t: float, sense: Any, from_above: bool) -> bool:
        """The upturned palm touched the object (``from_above``: pressed down on it);
        True when handled, False to pause and re-aim."""
        return False

    def next(self) -> str:
        """The primitive that follows when the plan is done."""
        return "hold"


def pull_or_hold(agent: Any) -> str:
    """After a still grasp: an upward pull with the person's ``p_pull``, else another
    hold (always a hold when the trial is restricted to ``firm_grasp``)."""
    if agent.override == "firm_grasp":
        return "hold"
    return "upward_pull" if agent.rng.random() < agent.profile.tendencies.p_pull else "hold"
