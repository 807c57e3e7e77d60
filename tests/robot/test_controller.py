"""The controller law against numpy/MuJoCo references; controller and gripper behaviour in
the simulated scene."""

import mujoco
import numpy as np
import pytest

from handover_sim.rig.checks import payload_rig
from handover_sim.robot.controller import control_step, rotation_error
from handover_sim.sensing.config import SensingConfig


def _pad_normal_forces(rig):
    """Sum of contact normal forces on each pad (N)."""
    model, data = rig.model, rig.data
    pads = {model.geom("left_pad").id: 0.0, model.geom("right_pad").id: 0.0}
    wrench = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        for geom in (contact.geom1, contact.geom2):
            if geom in pads:
                mujoco.mj_contactForce(model, data, i, wrench)
                pads[geom] += wrench[0]
    return list(pads.values())


def test_grasp_squeezes_with_the_hands_70_newtons_per_finger():
    rig = payload_rig(1.0, sensing=SensingConfig().noise_free())
    left, right = _pad_normal_forces(rig)
    assert left == pytest.approx(70.0, rel=0.03)
    assert right == pytest.approx(70.0, rel=0.03)


def test_opening_releases_the_object_and_it_falls():
    rig = payload_rig(0.5, sensing=SensingConfig().noise_free())
    body = rig.model.body("object").id
    z0 = rig.data.xpos[body, 2]
    rig.gripper.open(rig.data, immediately=True)
    for _ in range(300):
        rig.step()
    assert sum(_pad_normal_forces(rig)) == 0.0
    assert rig.data.xpos[body, 2] < z0 - 0.2  # in free fall for ~0.3 s


def test_orientation_held_while_probing_vertically():
    rig = payload_rig(0.5, sensing=SensingConfig().noise_free())
    r0 = rig.state.rotation.copy()
    start = rig.state.position.copy()
    worst = 0.0
    for target in (start + [0, 0, 0.02], start - [0, 0, 0.02], start):
        rig.controller.set_target(target)
        for _ in range(500):
            rig.step()
            cos = (np.trace(r0.T @ rig.state.rotation) - 1) / 2
            worst = max(worst, float(np.degrees(np.arccos(np.clip(cos, -1, 1)))))
    assert worst < 0.5
    assert np.linalg.norm(rig.state.position - start) < 1e-3


def test_release_takes_effect_after_the_gripper_latency():
    rig = payload_rig(0.5, sensing=SensingConfig().noise_free())
    body = rig.model.body("object").id
    z0 = rig.data.xpos[body, 2]
    rig.gripper.open(rig.data)
    latency_steps = round(rig.gripper.release_latency_s / rig.dt)
    for _ in range(latency_steps - 5):
        rig.step()
    assert rig.gripper.release_pending
    assert min(_pad_normal_forces(rig)) == pytest.approx(70.0, rel=0.03)  # still squeezing
    assert abs(rig.data.xpos[body, 2] - z0) < 1e-3
    for _ in range(300):
        rig.step()
    assert not rig.gripper.release_pending and sum(_pad_normal_forces(rig)) == 0.0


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
        rotation_error(target, current, out)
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
        rotation_error(orientation, rotation, err)
        z = np.concatenate([damping * u, kp * err, qpos, qvel])
        tau = w @ z + c + bias
        desired, ctrl, zbuf = np.empty(3), np.empty(7), np.empty(20)
        control_step(target, reference, desired, position, orientation, rotation, qpos, qvel, w, c,
                     bias, zbuf, ctrl, filt, k, v_max, damping, kp)
        np.testing.assert_allclose(reference, ref_np, atol=1e-15)
        np.testing.assert_allclose(desired, u, atol=1e-15)
        np.testing.assert_allclose(ctrl, tau, rtol=1e-12, atol=1e-12)
