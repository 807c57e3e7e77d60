"""The compiled dynamics refresh (`handover_sim.robot.dynamics`) against the numpy
expressions it replaced, bit for bit on random inputs and on the arm's own states."""

import platform

import mujoco
import numpy as np
import pytest

from handover_sim.robot import dynamics
from handover_sim.rig.checks import payload_rig
from handover_sim.robot.model import _inverse
from tests.robot.blas_probe import numpy_sums_like_openblas, skip_unless_openblas_order

GAIN = np.array([30.0] * 3 + [60.0] * 3)


def _jacobian(rng):
    return rng.normal(size=(6, 11))[:, 2:9] * 10.0 ** rng.uniform(-2, 1)  # a strided view, as ArmState's


def test_arm_inertia_and_nullspace_are_numpys():
    skip_unless_openblas_order()
    rng = np.random.default_rng(0)
    a, null = np.zeros((6, 6)), np.zeros((7, 7))
    for _ in range(3000):
        jac, minv_rows = _jacobian(rng), rng.normal(size=(6, 11))[:, 2:9]
        minv_jt = minv_rows.T
        dynamics.arm_inertia(jac, minv_rows, a)
        assert np.array_equal(a, jac @ minv_jt)
        lambda6, lambda_t, payload = rng.normal(size=(6, 6)), rng.normal(size=(3, 3)), rng.uniform(0, 2)
        expected6, expected_t = lambda6.copy(), lambda_t.copy()
        expected_null = np.eye(7) - jac.T @ (lambda6 @ minv_jt.T)
        for i in range(3):
            expected6[i, i] += payload
            expected_t[i, i] += payload
        dynamics.arm_nullspace(jac, minv_rows, lambda6, lambda_t, payload, null)
        assert np.array_equal(null, expected_null)
        assert np.array_equal(lambda6, expected6) and np.array_equal(lambda_t, expected_t)


def test_fold_gains_is_the_numpy_expression():
    skip_unless_openblas_order()
    rng = np.random.default_rng(1)
    w, c = np.zeros((7, 20)), np.zeros(7)
    for _ in range(3000):
        jac, lambda6 = _jacobian(rng), rng.normal(size=(6, 6))
        null, posture = rng.normal(size=(7, 7)), rng.normal(size=7)
        kn, dn, load = rng.uniform(0, 10, 3)
        dynamics.fold_gains(jac, lambda6, null, posture, GAIN, kn, dn, load, w, c)
        task = jac.T @ lambda6
        assert np.array_equal(w, np.hstack([task, -kn * null, -(task * GAIN) @ jac - dn * null]))
        assert np.array_equal(c, kn * (null @ posture) + load * jac[2])


def test_momentum_map_is_the_numpy_expression():
    skip_unless_openblas_order()
    rng = np.random.default_rng(2)
    skew, out = np.zeros((3, 3)), np.zeros((3, 7))
    for _ in range(3000):
        rotation, offset, jac = rng.normal(size=(3, 3)), rng.normal(size=3) * 0.1, _jacobian(rng)
        mass, gripper_mass = rng.uniform(0.5, 3, 2)
        dynamics.momentum_map(rotation, offset, jac, mass, gripper_mass, skew, out)
        cx, cy, cz = rotation @ offset
        expected_skew = np.array([[0.0, -cz, cy], [cz, 0.0, -cx], [-cy, cx, 0.0]])
        assert np.array_equal(out, mass * jac[:3] - gripper_mass * (expected_skew @ jac[3:]))


def test_the_refresh_on_the_arms_states_is_the_numpy_code():
    skip_unless_openblas_order()
    rig = payload_rig(0.5)
    model, data, state = rig.model, rig.data, rig.state
    rng = np.random.default_rng(3)
    jac_full, minv_jt = np.zeros((6, model.nv)), np.zeros((6, model.nv))
    for _ in range(200):
        data.qpos[state.index.qpos] += rng.normal(0.0, 0.05, 7)
        mujoco.mj_forward(model, data)
        state.refresh()
        mujoco.mj_jacSite(model, data, jac_full[:3], jac_full[3:], state.index.tcp_site)
        mujoco.mj_solveM(model, data, minv_jt, jac_full)
        jacobian, arm_minv = jac_full[:, state._dofs], minv_jt[:, state._dofs].T
        a = jacobian @ arm_minv
        lambda6 = np.linalg.inv(a)
        null = np.eye(7) - jacobian.T @ (lambda6 @ arm_minv.T)
        lambda_t = np.linalg.inv(a[:3, :3])
        for i in range(3):
            lambda6[i, i] += state.payload_mass_kg
            lambda_t[i, i] += state.payload_mass_kg
        assert np.array_equal(state.lambda6, lambda6) and np.array_equal(state.lambda_t, lambda_t)
        assert np.array_equal(state.nullspace, null)


def test_a_singular_inverse_raises_as_numpys():
    with pytest.raises(np.linalg.LinAlgError), np.errstate(invalid="ignore"):
        _inverse(np.zeros((3, 3)))
    assert np.array_equal(_inverse(np.diag([2.0, 4.0])), np.linalg.inv(np.diag([2.0, 4.0])))



def test_numpys_openblas_on_x86_64_sums_as_modelled():
    blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]
    if platform.machine() != "x86_64" or "openblas" not in blas:
        pytest.skip(f"the order is modelled on OpenBLAS on x86-64 (here {blas} on {platform.machine()})")
    assert numpy_sums_like_openblas()
