"""``lateral_push``: the flat palm pressing horizontally on the object's face toward the
person, for a while, then drawing back."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover_sim.human.aim import INTO_FACE
from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Primitive
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class LateralPushParams:
    """Flat palm pressing horizontally on the object's side facing the human."""

    #: Horizontal push once in contact (N).
    force_n: Range
    #: Time spent pushing before moving on (s).
    duration_s: Range


class LateralPush(Primitive):
    name = "lateral_push"
    released_during = "a lateral push"
    Params = LateralPushParams
    override_plan = ("lateral_push",)
    opens_pads = transports = faces_front = True

    def __init__(self, agent) -> None:
        super().__init__(agent)
        #: The push force of this occurrence (N).
        self.push_n = 0.0

    def start(self, t) -> None:
        a = self.agent
        self.duration = math.inf if a.override else self.params.duration_s.draw(a.rng)
        self.push_n = self.params.force_n.draw(a.rng)

    def on_palm_face(self, t, sense) -> None:
        self.agent.press(t, sense, INTO_FACE, self.push_n, Phase.PRESS)

    def step(self, t, dt, sense) -> None:
        a = self.agent
        if a.phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.PAUSED):
            a.approach(t, dt, sense)
            return
        if a.phase == Phase.PRESS:
            a.regulate_press(sense.palm_n, dt)
            if t - a.t_phase >= self.duration:
                a.goal = a.target + np.array([a.c.pregrasp_clearance_m, 0.0, 0.0])
                a.enter(Phase.RETREAT, t)
        elif a.phase == Phase.RETREAT:
            if a.move(a.goal, a.rpy, a.draw.reach_speed_m_per_s, dt):
                a.next_primitive(t)
