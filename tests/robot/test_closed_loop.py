"""The discrete closed-loop step (reference filter, clipping, semi-implicit Euler)."""

from __future__ import annotations

import numpy as np
import pytest

from handover_sim.robot.closed_loop import LoopGains, closed_loop_step, desired_velocity, reference_step
from handover_sim.robot.controller_config import ControllerConfig

GAINS = LoopGains.from_controller(ControllerConfig())


def test_gains_come_from_the_controller_config():
    cfg = ControllerConfig(reference_cutoff_hz=5.0, position_gain_per_s=4.0)
    g = LoopGains.from_controller(cfg)
    assert g.alpha_per_s == pytest.approx(2 * np.pi * 5.0)
    assert (g.position_gain_per_s, g.max_velocity_mps, g.velocity_damping_per_s, g.dt_s) == (4.0, 0.1, 30.0, 0.001)


def test_desired_velocity_is_clipped_to_v_max_in_norm():
    q = np.zeros(3)
    small = desired_velocity(np.array([0.001, 0.0, -0.002]), q, GAINS)
    np.testing.assert_allclose(small, 8.0 * np.array([0.001, 0.0, -0.002]))
    big = desired_velocity(np.array([0.03, 0.0, -0.04]), q, GAINS)  # ‖k e‖ = 0.4 m/s
    np.testing.assert_allclose(big, [0.06, 0.0, -0.08])
    assert np.linalg.norm(big) == pytest.approx(0.1)
    np.testing.assert_array_equal(desired_velocity(q, q, GAINS), q)


def test_step_order_reference_first_then_u_then_v_then_q():
    r, q, v = np.array([0.0, 0.0, 0.01]), np.zeros(3), np.array([0.0, 0.0, 0.02])
    rd = np.array([0.0, 0.0, 0.02])
    inv_mass = np.linalg.inv(np.diag([2.0, 2.0, 4.0]))
    r1, q1, v1, u = closed_loop_step(r, q, v, rd, lambda u: np.array([0.0, 0.0, -10.0 * u[2]]), inv_mass, GAINS)
    dt, a = 0.001, 2 * np.pi * 10.0
    r_exp = 0.01 + dt * a * (0.02 - 0.01)
    u_exp = min(8.0 * r_exp, 0.1)
    v_exp = 0.02 + dt * (30.0 * (u_exp - 0.02) + (-10.0 * u_exp) / 4.0)
    assert r1[2] == pytest.approx(r_exp, rel=1e-14)
    assert u[2] == pytest.approx(u_exp, rel=1e-14)
    assert v1[2] == pytest.approx(v_exp, rel=1e-14)
    assert q1[2] == pytest.approx(dt * v_exp, rel=1e-14)
    np.testing.assert_array_equal(reference_step(r, rd, GAINS), r1)


def test_bad_gains_raise():
    with pytest.raises(ValueError):
        LoopGains(alpha_per_s=1.0, position_gain_per_s=1.0, max_velocity_mps=0.0, velocity_damping_per_s=1.0)
