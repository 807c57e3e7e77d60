"""``give_up``: past the person's patience the hand stays still and the participant
requests intervention (the agent's ``intervention`` flag)."""

from __future__ import annotations

from dataclasses import dataclass

from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Command, Primitive
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class GiveUpParams:
    """Patience: not handed the object by then → the participant requests intervention."""

    #: Time from the trial start to the intervention request (s).
    patience_s: Range


class GiveUp(Primitive):
    name = "give_up"
    Params = GiveUpParams
    trial_values = (("patience_s", "patience_s"),)
    draw_rank = 3

    def start(self, t) -> Command:
        return Command(phase=Phase.STILL)

    def step(self, t, dt, sense) -> None:
        return None
