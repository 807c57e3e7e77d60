"""``touch_from_below``: the palm turned up under the object, its raised edge pushing up
with a small preload, for a while, then lowering away."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover_sim.human.aim import UP
from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Command, Primitive, Then, press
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

    def __init__(self, view) -> None:
        super().__init__(view)
        #: The upward preload of this occurrence (N).
        self.preload_n = 0.0

    @classmethod
    def prepose(cls, view):
        return view.below_prepose(), view.palm_up()

    def start(self, t) -> None:
        v = self.view
        self.duration = math.inf if v.override else self.params.duration_s.draw(v.rng)
        self.preload_n = self.params.preload_n.draw(v.rng)

    def on_palm_up_touch(self, t, sense, from_above) -> Command | None:
        return press(self.view, sense, UP, self.preload_n, Phase.PRESS) if from_above else None

    def _under(self) -> np.ndarray:
        """The top of the rise: the search depth above the palm's expected contact."""
        c = self.view.constants
        return self.view.below_prepose() + np.array([0.0, 0.0, c.below_clearance_m + c.search_depth_m])

    def step(self, t, dt, sense) -> Command | None:
        v = self.view
        c = v.constants
        phase = v.phase
        if phase == Phase.PAUSED:
            return self.resume(t)
        if phase == Phase.TRANSPORT:
            return self.transport(dt, self._under, Phase.RISE)
        if phase == Phase.RISE:
            if sense.palm_n > c.contact_threshold_n:
                return press(v, sense, UP, self.preload_n, Phase.PRESS,
                             aim=(sense.object_pos_m.copy(), sense.object_xmat.copy()))
            target, rpy, there = v.moved(v.motion.goal, v.palm_up(), v.draw.approach_speed_m_per_s, dt)
            return Command(target=target, rpy=rpy, then=Then.REGROPE if there else None)
        if phase == Phase.PRESS:
            return self.keep_pressing(t, dt, sense.palm_n, -np.array([0.0, 0.0, 0.05]))
        if phase == Phase.RETREAT:
            return self.retreat(dt)
        return None
