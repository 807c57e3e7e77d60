"""``upward_pull``: in a grasp, the target lifted so the hand pulls up on the object with
a multiple of its expected weight, held, then lowered."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Command, Primitive, Then
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class UpwardPullParams:
    """After a grasp, move the target up: by ``lift_m`` or to pull with
    max(``load_ratio`` × L, ``min_force_n``)."""

    #: Pull force as a multiple of the expected object weight L (dimensionless).
    load_ratio: Range
    #: Smallest pull force (N): a light object is lifted perceptibly, not by a ratio.
    min_force_n: Range
    #: Minimum target lift (m).
    lift_m: Range
    #: Time to raise (and later lower) the target (s).
    rise_time_s: Range
    #: Time the pull is held before relaxing (s).
    hold_s: Range


class UpwardPull(Primitive):
    name = "upward_pull"
    released_during = "a pull"
    Params = UpwardPullParams
    override_plan = ("firm_grasp", "upward_pull")
    trial_values = (("pull_load_ratio", "load_ratio"), ("pull_lift_m", "lift_m"), ("pull_min_force_n", "min_force_n"))
    draw_rank = 2

    def __init__(self, view) -> None:
        super().__init__(view)
        #: Time to raise / lower the target (s).
        self.rise_s = 0.0
        #: Where the hand held the object when the pull began (world, m).
        self.pull_base = np.zeros(3)
        #: Intended pull force (N), first-guess lift (m), its correction and the lift now (m).
        self.pull_n = 0.0
        self.lift0 = 0.0
        self.lift_correction = 0.0
        self.lift = 0.0

    def start(self, t) -> Command:
        v, d = self.view, self.view.draw
        self.rise_s = self.params.rise_time_s.draw(v.rng)
        self.duration = math.inf if v.override else self.params.hold_s.draw(v.rng)
        self.pull_base = v.hand.target.copy()
        self.pull_n = max(d.pull_load_ratio * d.weight_estimate_n, d.pull_min_force_n)
        # First guess of the lift for the pull force; the regulation corrects it.
        self.lift0 = max(d.pull_lift_m, self.pull_n / v.stiffness_n_per_m)
        self.lift_correction = 0.0
        return Command(phase=Phase.RISE)

    def step(self, t, dt, sense) -> None:
        """Lift the target so the hand pulls with ``pull_load_ratio`` × the expected
        weight (at least ``pull_min_force_n``): a first-guess lift, slowly corrected by
        the felt pull (the robot yields under the pull, so a fixed lift would pull less)."""
        v = self.view
        c = v.constants
        phase = v.phase
        s = min(1.0, (t - v.t_phase) / max(self.rise_s, 1e-6))
        if phase in (Phase.RISE, Phase.PULL):
            wanted = self.pull_n * (s if phase == Phase.RISE else 1.0)
            pulled = -float(sense.force_on_hand_n[2])
            self.lift_correction += (wanted - pulled) / v.stiffness_n_per_m * dt / max(c.force_regulation_time_s, 1e-6)
            base_lift = self.lift0 * (s if phase == Phase.RISE else 1.0)
            lift = float(np.clip(base_lift + self.lift_correction, 0.0, c.pull_lift_max_m))
            self.lift_correction = lift - base_lift
            self.lift = lift
            target = self.pull_base + np.array([0.0, 0.0, lift])
            if phase == Phase.RISE and s >= 1.0:
                return Command(target=target, phase=Phase.PULL)
            if phase == Phase.PULL and t - v.t_phase >= self.duration:
                return Command(target=target, phase=Phase.LOWER)
            return Command(target=target)
        if phase == Phase.LOWER:
            target = self.pull_base + np.array([0.0, 0.0, self.lift * (1.0 - s)])
            return Command(target=target, then=Then.NEXT if s >= 1.0 else None)
        return None
