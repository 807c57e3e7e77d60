"""The environment's reward (handover_sim/env/reward.py): classes from the trial's outcome."""

from __future__ import annotations

import pytest

from handover_sim.env import RewardConfig
from handover_sim.env.reward import outcome_class
from handover_sim.errors import ConfigError
from handover_sim.trial.result import TrialResult


def test_the_reward_classes_follow_the_outcome():
    reward = RewardConfig(no_release=-0.25)
    assert reward.terminal(TrialResult(outcome="success")) == 1.0
    assert outcome_class(TrialResult(outcome="premature_release", dropped=True)) == "drop"
    assert outcome_class(TrialResult(outcome="premature_release", dropped=False)) == "premature_release"
    assert outcome_class(TrialResult(outcome="no_release", intervention=True)) == "intervention"
    assert reward.terminal(TrialResult(outcome="no_release")) == -0.25
    assert reward.time_cost(2.0) == pytest.approx(-0.04)
    with pytest.raises(ConfigError, match="time_cost_per_s"):
        RewardConfig(time_cost_per_s=-1.0)
