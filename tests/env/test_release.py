"""The gymnasium environment: the checker, vector envs, seeds, and active_sensing
through the environment reproducing its protocol row."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import handover_sim.env  # noqa: F401  (registers the environments)
from handover_sim.env import ReleaseEnv, RewardConfig
from handover_sim.errors import ConfigError
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS
from tests.env.test_draw import _drawn
from handover_sim.trial.run import run_trial_row

#: A short smoke trial (3.5 s simulated, released at 1.78 s, success).
SMOKE_TRIAL = "X01/mustard_bottle/active_sensing"
#: Two light objects of the pilot draw keep the checker's trials short.
OBJECTS = ["toothbrush", "mustard_bottle"]


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def test_active_sensing_through_the_env_reproduces_its_protocol_row():
    """The env's probe motion with the agent answering active_sensing's own firm-grasp
    verdict: the protocol's row for that trial, cell for cell (times included)."""
    env = gym.make("handover_sim/Release-v0", experiment="smoke", motion="probe").unwrapped
    _, info = env.reset(options={"trial": SMOKE_TRIAL})
    assert info["trial_id"] == SMOKE_TRIAL and info["time_s"] == pytest.approx(0.001)
    decisions, total, terminated = 0, 0.0, False
    while not terminated:
        _, reward, terminated, truncated, info = env.step(int(info["method_release"]))
        decisions += 1
        total += reward
        assert not truncated
    row = env.trial_row()
    protocol = run_trial_row(env.trial.job)  # the protocol's path: Trial.run with the policy
    assert protocol["outcome"] == "success" and protocol["release_time_s"] == pytest.approx(1.78)
    differ = {k: (row[k], protocol[k]) for k in protocol
              if k not in NONDETERMINISTIC_COLUMNS and not _same(row[k], protocol[k])}
    assert differ == {}
    # A decision every 20 ms up to the release at 1.780 s (steps 1, 20, …, 1780).
    assert decisions == 1780 // 20 + 1
    assert info["outcome"] == "success" and info["outcome_class"] == "success"
    cost = RewardConfig().time_cost_per_s * row["end_time_s"]
    assert total == pytest.approx(1.0 - cost + 0.001 * RewardConfig().time_cost_per_s, abs=1e-9)


def test_check_env_passes_without_warnings():
    """Also without the checker's warnings: every observation entry has a finite, documented
    bound (an unbounded Box used to warn)."""
    import warnings

    env = ReleaseEnv(objects=OBJECTS)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []
    for key, box in env.observation_space.items():
        assert np.all(np.isfinite(box.low)) and np.all(np.isfinite(box.high)), key


def test_observations_outside_the_bounds_are_clipped_into_the_space():
    from types import SimpleNamespace

    from handover_sim.env.observation import BOUNDS, ObservationWindow, observation_space

    window = ObservationWindow(4)
    wild = SimpleNamespace(force_n=np.array([500.0, -900.0, 1.0]), time_s=1000.0, load_n=350.0,
                           position_m=np.array([3.0, -5.0, 0.4]), velocity_mps=np.array([0.0, 9.0, -9.0]),
                           desired_velocity_mps=np.array([0.05, 0.0, -0.05]),
                           hand_position_m=np.array([0.5, 7.0, 0.3]))
    window.watch(SimpleNamespace(**(vars(wild) | {"time_s": 0.0})))  # contact 1000 s before
    obs = window.observe(wild)
    assert observation_space(4).contains(obs)
    assert obs["force_window_n"][-1].tolist() == [200.0, -200.0, 1.0]
    assert obs["load_n"][0] == 200.0 and obs["tcp_position_m"].tolist()[:2] == [2.0, -2.0]
    assert obs["tcp_velocity_mps"].tolist() == [0.0, 2.0, -2.0]
    assert obs["hand_position_m"][1] == 2.0 and obs["time_since_contact_s"][0] == BOUNDS["time_since_contact_s"][1]


def test_check_env_passes_for_the_probe_variant():
    env = gym.make("handover_sim/ReleaseProbe-v0", objects=OBJECTS).unwrapped
    assert isinstance(env.action_space, gym.spaces.Dict)
    assert env.action_space["probe_m"].high[0] == pytest.approx(0.02)  # the planner's ±2 cm
    check_env(env, skip_render_check=True)


def test_two_environments_step_in_an_async_vector_env():
    make = lambda: gym.make("handover_sim/Release-v0", objects=OBJECTS, motion="hold")  # noqa: E731
    envs = gym.vector.AsyncVectorEnv([make, make])
    try:
        obs, info = envs.reset(seed=[3, 4])
        assert obs["force_window_n"].shape == (2, 25, 3)
        assert list(info["trial_id"]) == [f"{p}/{o}/force_thr/seed={s}" for s, (p, o) in
                                           zip((3, 4), (_drawn(3), _drawn(4)))]
        for _ in range(5):
            obs, reward, terminated, truncated, info = envs.step(np.array([0, 0]))
        # Five decisions after the first at 1 ms: at 20, 40, … 100 ms; the last cost 20 ms.
        np.testing.assert_allclose(info["time_s"], [0.1, 0.1])
        np.testing.assert_allclose(reward, [-0.02 * 0.02] * 2)
        assert not terminated.any() and not truncated.any()
        # The same seed in a plain env gives the same load L as sub-env 0.
        single = ReleaseEnv(objects=OBJECTS, motion="hold")
        first, _ = single.reset(seed=3)
        assert obs["load_n"][0, 0] == pytest.approx(first["load_n"][0])
        assert obs["load_n"][0, 0] > 0
    finally:
        envs.close()


def test_bad_settings_name_the_field():
    with pytest.raises(ConfigError, match="decision_rate_hz.*333"):
        ReleaseEnv(decision_rate_hz=333.0)
    with pytest.raises(ConfigError, match="motion"):
        ReleaseEnv(motion="wiggle")
    env = ReleaseEnv(objects=OBJECTS)
    with pytest.raises(ConfigError, match="options.trial"):
        env.reset(options={"trial": "nobody/nothing/none"})


def test_the_probe_variant_sets_the_vertical_reference_in_contact():
    """ReleaseProbe: at a decision where the robot senses contact (‖f‖ ≥ 0.5 N), r_d =
    q + δ e_z with the agent's δ; before it, the vision reach (not q + δ)."""
    env = gym.make("handover_sim/ReleaseProbe-v0", experiment="smoke").unwrapped
    env.reset(options={"trial": SMOKE_TRIAL})
    probe = {"release": 0, "probe_m": np.array([-0.015], dtype=np.float32)}
    reached = 0
    for _ in range(400):
        seen = env._point.observation
        _, _, terminated, _, _ = env.step(probe)
        assert not terminated
        offset = env._target - seen.position_m
        if np.linalg.norm(seen.force_n) < 0.5:
            reached += 1
            assert abs(offset[2] + 0.015) > 1e-6 or np.linalg.norm(offset[:2]) > 1e-6
            continue
        assert offset[2] == pytest.approx(-0.015, abs=1e-7)
        np.testing.assert_allclose(offset[:2], 0.0, atol=1e-12)
        break
    else:
        pytest.fail("the robot never sensed contact within 400 decisions")
    assert reached > 10  # it reached for the hand first
