"""A behaviour primitive defined outside the package, for the registry test: ``knock``,
the flat palm pressed into the object's front face with its own force for a while,
then drawn back. One class, registered with one `register` call; its parameters have
defaults, so no content file needs a ``[knock]`` section. It reads the agent only
through its view and returns `Command`s (the protocol every primitive follows)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover_sim.human.aim import INTO_FACE
from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Command, Primitive, press
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class KnockParams:
    """Press the palm into the front face."""

    #: Press force once the palm touches (N).
    force_n: Range = Range(lo=3.0, hi=3.0)
    #: Time pressing before drawing back (s).
    duration_s: Range = Range(lo=0.6, hi=0.6)


class Knock(Primitive):
    name = "knock"
    Params = KnockParams
    override_plan = ("knock",)
    opens_pads = transports = faces_front = True

    def __init__(self, view) -> None:
        super().__init__(view)
        self.force_n = 0.0

    def start(self, t) -> None:
        self.force_n = self.params.force_n.draw(self.view.rng)
        self.duration = self.params.duration_s.draw(self.view.rng)

    def on_palm_face(self, t, sense) -> Command:
        return press(self.view, sense, INTO_FACE, self.force_n, Phase.PRESS)

    def step(self, t, dt, sense) -> Command | None:
        v = self.view
        if v.phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.PAUSED):
            return self.approach(t, dt, sense)
        if v.phase == Phase.PRESS:
            return self.keep_pressing(t, dt, sense.palm_n, np.array([0.1, 0.0, 0.0]))
        if v.phase == Phase.RETREAT:
            return self.retreat(dt)
        return None


assert math.isfinite(KnockParams().force_n.lo)
