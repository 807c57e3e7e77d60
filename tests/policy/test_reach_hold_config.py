"""The reach-and-hold fields are defined once (`ReachHoldConfig`) and folding them left
every policy's fingerprint as it was.

``data/reach_hold_fingerprints_492d505.json`` was computed on commit 492d505, before the
fold: the canonical content (`handover_sim.trial.fingerprint.canonical`) of each config's
defaults, and, for the first paper-protocol job of each method, its policy config's
canonical content (without a learned model's weights) and its policy fingerprint."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from handover_sim.dataset.collectors import HoldConfig
from handover_sim.experiment.plan import plan_jobs
from handover_sim.experiment.protocol import load_experiment
from handover_sim.policy.baselines.force_thr import ForceThrConfig
from handover_sim.policy.baselines.oracle import OracleConfig
from handover_sim.policy.baselines.threshold import ReachHoldConfig
from handover_sim.policy.baselines.weight_thr import WeightThrConfig
from handover_sim.policy.learned.passive import LearnedPassiveConfig
from handover_sim.trial.fingerprint import canonical, job_fingerprints

STORED = json.loads((Path(__file__).parent / "data" / "reach_hold_fingerprints_492d505.json").read_text())
SHARED = {f.name for f in dataclasses.fields(ReachHoldConfig)}
#: Methods whose policy fingerprint depends only on their config file (not on a trained model).
_FILE_ONLY = ("force_thr", "weight_thr", "oracle")


@pytest.mark.parametrize("cls", [ForceThrConfig, WeightThrConfig, OracleConfig, HoldConfig, LearnedPassiveConfig])
def test_every_reach_and_hold_config_shares_the_one_definition(cls):
    assert issubclass(cls, ReachHoldConfig)
    own = {name for name, value in vars(cls).get("__annotations__", {}).items()}
    # A subclass may redeclare a shared field only to change its default.
    for name in own & SHARED:
        assert name == "release_check_rate_hz", f"{cls.__name__} redeclares {name}"
    with pytest.raises(Exception, match="contact_threshold_n"):
        cls(contact_threshold_n=0.0)
    with pytest.raises(Exception, match="decision_rate_hz"):
        cls(decision_rate_hz=333.0)


@pytest.mark.parametrize("cls", [ForceThrConfig, WeightThrConfig, OracleConfig, HoldConfig])
def test_default_configs_have_their_pre_fold_content(cls):
    assert canonical(cls()) == STORED["defaults"][cls.__name__]


def test_paper_jobs_policy_fingerprints_are_unchanged():
    """force_thr, weight_thr, oracle: the whole policy fingerprint as on 492d505; the
    other methods (a trained model, configs their own work may extend): the type and
    the reach-and-hold fields' content."""
    seen: dict[str, object] = {}
    for job in plan_jobs(load_experiment("paper")):
        seen.setdefault(job.spec.method, job)
    assert set(_FILE_ONLY) <= set(seen) and set(STORED["paper"]) <= set(seen)
    for method, stored in STORED["paper"].items():
        job = seen[method]
        content = canonical(job.policy_config)
        if method in _FILE_ONLY:
            assert content == stored["config"], method
            assert job_fingerprints(job)[1]["policy"] == stored["policy_fingerprint"], method
        else:
            keys = {"__type__"} | (SHARED & set(stored["config"]))
            assert {k: content.get(k) for k in keys} == {k: stored["config"][k] for k in keys}, method
