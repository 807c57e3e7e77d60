"""``hold``: holding still in a grasp (or, after an exploration, waiting), between pulls."""

from __future__ import annotations

import math
from dataclasses import dataclass

from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Primitive, pull_or_hold
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class HoldParams:
    """Holding still in a grasp, between pulls."""

    #: Still time before deciding whether to pull (again) (s).
    dwell_s: Range


class Hold(Primitive):
    name = "hold"
    Params = HoldParams

    def start(self, t) -> None:
        a = self.agent
        self.duration = math.inf if a.override == "firm_grasp" else self.params.dwell_s.draw(a.rng)
        a.enter(Phase.STILL, t)

    def next(self) -> str:
        return pull_or_hold(self.agent)

    def step(self, t, dt, sense) -> None:
        if t - self.agent.t_phase >= self.duration:
            self.agent.next_primitive(t)
