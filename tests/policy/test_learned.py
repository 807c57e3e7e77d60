"""The learned release methods: the classifier decides the release on the right
motion, model files are checked, and the shipped models say what they were trained on."""

from __future__ import annotations

import json

import numpy as np
import pytest

from handover_sim.dataset.collectors import ProbeCollector
from handover_sim.errors import ConfigError
from handover_sim.paths import POLICIES
from handover_sim.policy.active_sensing.policy import ActiveSensingConfig
from handover_sim.policy.learned import LearnedActive, LearnedActiveConfig, LearnedPassive, LearnedPassiveConfig
from handover_sim.policy.learned.features import FEATURE_SETS
from handover_sim.policy.learned.model import FORMAT, load_model
from handover_sim.policy.loading import load_policy_config
from tests.policy.world import run

HAND = np.array([0.5, 0.0, 0.30])


def _model_file(path, *, feature_set="force", threshold=0.5):
    """A hand-made model: p = σ(20 (mean f_z / L − 0.5)), firm once the person carries half the load."""
    k = len(FEATURE_SETS[feature_set])
    coef = [0.0] * k
    coef[0] = 20.0
    path.write_text(json.dumps({"format": FORMAT, "method": "learned_passive", "model": {
        "feature_set": feature_set, "window_s": 0.25, "mean": [0.0] * k, "scale": [1.0] * k, "coef": coef,
        "intercept": -10.0, "threshold": threshold, "horizon_s": 0.76}, "training": {"seed": 0}}))
    return str(path)


def _lift(after_s: float, fraction: float, load: float = 5.0):
    state = {"t": 0.0}

    def human(q, v):  # `world.run` asks twice per 1 ms step
        state["t"] += 0.5e-3
        return np.array([0.0, 0.0, fraction * load if state["t"] >= after_s else 0.0])
    return human


def test_learned_passive_releases_once_the_window_says_firm_and_not_on_a_touch(tmp_path):
    config = LearnedPassiveConfig(model_file=_model_file(tmp_path / "m.json"))
    released, _ = run(LearnedPassive(config), _lift(0.5, 0.8), hand_m=HAND, seconds=2.0)
    # f_z / L = 0.8 from 0.5 s: the 0.25 s mean crosses 0.5 after ~0.16 s, checked at 50 Hz.
    assert released is not None and 0.6 <= released <= 0.72
    touched, _ = run(LearnedPassive(config), _lift(0.5, 0.3), hand_m=HAND, seconds=2.0)
    assert touched is None  # 0.3 L: p = σ(−4) < 0.5 however long it lasts


def test_release_threshold_overrides_the_models(tmp_path):
    path = _model_file(tmp_path / "m.json")
    assert LearnedPassiveConfig(model_file=path).model.threshold == 0.5
    assert LearnedPassiveConfig(model_file=path, release_threshold=0.9).model.threshold == 0.9
    with pytest.raises(ConfigError, match=r"\(0, 1\)") as err:
        LearnedPassiveConfig(model_file=path, release_threshold=1.5)
    assert err.value.field == "release_threshold"


def test_a_minimum_contact_age_holds_the_release_back(tmp_path):
    """min_contact_age_s (the model file's, or the policy's override): no release before the
    robot has sensed contact that long, then the classifier decides as before."""
    path = _model_file(tmp_path / "m.json")
    assert LearnedPassiveConfig(model_file=path).model.min_contact_age_s == 0.0  # files without it: none
    config = LearnedPassiveConfig(model_file=path, min_contact_age_s=0.5)
    released, _ = run(LearnedPassive(config), _lift(0.5, 0.8), hand_m=HAND, seconds=2.0)
    # Contact from ~0.5 s; the classifier says firm from ~0.66 s, the age allows it from ~1.0 s.
    assert released is not None and 1.0 <= released <= 1.04
    table = json.loads(open(path).read())
    table["model"]["min_contact_age_s"] = 0.25
    (tmp_path / "aged.json").write_text(json.dumps(table))
    assert LearnedActiveConfig(model_file=str(tmp_path / "aged.json")).model.min_contact_age_s == 0.25
    with pytest.raises(ConfigError, match="≥ 0") as err:
        LearnedPassiveConfig(model_file=path, min_contact_age_s=-0.1)
    assert err.value.field == "min_contact_age_s"


def test_learned_active_probes_exactly_as_active_sensing_until_it_releases(tmp_path):
    path = _model_file(tmp_path / "m.json", feature_set="force_motion")
    learned = LearnedActive(LearnedActiveConfig(model_file=path))
    released, actions = run(learned, _lift(0.4, 0.8), hand_m=HAND + [0, 0, 0.002], seconds=2.0)
    probe = ProbeCollector(ActiveSensingConfig())
    never, reference = run(probe, _lift(0.4, 0.8), hand_m=HAND + [0, 0, 0.002], seconds=released + 0.5)
    assert released is not None and never is None
    n = len(actions) - 1  # up to the step before the release the two moved the same
    moved = [a.reference_m for a in actions[:n]]
    np.testing.assert_array_equal(np.array(moved), np.array([a.reference_m for a in reference[:n]]))
    assert np.ptp(np.array(moved)[:, 2]) > 1e-4  # it did probe (not a trivially still hold)


def test_model_files_are_checked(tmp_path):
    with pytest.raises(ConfigError, match="not found") as err:
        LearnedPassiveConfig(model_file=str(tmp_path / "none.json"))
    assert err.value.field == "model_file" and "none.json" in str(err.value)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": FORMAT, "model": {"feature_set": "force"}}))
    with pytest.raises(ConfigError, match="not a release-model file"):
        load_model(bad)
    wrong = tmp_path / "wrong.json"
    data = json.loads(open(_model_file(tmp_path / "ok.json")).read())
    data["model"]["coef"] = [1.0, 2.0]
    wrong.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="must hold 11 numbers") as err:
        load_model(wrong)
    assert err.value.field == "model.coef"


@pytest.mark.parametrize("method", ["learned_passive", "learned_active"])
def test_shipped_models_are_small_and_say_what_they_were_trained_on(method):
    cls, config = load_policy_config(method)
    assert cls in (LearnedPassive, LearnedActive)
    path = POLICIES / f"{method}_model.json"
    assert path.stat().st_size < 1_000_000
    training = json.loads(path.read_text())["training"]
    assert len(training["data_fingerprint"]) == 64 and isinstance(training["seed"], int)
    # Never the study draw, the pilot, the calibration draw or the sweep's cohorts.
    assert training["populations"] and all(p.startswith("train_") for p in training["populations"])
    assert training["collector"] == {"learned_passive": "hold", "learned_active": "probe"}[method]
    assert 0 < config.model.threshold < 1
    # Threshold and minimum contact age chosen in closed loop on training draws, as recorded.
    loop = training["closed_loop"]
    assert loop["population"].startswith("train_") and loop["trials"] == len(loop["grid"]) * loop["trials_per_point"]
    assert (config.model.threshold, config.model.min_contact_age_s) == (loop["chosen"]["threshold"],
                                                                        loop["chosen"]["min_contact_age_s"])


def test_learned_active_probes_with_active_sensings_file_values():
    _, active = load_policy_config("active_sensing")
    _, learned = load_policy_config("learned_active")
    assert learned.probing == active
