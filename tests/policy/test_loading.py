"""Registry, load_policy (name, path, module:Class) and bad policy files."""

from __future__ import annotations

import dataclasses

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from handover_sim.robot.controller_config import ControllerConfig, pilot_tuned
from handover_sim.errors import ConfigError
from handover_sim.paths import policy_file
from handover_sim.policy import (
    ActiveSensing,
    ActiveSensingConfig,
    ForceThr,
    WeightThr,
    get,
    load_policy,
    load_policy_config,
    names,
    register,
)
from handover_sim.policy import registry
from handover_sim.policy.baselines.force_thr import ForceThrConfig


def test_builtins_registered_explicitly():
    assert names() == ("active_sensing", "force_thr", "learned_active", "learned_passive", "oracle", "weight_thr")
    assert (get("active_sensing"), get("force_thr"), get("weight_thr")) == (ActiveSensing, ForceThr, WeightThr)
    assert get("oracle").uses_ground_truth and not any(get(m).uses_ground_truth for m in
                                                        ("active_sensing", "force_thr", "weight_thr"))


def test_unknown_name_lists_valid_names():
    with pytest.raises(ConfigError) as err:
        get("activesensing")
    assert "activesensing" in str(err.value)
    for name in ("active_sensing", "force_thr", "weight_thr"):
        assert name in str(err.value)
    with pytest.raises(ConfigError, match="force_thr"):
        load_policy("nope")


@pytest.mark.parametrize("name", ["active_sensing", "force_thr", "weight_thr"])
def test_shipped_files_equal_defaults_and_paper(name):
    """The shipped TOMLs hold the paper's values and our start values (= the dataclass defaults), with
    the controller tuned on the pilot, the same for every method."""
    cls, cfg = load_policy_config(name)
    assert cfg == cls.config_class()
    assert cfg.controller == pilot_tuned()
    assert replace(cfg.controller, position_gain_per_s=8.0, velocity_damping_per_s=30.0) == ControllerConfig()
    assert load_policy(policy_file(name)).config == cfg  # by path too


def test_paper_numbers():
    cfg = load_policy_config("active_sensing")[1]
    assert (cfg.window_samples, cfg.contact_model_rate_hz, cfg.firmness_rate_hz, cfg.planner_rate_hz) == (200, 200, 50, 10)
    assert (cfg.confidence, cfg.horizon_s, cfg.n_candidates, cfg.candidate_range_m) == (0.99, 0.25, 11, 0.02)
    assert cfg.controller.reference_cutoff_hz == 10.0
    assert load_policy_config("force_thr")[1].release_force_n == 1.0
    w = load_policy_config("weight_thr")[1]
    assert (w.release_load_fraction, w.release_min_force_n) == (0.8, 0.5)


def test_user_file_by_path(tmp_path: Path):
    path = tmp_path / "mine.toml"
    path.write_text('method = "active_sensing"\nconfidence = 0.95\nwindow_samples = 100\n[controller]\nmax_velocity_mps = 0.05\n')
    policy = load_policy(str(path))
    assert isinstance(policy, ActiveSensing)
    assert policy.config.confidence == 0.95 and policy.model.window == 100
    assert policy.controller_config.max_velocity_mps == 0.05
    assert policy.planner.gains.max_velocity_mps == 0.05  # the planner predicts that controller


class MyPolicy(ForceThr):
    """A user's policy, reachable as module:Class."""


def test_module_class_spec_and_register(tmp_path: Path):
    policy = load_policy(f"{__name__}:MyPolicy")
    assert type(policy) is MyPolicy and policy.config == ForceThrConfig()
    path = tmp_path / "mine.toml"
    path.write_text(f'method = "{__name__}:MyPolicy"\nrelease_force_n = 2.0\n')
    assert load_policy(path).config.release_force_n == 2.0
    register("my_policy", MyPolicy)
    try:
        assert "my_policy" in names() and get("my_policy") is MyPolicy
        assert type(load_policy("my_policy")) is MyPolicy  # no policies/my_policy.toml: defaults
        with pytest.raises(ConfigError, match="already registered"):
            register("my_policy", ForceThr)
    finally:
        registry._REGISTRY.pop("my_policy")
    with pytest.raises(ConfigError, match="cannot import"):
        load_policy("no_such_module_xyz:Thing")
    with pytest.raises(ConfigError, match="not a handover_sim Policy"):
        load_policy("numpy:ndarray")


@pytest.mark.parametrize(
    "body, field",
    [
        ('method = "active_sensin"\n', "method"),
        ("confidence = 0.99\n", "method"),
        ('method = "active_sensing"\nwindow_samples = -5\n', "window_samples"),
        ('method = "active_sensing"\nwindow_samples = 200.5\n', "window_samples"),
        ('method = "active_sensing"\nwindow_samples = "200"\n', "window_samples"),
        ('method = "active_sensing"\nconfidence = 1.0\n', "confidence"),
        ('method = "active_sensing"\nconfidence = 0\n', "confidence"),
        ('method = "active_sensing"\nconfidense = 0.9\n', "confidense"),
        ('method = "active_sensing"\nfirmness_solver = "gurobi"\n', "firmness_solver"),
        ('method = "active_sensing"\nprior_std_nspm = [50.0]\n', "prior_std_nspm"),
        ('method = "active_sensing"\nprior_std_nspm = [50.0, -1.0]\n', "prior_std_nspm"),
        ('method = "active_sensing"\nclear_window_on_contact = 1\n', "clear_window_on_contact"),
        ('method = "active_sensing"\nhorizon_s = 0.2525\n', "horizon_s"),
        ('method = "active_sensing"\ncontact_model_rate_hz = 300.0\n', "contact_model_rate_hz"),
        ('method = "active_sensing"\n[controller]\nmax_velocity_mps = 0.0\n', "controller.max_velocity_mps"),
        ('method = "active_sensing"\n[controller]\nmax_velocity_mps = -0.1\n', "controller.max_velocity_mps"),
        ('method = "force_thr"\nrelease_force_n = -1.0\n', "release_force_n"),
        ('method = "force_thr"\ncontact_hold = "grab"\n', "contact_hold"),
        ('method = "weight_thr"\nrelease_load_fraction = 1.5\n', "release_load_fraction"),
        ('method = "weight_thr"\nrelease_check_rate_hz = 2000.0\n', "release_check_rate_hz"),
        ('method = "weight_thr"\ncontroller = 3\n', "controller"),
        ('method = "force_thr"\nrelease_force_n = true\n', "release_force_n"),
        ('method = "force_thr"\n[controller]\nposition_gain_per_s = true\n', "controller.position_gain_per_s"),
        ('method = "force_thr"\nrelease_check_rate_hz = 333.0\n', "release_check_rate_hz"),
        ('method = "weight_thr"\ndecision_rate_hz = 3.0\n', "decision_rate_hz"),
        ('method = "active_sensing"\nfirmness_rate_hz = 333.0\n', "firmness_rate_hz"),
        ('method = "active_sensing"\nplanner_rate_hz = 7.0\n', "planner_rate_hz"),
    ],
)
def test_bad_files_name_file_and_field(tmp_path: Path, body: str, field: str):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    with pytest.raises(ConfigError) as err:
        load_policy(path)
    assert err.value.file == str(path)
    assert err.value.field == field
    assert str(path) in str(err.value) and f"'{field}'" in str(err.value)


def test_unknown_controller_field_and_bad_toml(tmp_path: Path):
    path = tmp_path / "bad.toml"
    path.write_text('method = "force_thr"\n[controller]\ngain = 3\n')
    with pytest.raises(ConfigError, match="field 'controller.gain': unknown field; allowed: reference_cutoff_hz") as err:
        load_policy(path)
    assert err.value.file == str(path)
    path.write_text('method = "force_thr\n')
    with pytest.raises(ConfigError, match="invalid TOML") as err:
        load_policy(path)
    assert err.value.file == str(path)
    with pytest.raises(ConfigError, match="not found"):
        load_policy(tmp_path / "missing.toml")


def test_config_validation_without_file():
    with pytest.raises(ConfigError) as err:
        ActiveSensingConfig(confidence=1.2)
    assert err.value.field == "confidence"


def test_policy_rejects_wrong_config_type():
    with pytest.raises(TypeError):
        ActiveSensing(ForceThrConfig())
    np.testing.assert_equal(ActiveSensing().config.prior_mean_nspm, (0.0, 0.0))


def test_a_partial_controller_table_keeps_the_tuned_values(tmp_path: Path):
    from handover_sim.robot.controller_config import pilot_tuned

    path = tmp_path / "one_gain.toml"
    path.write_text('method = "force_thr"\n[controller]\nmax_velocity_mps = 0.2\n')
    _, config = load_policy_config(path)
    assert config.controller == dataclasses.replace(pilot_tuned(), max_velocity_mps=0.2)
    assert config.controller.velocity_damping_per_s == 100.0  # tuned, not the start value 30


def test_shipped_policies_resolve_to_the_tuned_controller():
    from handover_sim.robot.controller_config import pilot_tuned

    for name in ("active_sensing", "force_thr", "weight_thr"):
        assert load_policy_config(name)[1].controller == pilot_tuned(), name
