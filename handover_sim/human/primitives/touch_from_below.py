"""``touch_from_below``: the palm turned up under the object, its raised edge pushing up
with a small preload, for a while, then lowering away."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover_sim.human.aim import UP
from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Primitive
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class TouchFromBelowParams:
    """Palm up under the object, pushing up with a small preload."""

    #: Upward preload once in contact (N).
    preload_n: Range
    #: Time spent touching before moving on (s).
    duration_s: Range
    #: Palm tilt from level, raising its edge toward the person (rad): the object's
    #: flat bottom rests on that edge, as on fingertips, not on a level palm.
    palm_tilt_rad: Range
    #: Horizontal distance of that edge from the object's axis, toward the person (m).
    contact_offset_m: Range


class TouchFromBelow(Primitive):
    name = "touch_from_below"
    released_during = "a touch from below"
    Params = TouchFromBelowParams
    override_plan = ("touch_from_below",)
    # The palm's tilt and edge offset are a trial's: drawn once (aim geometry).
    trial_values = (("palm_tilt_rad", "palm_tilt_rad"), ("contact_offset_m", "contact_offset_m"))
    draw_rank = 4
    opens_pads = transports = True

    def __init__(self, agent) -> None:
        super().__init__(agent)
        #: The upward preload of this occurrence (N).
        self.preload_n = 0.0

    @classmethod
    def prepose(cls, agent):
        return agent.below_prepose(), agent.palm_up()

    def start(self, t) -> None:
        a = self.agent
        self.duration = math.inf if a.override else self.params.duration_s.draw(a.rng)
        self.preload_n = self.params.preload_n.draw(a.rng)

    def on_palm_up_touch(self, t, sense, from_above) -> bool:
        if from_above:
            self.agent.press(t, sense, UP, self.preload_n, Phase.PRESS)
        return from_above

    def step(self, t, dt, sense) -> None:
        a = self.agent
        c = a.c
        if a.paused(t):
            return
        if a.phase == Phase.TRANSPORT:
            if a.transport(dt):
                b = a.below_prepose()
                a.goal = b + np.array([0.0, 0.0, c.below_clearance_m + c.search_depth_m])
                a.enter(Phase.RISE, t)
            return
        if a.phase == Phase.RISE:
            if sense.palm_n > c.contact_threshold_n:
                a.aim_pos, a.aim_xmat = sense.object_pos_m.copy(), sense.object_xmat.copy()
                a.press(t, sense, UP, self.preload_n, Phase.PRESS)
            elif a.move(a.goal, a.palm_up(), a.draw.approach_speed_m_per_s, dt):
                a.regrope(t)
        elif a.phase == Phase.PRESS:
            a.regulate_press(sense.palm_n, dt)
            if t - a.t_phase >= self.duration:
                a.goal = a.target - np.array([0.0, 0.0, 0.05])
                a.enter(Phase.RETREAT, t)
        elif a.phase == Phase.RETREAT:
            if a.move(a.goal, a.rpy, a.draw.reach_speed_m_per_s, dt):
                a.next_primitive(t)
