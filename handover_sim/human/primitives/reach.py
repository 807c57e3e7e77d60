"""``reach``: blindfolded reach toward the announced object location (the first
primitive of every trial), ended by arriving at the next primitive's pre-pose or by a
touch on the way."""

from __future__ import annotations

from dataclasses import dataclass

from handover_sim.human.primitives.base import Command, Primitive, Then
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class ReachParams:
    """Blindfolded reach toward the announced object location, corrected by touch."""

    #: Per-axis standard deviation of the aim error (m).
    error_sigma_m: Range
    #: Speed of the transport movement to the pre-grasp pose (m/s).
    speed_m_per_s: Range
    #: Speed of the final approach and of groping (m/s).
    approach_speed_m_per_s: Range


class Reach(Primitive):
    name = "reach"
    released_during = "a bump while reaching"
    Params = ReachParams
    # error_sigma_m is drawn with the aim error, first of all (handover_sim.human.plan).
    trial_values = (("reach_speed_m_per_s", "speed_m_per_s"), ("approach_speed_m_per_s", "approach_speed_m_per_s"))
    draw_rank = 0
    transports = True

    def step(self, t, dt, sense) -> Command:
        target, rpy, waypoints, done = self.view.along_path(dt)
        return Command(target=target, rpy=rpy, waypoints=waypoints, then=Then.NEXT if done else None)
