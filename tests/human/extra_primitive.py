"""A behaviour primitive defined outside the package, for the registry test: ``knock``,
the flat palm pressed into the object's front face with its own force for a while,
then drawn back. One class, registered with one `register` call; its parameters have
defaults, so no content file needs a ``[knock]`` section."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover_sim.human.aim import INTO_FACE
from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Primitive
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

    def __init__(self, agent) -> None:
        super().__init__(agent)
        self.force_n = 0.0

    def start(self, t) -> None:
        self.force_n = self.params.force_n.draw(self.agent.rng)
        self.duration = self.params.duration_s.draw(self.agent.rng)

    def on_palm_face(self, t, sense) -> None:
        self.agent.press(t, sense, INTO_FACE, self.force_n, Phase.PRESS)

    def step(self, t, dt, sense) -> None:
        a = self.agent
        if a.phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.PAUSED):
            a.approach(t, dt, sense)
        elif a.phase == Phase.PRESS:
            a.regulate_press(sense.palm_n, dt)
            if t - a.t_phase >= self.duration:
                a.goal = a.target + np.array([0.1, 0.0, 0.0])
                a.enter(Phase.RETREAT, t)
        elif a.phase == Phase.RETREAT and a.move(a.goal, a.rpy, a.draw.reach_speed_m_per_s, dt):
            a.next_primitive(t)


assert math.isfinite(KnockParams().force_n.lo)
