"""The robot self-checks against their independent references (DH table, m·g,
applied test forces, the paper's planning model)."""

import numpy as np
import pytest

from handover_sim.rig import checks as robot_check
from handover_sim.robot.controller_config import pilot_tuned


def test_forward_kinematics_matches_dh_table_at_20_configurations():
    result = robot_check.check_forward_kinematics(samples=20, seed=3)
    assert result.figures["max_position_error_mm"] < 0.5
    assert result.passed, result.format()


def test_dh_table_gives_known_zero_configuration_pose():
    # At q = 0 the FR3 flange sits at (0.088, 0, 0.333 + 0.316 + 0.384 − 0.107) m,
    # pointing down; the TCP is 0.033 + 0.1034 m further down.
    flange, tcp = robot_check.dh_forward_kinematics(np.zeros(7))
    np.testing.assert_allclose(flange[:3, 3], [0.088, 0.0, 0.926], atol=1e-12)
    np.testing.assert_allclose(flange[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(tcp[:3, 3], [0.088, 0.0, 0.926 - 0.1364], atol=1e-12)


def test_ft_weighs_subtree_and_arm_holds_still():
    result = robot_check.check_load_and_drift(mass_kg=0.5, hold_s=5.0)
    assert result.figures["ft_error_pct"] < 0.5
    assert result.figures["drift_mm_over_5s"] < 1.0
    assert result.figures["warnings"] == 0
    assert result.passed, result.format()


def test_observer_converges_with_its_time_constant_and_stays_in_noise_band():
    results = robot_check.check_observer(force_n=2.0)
    assert len(results) == 4
    for result in results[:3]:
        assert result.figures["final_error_pct"] < 5.0, result.format()
        assert result.figures["time_constant_ms"] == pytest.approx(result.figures["expected_ms"], rel=0.25)
    assert results[3].passed, results[3].format()


def test_closed_loop_matches_planning_model():
    results = robot_check.check_planning_model(horizon_s=0.25)
    assert len(results) == 6
    for result in results:
        assert result.figures["rms_error_pct"] < 10.0, result.format()
    # The step is large enough to saturate at v_max without force: the clip is exercised.
    assert results[0].figures["peak_speed_mps"] > 0.09


def test_closed_loop_matches_planning_model_with_the_trials_controller():
    for result in robot_check.check_planning_model(horizon_s=0.25, controller=pilot_tuned()):
        assert result.figures["rms_error_pct"] < 10.0, result.format()


def test_every_scene_compiles_and_steps_without_warnings():
    results = robot_check.check_scenes(seconds=1.0)
    names = {r.name.split()[1] for r in results}
    assert {"fr3.xml", "scene.xml"} <= names
    for result in results:
        assert result.passed, result.format()
