"""ForceThr and WeightThr: thresholds exactly at their definitions; reach and hold."""

from __future__ import annotations

import numpy as np
import pytest

from handover_sim.policy import ForceThr, ForceThrConfig, WeightThr, WeightThrConfig, load_policy

from policy.world import Q0, observation


def first_release(policy, forces, load=5.0):
    """Step through a force trace (one sample per 1 ms); index of the first release or None."""
    policy.reset(load, observation(0.0, np.zeros(3), load=load))
    for k, f in enumerate(forces):
        if policy.step(observation(k * 1e-3, f, load=load)).release:
            return k
    return None


def ramp_then(value, direction, n_before=50):
    """Below-threshold samples, then the given magnitude along ``direction``."""
    d = np.asarray(direction, float)
    return [0.3 * d] * n_before + [value * d] * 5


@pytest.mark.parametrize("direction", [(0, 0, 1), (0, -1, 0), (-1, 0, 0), (0, 0, -1)])
def test_force_thr_strictly_above_one_newton_in_any_direction(direction):
    policy = load_policy("force_thr")
    assert first_release(policy, ramp_then(np.nextafter(1.0, 0.0), direction)) is None
    assert first_release(policy, ramp_then(1.0, direction)) is None  # paper: "exceeds 1 N"
    assert first_release(policy, ramp_then(np.nextafter(1.0, 2.0), direction)) == 50
    assert first_release(policy, ramp_then(1.2, direction)) == 50


def test_force_thr_uses_the_norm():
    policy = load_policy("force_thr")
    assert first_release(policy, [np.array([0.6, 0.6, 0.6])] * 5) == 0  # ‖f‖ = 1.04 N
    assert first_release(policy, [np.array([0.57, 0.57, 0.57])] * 5) is None  # ‖f‖ = 0.987 N


@pytest.mark.parametrize("load, threshold", [(5.0, 4.0), (10.0, 8.0), (0.3, 0.5), (0.625, 0.5)])
def test_weight_thr_at_max_of_point8_load_and_half_newton(load, threshold):
    policy = load_policy("weight_thr")
    up = (0.0, 0.0, 1.0)
    assert first_release(policy, ramp_then(np.nextafter(threshold, 0.0), up), load) is None
    assert first_release(policy, ramp_then(threshold, up), load) == 50  # "≥"
    assert first_release(policy, ramp_then(threshold + 1e-9, up), load) == 50


def test_weight_thr_ignores_lateral_and_downward_force():
    policy = load_policy("weight_thr")
    assert first_release(policy, [np.array([9.0, 9.0, -9.0])] * 20) is None
    assert policy.diagnostics().release_threshold_n == pytest.approx(4.0)


def test_release_is_latched():
    policy = load_policy("force_thr")
    trace = [np.zeros(3)] * 3 + [np.array([0.0, 0.0, 2.0])] + [np.zeros(3)] * 3
    policy.reset(5.0, observation(0.0, np.zeros(3)))
    released = [policy.step(observation(k * 1e-3, f)).release for k, f in enumerate(trace)]
    assert released == [False, False, False, True, True, True, True]


@pytest.mark.parametrize("cls", [ForceThr, WeightThr])
def test_reach_with_vision_then_latch_q_on_contact(cls):
    policy = cls()
    p = Q0 + np.array([0.1, -0.05, 0.02])
    policy.reset(5.0, observation(0.0, np.zeros(3)))
    # No contact: r_d = p.
    a = policy.step(observation(0.0, np.array([0.0, 0.4, 0.0]), p=p))
    np.testing.assert_allclose(a.reference_m, p)
    # Contact (‖f‖ = 0.5 N ≥ 0.5 N, below both release thresholds) at the next 10 Hz decision.
    touch = np.array([0.0, 0.3, 0.4])
    q1 = Q0 + np.array([0.01, 0.0, 0.0])
    a = policy.step(observation(0.05, touch, q=q1, p=p))
    np.testing.assert_allclose(a.reference_m, p)  # not a decision step yet
    a = policy.step(observation(0.1, touch, q=q1, p=p))
    np.testing.assert_allclose(a.reference_m, q1)
    # Still in contact, the robot was pushed: the latched q is kept.
    a = policy.step(observation(0.2, touch, q=q1 + 0.01, p=p))
    np.testing.assert_allclose(a.reference_m, q1)
    assert policy.diagnostics().in_contact
    # Contact lost: back to the hand.
    a = policy.step(observation(0.3, np.zeros(3), q=q1, p=p))
    np.testing.assert_allclose(a.reference_m, p)


def test_follow_mode_rereads_q():
    policy = ForceThr(ForceThrConfig(contact_hold="follow"))
    touch = np.array([0.0, 0.0, 0.6])
    policy.reset(5.0, observation(0.0, np.zeros(3)))
    policy.step(observation(0.0, touch, q=Q0))
    a = policy.step(observation(0.1, touch, q=Q0 + 0.01))
    np.testing.assert_allclose(a.reference_m, Q0 + 0.01)


def test_missing_camera_estimate_keeps_target():
    policy = WeightThr(WeightThrConfig())
    policy.reset(5.0, observation(0.0, np.zeros(3), q=Q0))
    a = policy.step(observation(0.0, np.zeros(3), p=np.full(3, np.nan)))
    np.testing.assert_allclose(a.reference_m, Q0)


@pytest.mark.parametrize("cls", [ForceThr, WeightThr])
def test_vision_reach_brings_the_receivers_part_to_the_hand(cls):
    policy = cls()
    p, offset = Q0 + np.array([0.1, 0.0, -0.05]), np.array([0.0, 0.0, 0.06])
    policy.reset(5.0, observation(0.0, np.zeros(3)))
    a = policy.step(observation(0.0, np.zeros(3), p=p, offset=offset))
    np.testing.assert_allclose(a.reference_m, p + offset)
