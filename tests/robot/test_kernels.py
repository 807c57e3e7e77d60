"""The compiled 1 kHz kernels against numpy/MuJoCo references on random inputs."""

import mujoco
import numpy as np
import pytest

from handover_sim.robot import kernels


def _random_rotation(rng, scale=np.pi):
    quat = np.empty(4)
    mujoco.mju_axisAngle2Quat(quat, rng.normal(size=3) / 1.0, rng.uniform(-scale, scale))
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


@pytest.mark.parametrize("scale", [1e-6, 0.05, 1.0, 3.1])
def test_rotation_error_matches_mujoco(scale):
    rng = np.random.default_rng(0)
    for _ in range(200):
        target, current = _random_rotation(rng), _random_rotation(rng)
        current = current @ _random_rotation(rng, scale) if scale < 3 else current
        rel = np.empty((3, 3))
        mujoco.mju_mulMatMatT(rel, target, current)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rel.ravel())
        expected = np.empty(3)
        mujoco.mju_quat2Vel(expected, quat, 1.0)
        out = np.empty(3)
        kernels.rotation_error(target, current, out)
        np.testing.assert_allclose(out, expected, atol=1e-9)


def test_control_step_matches_numpy():
    rng = np.random.default_rng(1)
    for _ in range(100):
        target, reference, position = rng.normal(size=(3, 3)) * 0.05
        orientation, rotation = _random_rotation(rng), _random_rotation(rng)
        qpos, qvel, c, bias = rng.normal(size=7), rng.normal(size=7), rng.normal(size=7), rng.normal(size=7)
        w = rng.normal(size=(7, 20))
        filt, k, v_max, damping, kp = 0.0628, 8.0, 0.1, 30.0, 900.0
        ref_np = reference + filt * (target - reference)
        u = k * (ref_np - position)
        if np.linalg.norm(u) > v_max:
            u *= v_max / np.linalg.norm(u)
        err = np.empty(3)
        kernels.rotation_error(orientation, rotation, err)
        z = np.concatenate([damping * u, kp * err, qpos, qvel])
        tau = w @ z + c + bias
        desired, ctrl, zbuf = np.empty(3), np.empty(7), np.empty(20)
        kernels.control_step(target, reference, desired, position, orientation, rotation, qpos, qvel, w, c,
                             bias, zbuf, ctrl, filt, k, v_max, damping, kp)
        np.testing.assert_allclose(reference, ref_np, atol=1e-15)
        np.testing.assert_allclose(desired, u, atol=1e-15)
        np.testing.assert_allclose(ctrl, tau, rtol=1e-12, atol=1e-12)


def test_sensing_kernels_match_numpy():
    rng = np.random.default_rng(2)
    raw, noise = rng.normal(size=6), rng.normal(size=6)
    bias, rotation = rng.normal(size=3), _random_rotation(rng)
    wrench, world = np.empty(6), np.empty(3)
    kernels.force_world(raw, noise, bias, rotation, wrench, world)
    np.testing.assert_allclose(wrench, raw + noise + np.r_[bias, 0, 0, 0])
    np.testing.assert_allclose(world, rotation @ (raw[:3] + noise[:3] + bias))
    force, reference, weight_dt = rng.normal(size=(3, 3))
    mmap, qvel = rng.normal(size=(3, 7)), rng.normal(size=7)
    expected_ref = reference + 0.001 * (world + force) + weight_dt
    expected_force = 50.0 * (mmap @ qvel - expected_ref)
    kernels.observer_step(world, force, reference, weight_dt, mmap, qvel, 0.001, 50.0)
    np.testing.assert_allclose(reference, expected_ref)
    np.testing.assert_allclose(force, expected_force)


def test_pairwise_sum_is_numpys_sum_bit_for_bit():
    rng = np.random.default_rng(4)
    for n in [*range(0, 300), 1000, 5000]:
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-3, 3, n)
        assert kernels._pairwise_sum(a, n) == a.sum(), n


def test_any_pair_finds_a_contact_between_two_masks_in_either_order():
    from handover_sim.robot.kernels import any_pair

    a = np.zeros(6, np.bool_)
    b = np.zeros(6, np.bool_)
    a[1], b[4] = True, True
    assert any_pair(np.array([[1, 4]], np.int32), a, b)
    assert any_pair(np.array([[0, 2], [4, 1]], np.int32), a, b)
    assert not any_pair(np.array([[1, 2], [3, 4], [1, 1]], np.int32), a, b)
    assert not any_pair(np.zeros((0, 2), np.int32), a, b)
