"""``hold``: holding still in a grasp (or, after an exploration, waiting), between pulls."""

from __future__ import annotations

import math
from dataclasses import dataclass

from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Command, Primitive, Then, pull_or_hold
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class HoldParams:
    """Holding still in a grasp, between pulls."""

    #: Still time before deciding whether to pull (again) (s).
    dwell_s: Range


class Hold(Primitive):
    name = "hold"
    Params = HoldParams

    def start(self, t) -> Command:
        v = self.view
        self.duration = math.inf if v.override == "firm_grasp" else self.params.dwell_s.draw(v.rng)
        return Command(phase=Phase.STILL)

    def next(self) -> str:
        return pull_or_hold(self.view)

    def step(self, t, dt, sense) -> Command | None:
        return Command(then=Then.NEXT) if t - self.view.t_phase >= self.duration else None
