"""Experiment-file settings (handover_sim/experiment/protocol.py, plan.py):
`[robot]`, `[sensing.*]`, `[policy.<method>]`, `pairing`, `--set` overrides, and that
the trial job carries them to the rig."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.plan import plan, plan_jobs, trial_seed
from handover_sim.experiment.protocol import experiment_from_table, load_experiment
from handover_sim.robot.settings import RobotSettings
from handover_sim.sensing.config import SensingConfig
from handover_sim.trial.fingerprint import job_fingerprints, settings_of
from handover_sim.trial.loop import Trial

BASE = {"name": "t", "population": "pilot", "participants": ["X01", "X02"], "objects": ["toothbrush", "mustard_bottle"],
        "objects_per_participant": 2, "participants_per_object": 2, "methods": ["active_sensing", "force_thr"],
        "master_seed": 3}


def build(tmp_path, extra=None, overrides=None):
    return experiment_from_table({**BASE, **(extra or {})}, tmp_path / "exp.toml", overrides)


def test_defaults_are_todays_values(tmp_path):
    config = build(tmp_path)
    assert config.robot == RobotSettings() and config.sensing == SensingConfig() and config.policy == {}
    assert config.robot.gripper_latency_s == 0.75 and config.robot.wrist_reach_m == 0.75
    assert config.robot.workspace_half_extent_m == (0.15, 0.20, 0.15)
    assert config.pairing == "common"  # new files pair their methods
    for name in ("paper", "pilot", "regression", "smoke"):  # the published tables keep their draws
        assert load_experiment(name).pairing == "independent"


def test_tables_reach_the_jobs_and_the_rig(tmp_path):
    config = build(tmp_path, {"robot": {"gripper_latency_s": 0.3, "wrist_reach_m": 0.7,
                                        "workspace_half_extent_m": [0.1, 0.1, 0.1]},
                              "sensing": {"ft": {"bias_n": [0, 0, 0.5]}, "observer": {"gain_per_s": 80.0},
                                          "camera": {"latency_s": 0.1}},
                              "policy": {"force_thr": {"release_force_n": 2.0}}})
    assert config.sensing.ft.bias_n == (0.0, 0.0, 0.5) and config.sensing.ft.noise_force_n == (0.05, 0.05, 0.1)
    jobs = plan_jobs(config)
    force = next(j for j in jobs if j.spec.method == "force_thr")
    active = next(j for j in jobs if j.spec.method == "active_sensing")
    assert force.policy_config.release_force_n == 2.0 and force.policy_overrides == {"release_force_n": 2.0}
    assert active.policy_overrides == {}
    assert settings_of(force) == {"robot": {"gripper_latency_s": 0.3, "wrist_reach_m": 0.7,
                                            "workspace_half_extent_m": [0.1, 0.1, 0.1]},
                                  "sensing": {"ft": {"bias_n": [0.0, 0.0, 0.5]}, "observer": {"gain_per_s": 80.0},
                                              "camera": {"latency_s": 0.1}},
                                  "policy": {"force_thr": {"release_force_n": 2.0}}}
    trial = Trial(force)
    assert trial.rig.gripper.release_latency_s == 0.3
    assert trial.rig.sensing.observer.gain_per_s == 80.0 and trial.rig.observer.gain == 80.0
    trial.setup()
    assert trial.rig.limits.reach_m == 0.7
    centre = trial.settings.start_pose.center_m
    assert list(trial.rig.limits.box_hi_m - centre) == pytest.approx([0.1, 0.1, 0.1])


def test_set_overrides_apply_before_validation_and_errors_name_the_key(tmp_path):
    config = build(tmp_path, overrides={"robot.gripper_latency_s": 1.0, "policy.force_thr.release_force_n": 3.0,
                                        "sensing.ft.drift_n_per_s": [0, 0, 0.1], "pairing": "independent"})
    assert config.robot.gripper_latency_s == 1.0 and config.policy == {"force_thr": {"release_force_n": 3.0}}
    assert config.sensing.ft.drift_n_per_s == (0.0, 0.0, 0.1) and config.pairing == "independent"
    for key, value in (("robot.gripper_latency_s", "x"), ("sensing.ft.dropout_rate_hz", -1.0),
                       ("policy.force_thr.release_force_n", "high"), ("policy.force_thr.bogus", 1.0),
                       ("pairing", "mixed"), ("trial.max_duration_s", 0)):
        with pytest.raises(ConfigError) as err:
            build(tmp_path, overrides={key: value})
        assert err.value.field == f"--set {key}", (key, str(err.value))


@pytest.mark.parametrize("extra, field, words", [
    ({"policy": {"weight_thr": {"release_force_n": 1.0}}}, "policy.weight_thr", "does not run"),
    ({"policy": {"force_thr": {"release_force_n": "x"}}}, "policy.force_thr.release_force_n", "finite number"),
    ({"policy": {"force_thr": {"nonsense": 1}}}, "policy.force_thr.nonsense", "allowed"),
    ({"policy": {"force_thr": {"method": "weight_thr"}}}, "policy.force_thr.method", "cannot be overridden"),
    ({"robot": {"gripper_latency_s": -0.1}}, "robot.gripper_latency_s", "in [0, 5] s"),
    ({"robot": {"workspace_half_extent_m": [0.1, 0.1]}}, "robot.workspace_half_extent_m", "3 values"),
    ({"sensing": {"ft": {"saturation_n": -1}}}, "sensing.ft.saturation_n", "in [0, 2000] N"),
])
def test_bad_settings_name_the_experiment_file_and_field(tmp_path, extra, field, words):
    with pytest.raises(ConfigError) as err:
        build(tmp_path, extra)
    assert err.value.field == field and words in err.value.message
    assert err.value.file == str(tmp_path / "exp.toml")


def test_pairing_common_shares_the_seed_across_methods_independent_does_not(tmp_path):
    common = plan(build(tmp_path))
    by_cell = {}
    for spec in common:
        by_cell.setdefault((spec.participant, spec.object), set()).add(spec.seed)
    assert all(len(seeds) == 1 for seeds in by_cell.values()) and len(by_cell) == 4
    independent = plan(build(tmp_path, {"pairing": "independent"}))
    for spec in independent:  # today's seeds, unchanged
        assert spec.seed == trial_seed(3, spec.participant, spec.object, spec.method)
    assert len({s.seed for s in independent}) == len(independent)


def test_fingerprint_names_each_component(tmp_path):
    jobs = plan_jobs(build(tmp_path))
    job = jobs[0]
    whole, parts = job_fingerprints(job)
    assert job_fingerprints(job) == (whole, parts)  # deterministic
    changed = dataclasses.replace(job, spec=dataclasses.replace(job.spec, robot=RobotSettings(gripper_latency_s=0.5)))
    other, other_parts = job_fingerprints(changed)
    assert other != whole
    assert [k for k in parts if parts[k] != other_parts[k]] == ["robot"]


def test_an_operational_box_under_trial_still_works_as_a_robot_setting(tmp_path):
    """Experiment files written before [robot] existed keep their meaning."""
    from handover_sim.experiment.protocol import load_experiment

    base = (Path(__file__).parents[2] / "experiments" / "smoke.toml").read_text()
    old = tmp_path / "old.toml"
    old.write_text(base + "workspace_half_extent_m = [0.1, 0.2, 0.1]\n")  # under [trial], the file's last table
    assert load_experiment(old).robot.workspace_half_extent_m == (0.1, 0.2, 0.1)
    both = tmp_path / "both.toml"
    both.write_text(base + "workspace_half_extent_m = [0.1, 0.2, 0.1]\n[robot]\nworkspace_half_extent_m = [0.1, 0.1, 0.1]\n")
    with pytest.raises(ConfigError, match="given twice"):
        load_experiment(both)


#: `--set` magnitudes no robot or sensor has (issue 26): each refused with its range.
IMPLAUSIBLE = [
    ("robot.gripper_latency_s", 1e300, "[0, 5] s"), ("robot.wrist_reach_m", 1e6, "[0.3, 0.855] m"),
    ("robot.wrist_reach_m", 1e-6, "[0.3, 0.855] m"), ("robot.workspace_half_extent_m", [1e6, 1e6, 1e6], "[0.01, 0.5] m"),
    ("sensing.observer.gain_per_s", 1e9, "[1, 1000] 1/s"), ("sensing.ft.dropout_rate_hz", 1e9, "[0, 100] 1/s"),
    ("sensing.ft.dropout_s", 1e9, "[0, 10] s"), ("sensing.ft.latency_s", 100, "[0, 1] s"),
    ("sensing.ft.latency_s", 1e7, "[0, 1] s"), ("sensing.ft.saturation_n", 1e-9, "0 (no saturation) or in [5, 2000] N"),
    ("sensing.ft.noise_force_n", [1e9, 0, 0], "[0, 5] N on each axis"),
    ("sensing.ft.bias_n", [1e308, 0, 0], "[-50, 50] N on each axis"), ("sensing.camera.rate_hz", 1e9, "[0.5, 1000] Hz"),
    ("sensing.camera.latency_s", 1e7, "[0, 2] s"), ("sensing.load_window_s", 1e9, "[0.001, 5] s"),
    ("sensing.load_window_s", 1e4, "[0.001, 5] s"), ("trial.max_duration_s", 1e-9, "[0.01, 600]"),
    ("trial.wall_limit_s", 0.0, "[0.1, 86400]"),
]


@pytest.mark.parametrize("key, value, allowed", IMPLAUSIBLE, ids=[f"{k}={v}" for k, v, _ in IMPLAUSIBLE])
def test_implausible_settings_are_refused_with_their_range(key, value, allowed):
    with pytest.raises(ConfigError) as err:
        load_experiment("smoke", {key: value})
    assert err.value.field == f"--set {key}" and allowed in err.value.message and ", got " in err.value.message


def test_every_value_the_shipped_experiments_and_sweeps_use_is_in_range():
    from handover_sim import paths
    from handover_sim.experiment.sweep import load_sweep

    for file in sorted(paths.EXPERIMENTS.glob("*.toml")):
        if "axis" not in file.read_text():
            load_experiment(file)
            continue
        sweep = load_sweep(file)
        for axis in sweep.axes:
            if axis.key.split(".")[0] in ("robot", "sensing", "trial"):
                for value in axis.values:
                    load_experiment(sweep.experiment, {**sweep.overrides, axis.key: value})
