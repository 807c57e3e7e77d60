"""``lateral_push``: the flat palm pressing horizontally on the object's face toward the
person, for a while, then drawing back."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover_sim.human.aim import INTO_FACE
from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Command, Primitive, press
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

    def __init__(self, view) -> None:
        super().__init__(view)
        #: The push force of this occurrence (N).
        self.push_n = 0.0

    def start(self, t) -> None:
        v = self.view
        self.duration = math.inf if v.override else self.params.duration_s.draw(v.rng)
        self.push_n = self.params.force_n.draw(v.rng)

    def on_palm_face(self, t, sense) -> Command:
        return press(self.view, sense, INTO_FACE, self.push_n, Phase.PRESS)

    def step(self, t, dt, sense) -> Command | None:
        v = self.view
        phase = v.phase
        if phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.PAUSED):
            return self.approach(t, dt, sense)
        if phase == Phase.PRESS:
            return self.keep_pressing(t, dt, sense.palm_n, np.array([v.constants.pregrasp_clearance_m, 0.0, 0.0]))
        if phase == Phase.RETREAT:
            return self.retreat(dt)
        return None
