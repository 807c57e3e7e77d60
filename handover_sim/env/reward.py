"""The environment's reward: the trial's outcome at its end, a time cost meanwhile.

    outcome class       when (the trial's `TrialResult`)                    default
    success             released, firm at the let-go, not dropped           +1.0
    premature_release   released without a firm grasp, not dropped          -1.0
    drop                released and the object fell within the settle time -1.0
    no_release          the cap, or the object knocked out before a release -0.5
    intervention        the participant gave up before a release            -1.0
    sim_error           the simulation diverged                              0.0
    time cost           per simulated second, every step                    -0.02 / s

None of these numbers is from the paper (it scores success rates only): a failed
release is as bad as a give-up, a release never made costs half of that (the object
stays with the robot, nobody is hurt), and the time cost makes a 25 s wait cost half a
success, so the agent is not paid for waiting out the cap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from handover_sim.config import check
from handover_sim.trial.result import TrialResult

__all__ = ["OUTCOME_CLASSES", "RewardConfig", "outcome_class"]

OUTCOME_CLASSES = ("success", "premature_release", "drop", "no_release", "intervention", "sim_error")


def outcome_class(result: TrialResult) -> str:
    """The reward's class of a finished trial (table in the module docstring)."""
    if result.outcome == "sim_error":
        return "sim_error"
    if result.outcome == "success":
        return "success"
    if result.outcome == "premature_release":
        return "drop" if result.dropped else "premature_release"
    return "intervention" if result.intervention else "no_release"


@dataclass(frozen=True, kw_only=True)
class RewardConfig:
    """Reward per outcome class at the trial's end, and the time cost meanwhile."""

    #: Released, firm at the let-go, not dropped.
    success: float = 1.0
    #: Released without a firm grasp (not dropped).
    premature_release: float = -1.0
    #: Released, and the object fell.
    drop: float = -1.0
    #: No release by the cap (or the object knocked out before any release).
    no_release: float = -0.5
    #: The participant gave up before a release.
    intervention: float = -1.0
    #: The simulation diverged.
    sim_error: float = 0.0
    #: Cost per simulated second (≥ 0), charged at every step for the time it covered.
    time_cost_per_s: float = 0.02

    def __post_init__(self) -> None:
        for name in (*OUTCOME_CLASSES, "time_cost_per_s"):
            value = getattr(self, name)
            check(isinstance(value, (int, float)) and math.isfinite(value), name, f"must be a finite number, got {value!r}")
        check(self.time_cost_per_s >= 0, "time_cost_per_s", f"must be ≥ 0 per s, got {self.time_cost_per_s}")

    def terminal(self, result: TrialResult) -> float:
        """The reward for the trial's outcome."""
        return float(getattr(self, outcome_class(result)))

    def time_cost(self, seconds: float) -> float:
        return -self.time_cost_per_s * seconds
