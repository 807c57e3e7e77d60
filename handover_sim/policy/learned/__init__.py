"""Learned release baselines: a classifier on the recent force window decides the
release, on the baselines' hold (`learned_passive`) or the paper's probing motion
(`learned_active`); inference is numpy only."""

from handover_sim.policy.learned.active import LearnedActive, LearnedActiveConfig
from handover_sim.policy.learned.features import ForceWindow
from handover_sim.policy.learned.model import ReleaseModel, load_model
from handover_sim.policy.learned.passive import LearnedPassive, LearnedPassiveConfig

__all__ = ["ForceWindow", "LearnedActive", "LearnedActiveConfig", "LearnedPassive", "LearnedPassiveConfig",
           "ReleaseModel", "load_model"]
