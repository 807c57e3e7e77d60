"""Controller and gripper behaviour in the simulated scene."""

import mujoco
import numpy as np
import pytest

from handover_sim.robot.controller import clip_velocity
from handover_sim.robot.checks import payload_rig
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


def test_clip_velocity_scales_to_v_max_and_keeps_direction():
    u = clip_velocity(np.array([0.3, 0.0, 0.4]), 0.1)
    np.testing.assert_allclose(u, [0.06, 0.0, 0.08])
    small = np.array([0.01, 0.02, 0.0])
    assert clip_velocity(small, 0.1) is small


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
