"""Which trial a reset names (handover_sim/env/draw.py): a seed's participant × object
draw and the trial seed of a paired experiment with that master seed."""

from __future__ import annotations

import numpy as np

from handover_sim.env import ReleaseEnv
from handover_sim.env.draw import DRAW_TAG
from handover_sim.experiment.plan import trial_seed

#: Two light objects of the pilot draw.
OBJECTS = ["toothbrush", "mustard_bottle"]


def _drawn(seed: int) -> tuple[str, str]:
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(DRAW_TAG,)))
    participants = ("X01", "X02", "X03", "X04")
    return participants[int(rng.integers(4))], OBJECTS[int(rng.integers(2))]


def test_a_seed_names_one_trial():
    env = ReleaseEnv(objects=OBJECTS)
    obs_a, info_a = env.reset(seed=11)
    obs_b, info_b = env.reset(seed=11)
    participant, obj = info_a["trial_id"].split("/")[:2]
    assert (participant, obj) == _drawn(11)
    assert info_a["trial_id"] == info_b["trial_id"] == f"{participant}/{obj}/active_sensing/seed=11"
    assert info_a["seed"] == trial_seed(11, participant, obj, None) == env.trial.job.seed
    _, info_c = env.reset(seed=12)
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
    assert info_c["seed"] != info_a["seed"]
