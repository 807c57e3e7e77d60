"""The hand + impedance-arm model: compiles alone, steps cleanly, has the stiffness and
effective mass it claims, and keeps its names and gains when attached to a scene."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from handover_sim.human.hand import HandCommand, HumanHand
from handover_sim.human.hand_model import (
    ARM_ACTUATORS,
    FINGER_DAMPING_N_S_PER_M,
    PAD_TRAVEL_M,
    PALM_FACE_OFFSET_M,
    PALM_HALF_HEIGHT_M,
    HandParams,
    add_human_hand,
    hand_mjcf,
    joint_inertia,
)

PARAMS = HandParams(
    stiffness_n_per_m=350.0,
    damping_ratio=1.0,
    rot_stiffness_nm_per_rad=4.0,
    shoulder_pos_m=(1.1, 0.05, 1.35),
    rest_offset_m=(-0.2, 0.0, -0.45),
)


def _scene(params: HandParams = PARAMS) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.05])
    add_human_hand(spec, params)
    return spec.compile()


def _push_at_grasp(model, data, hand: HumanHand, axis: int, force_n: float) -> None:
    """A test force at the grasp centre (the wrist's rotation centre: no torque)."""
    data.qfrc_applied[:] = 0.0
    f = np.zeros(3)
    f[axis] = force_n
    mujoco.mj_applyFT(model, data, f, np.zeros(3), hand.grasp_position(), model.body("human_hand").id,
                      data.qfrc_applied)


def test_standalone_compiles_and_steps_without_warnings():
    model = mujoco.MjModel.from_xml_path(str(hand_mjcf()))
    data = mujoco.MjData(model)
    data.ctrl[model.actuator("x").id] = -0.2
    data.ctrl[model.actuator("pitch").id] = 1.2
    data.ctrl[[model.actuator(n).id for n in ("thumb", "index", "middle")]] = 5.0
    for _ in range(2000):
        mujoco.mj_step(model, data)
    assert sum(w.number for w in data.warning) == 0
    assert np.all(np.isfinite(data.qpos))
    # It went where it was told: 0.2 m along −x, pitched 1.2 rad, pads closed.
    assert data.qpos[model.jnt_qposadr[model.joint("x").id]] == pytest.approx(-0.2, abs=1e-3)
    assert data.qpos[model.jnt_qposadr[model.joint("pitch").id]] == pytest.approx(1.2, abs=1e-2)
    assert data.qpos[model.jnt_qposadr[model.joint("thumb").id]] == pytest.approx(0.085, abs=2e-3)


def test_every_element_is_named():
    model = mujoco.MjModel.from_xml_path(str(hand_mjcf()))
    for kind, count in ((mujoco.mjtObj.mjOBJ_BODY, model.nbody), (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
                        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom), (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
                        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)):
        for i in range(count):
            assert mujoco.mj_id2name(model, kind, i), (kind, i)


def test_agent_geometry_constants_match_the_model():
    model = mujoco.MjModel.from_xml_path(str(hand_mjcf()))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    palm = model.geom("palm")
    grasp = data.site_xpos[model.site("grasp").id]
    palm_face_x = data.geom_xpos[palm.id][0] - palm.size[0]
    assert palm_face_x - grasp[0] == pytest.approx(PALM_FACE_OFFSET_M, abs=1e-9)
    assert palm.size[2] == pytest.approx(PALM_HALF_HEIGHT_M)
    for pad in ("thumb", "index", "middle"):
        assert model.dof_damping[model.jnt_dofadr[model.joint(pad).id]] == pytest.approx(FINGER_DAMPING_N_S_PER_M)
        assert model.jnt_range[model.joint(pad).id][1] == pytest.approx(PAD_TRAVEL_M)


def test_attached_hand_has_participant_gains_and_prefixed_names():
    model = _scene()
    inertia = joint_inertia(model, "human_")
    for name in ARM_ACTUATORS:
        act = model.actuator("human_" + name)
        kp = PARAMS.stiffness_n_per_m if name in "xyz" else PARAMS.rot_stiffness_nm_per_rad
        assert act.gainprm[0] == pytest.approx(kp)
        assert -act.biasprm[1] == pytest.approx(kp)
        assert -act.biasprm[2] == pytest.approx(2.0 * math.sqrt(kp * inertia[name]))  # critical, ζ = 1
    # Arm base at the shoulder; the hand rests at shoulder + rest offset.
    data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    np.testing.assert_allclose(hand.rest_pos_m, np.add(PARAMS.shoulder_pos_m, PARAMS.rest_offset_m), atol=1e-12)


def test_effective_mass_is_about_one_kilogram():
    model = _scene()
    inertia = joint_inertia(model, "human_")
    for axis in "xyz":
        assert inertia[axis] == pytest.approx(1.0, abs=0.02)
    # Dynamically: a 2 N push along x (through the palm's centre of mass, so the wrist
    # does not turn) accelerates the gravity-compensated hand at F / m.
    data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    hand.reset()
    mujoco.mj_forward(model, data)
    _push_at_grasp(model, data, hand, 0, 2.0)  # test force only: the agent never applies any
    mujoco.mj_forward(model, data)
    assert 2.0 / data.qacc[model.jnt_dofadr[model.joint("human_x").id]] == pytest.approx(1.0, abs=0.02)
    # Operational-space mass Λ = (J M⁻¹ Jᵀ)⁻¹ at the grasp centre: ≈ 1 kg along x and z;
    # along y the pads (3 × 0.05 kg on their own damped slides) need not follow, 0.85 kg.
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac, None, model.site("human_grasp").id)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    lam = np.linalg.inv(jac @ np.linalg.solve(full, jac.T))
    np.testing.assert_allclose(np.diag(lam), [1.0, 0.85, 0.99], atol=0.02)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_static_stiffness_equals_kp(axis):
    model = _scene()
    data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    hand.reset()
    mujoco.mj_forward(model, data)
    p0 = hand.grasp_position()
    force = 3.0
    for _ in range(3000):
        _push_at_grasp(model, data, hand, axis, force)  # test force only
        mujoco.mj_step(model, data)
    deflection = hand.grasp_position()[axis] - p0[axis]
    assert force / deflection == pytest.approx(PARAMS.stiffness_n_per_m, rel=0.05)
    assert sum(w.number for w in data.warning) == 0


def test_apply_sets_targets_and_pad_forces():
    model = _scene()
    data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    target = hand.rest_pos_m + np.array([-0.1, 0.02, 0.05])
    hand.apply(HandCommand(target_pos_m=target, target_rpy_rad=np.array([0.1, 0.2, 0.0]),
                           pad_force_n=np.array([6.0, 3.0, 3.0])))
    for _ in range(3000):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(hand.grasp_position(), target, atol=2e-3)
    assert data.ctrl[model.actuator("human_thumb").id] == 6.0
    np.testing.assert_allclose(hand.pad_closure_m(), 0.085, atol=2e-3)


def test_contact_force_sign_on_object():
    """A box resting on the palm-up hand: the hand pushes it up with its weight."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    add_human_hand(spec, PARAMS)
    rest = np.add(PARAMS.shoulder_pos_m, PARAMS.rest_offset_m)
    # Palm up (pitch π/2): the palm face is PALM_FACE_OFFSET_M below the grasp centre.
    top = rest[2] - PALM_FACE_OFFSET_M
    body = spec.worldbody.add_body(name="object", pos=[rest[0], rest[1], top + 0.0101])
    body.add_freejoint(name="object_joint")
    body.add_geom(name="object_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.01], mass=0.2)
    model = spec.compile()
    data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    command = hand.rest_command()
    hand.apply(HandCommand(target_pos_m=command.target_pos_m, target_rpy_rad=np.array([0.0, math.pi / 2, 0.0]),
                           pad_force_n=command.pad_force_n))
    data.qpos[model.jnt_qposadr[model.joint("human_pitch").id]] = math.pi / 2
    for _ in range(1500):
        mujoco.mj_step(model, data)
    contacts = hand.contacts(hand.object_geoms("object"))
    total = sum((c.force_n for c in contacts), np.zeros(3))
    assert {c.part for c in contacts} == {"palm"}
    assert total[2] == pytest.approx(0.2 * 9.81, rel=0.02)
    sense = hand.sense("object", data.time)
    assert sense.palm_n == pytest.approx(0.2 * 9.81, rel=0.02)
    assert sense.force_on_hand_n[2] == pytest.approx(-0.2 * 9.81, rel=0.02)


def test_attaches_to_the_robot_scene_without_conflicts(pilot):
    """Integration: the hand joins ``assets/scene.xml`` (robot, table, floor) by attach."""
    scene = pytest.importorskip("handover_sim.robot.scene")
    try:
        spec = scene.scene_spec()
    except Exception as err:  # the robot scene is built in parallel
        pytest.skip(f"robot scene unavailable: {err}")
    handover = np.array([0.65, 0.0, 0.42])  # the robot's nominal TCP (start_pose.py)
    add_human_hand(spec, HandParams.from_profile(pilot["X01"], handover))
    model = spec.compile()
    data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    hand.reset()
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert sum(w.number for w in data.warning) == 0
    np.testing.assert_allclose(hand.rest_pos_m, handover + np.add(pilot["X01"].placement.shoulder_offset_m,
                                                                 pilot["X01"].placement.rest_offset_m))
    np.testing.assert_allclose(hand.grasp_position(), hand.rest_pos_m, atol=1e-3)


def test_attach_under_a_body_takes_the_scenes_options(recwarn):
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.0005
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    holder = spec.worldbody.add_body(name="room", pos=[0.0, 0.0, 0.0])
    base = add_human_hand(holder, PARAMS, scene=spec, prefix="p2_")
    model = spec.compile()
    assert base.name == "p2_base"
    assert model.opt.timestep == 0.0005 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert not [w for w in recwarn if "Attach conflict" in str(w.message)]
    HumanHand(model, mujoco.MjData(model), prefix="p2_")


def test_damping_scale_multiplies_the_arm_damping_only():
    model = _scene()
    data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    ids = [model.actuator("human_" + n).id for n in ("x", "y", "z", "yaw", "pitch", "roll")]
    before = model.actuator_biasprm[ids, 2].copy()
    command = hand.rest_command()
    hand.apply(HandCommand(target_pos_m=command.target_pos_m, target_rpy_rad=command.target_rpy_rad,
                           pad_force_n=command.pad_force_n, damping_scale=2.5))
    np.testing.assert_allclose(model.actuator_biasprm[ids[:3], 2], 2.5 * before[:3])
    np.testing.assert_array_equal(model.actuator_biasprm[ids[3:], 2], before[3:])
    hand.reset()
    np.testing.assert_allclose(model.actuator_biasprm[ids, 2], before)


def _pinch_scene(box_half_y: float = 0.02, cone: int = mujoco.mjtCone.mjCONE_ELLIPTIC):
    """The hand at rest with a free box between its pads (no gravity: it waits for the
    pads), a post at the side of the palm (for `touching_other`): the pads close on
    the box, thumb, finger and palm contacts."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.option.cone = cone
    spec.option.gravity = [0.0, 0.0, 0.0]
    add_human_hand(spec, PARAMS)
    rest = np.add(PARAMS.shoulder_pos_m, PARAMS.rest_offset_m)
    body = spec.worldbody.add_body(name="object", pos=list(rest))
    body.add_freejoint(name="object_joint")
    body.add_geom(name="object_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, box_half_y, 0.03], mass=0.2)
    # A knob reaching the palm face (PALM_FACE_OFFSET_M towards +x: the palm faces −x).
    body.add_geom(name="object_knob", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.012], pos=[0.025, 0.0, 0.0],
                  mass=0.02)
    spec.worldbody.add_geom(name="post", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.015],
                            pos=list(rest + [PALM_FACE_OFFSET_M + 0.035, 0.0, 0.0]))
    model = spec.compile()
    return model, mujoco.MjData(model)


def _touch_reference(hand: HumanHand, geoms: set[int]) -> dict[str, np.ndarray]:
    """The numpy sums over `contact_arrays` that `HumanHand.touch` replaces."""
    from handover_sim.human.hand import PART_NAMES

    a = hand.contact_arrays(geoms)
    normal = a.normal_force_n
    sums = np.bincount(a.part, weights=normal, minlength=3) if normal.size else np.zeros(3)
    pressing = normal > 0
    thumb = pressing & (a.part == PART_NAMES.index("thumb"))
    finger = pressing & (a.part == PART_NAMES.index("finger"))
    weighted = normal[:, None] * a.normal
    both = thumb | finger
    return {
        "parts": sums,
        "index": np.array([normal[a.geom == hand._index_geom].sum()]),
        "middle": np.array([normal[a.geom == hand._middle_geom].sum()]),
        "force": -a.force_n.sum(axis=0),
        "push_thumb": weighted[thumb].sum(axis=0),
        "push_finger": weighted[finger].sum(axis=0),
        "mu": np.array([a.friction[both].min() if both.any() else math.inf]),
        "counts": np.array([thumb.sum(), finger.sum(), (a.part == PART_NAMES.index("palm")).sum()], float),
    }


@pytest.mark.parametrize("cone", [mujoco.mjtCone.mjCONE_ELLIPTIC, mujoco.mjtCone.mjCONE_PYRAMIDAL])
def test_touch_is_bit_identical_to_the_numpy_sums_over_the_contacts(cone):
    """The one-pass kernel gives exactly (bit for bit) the numpy reductions it replaced,
    step after step of a pinch with up to a dozen contacts, and `sense` reports them."""
    from handover_sim.human import kernels as k

    model, data = _pinch_scene(cone=cone)
    hand = HumanHand(model, data)
    geoms = hand.object_geoms("object")
    rest = hand.rest_command()
    hand.apply(HandCommand(target_pos_m=rest.target_pos_m, target_rpy_rad=rest.target_rpy_rad,
                           pad_force_n=np.array([4.0, 3.0, 3.0])))
    seen = {"thumb": 0, "finger": 0, "palm": 0, "most": 0, "other": 0}
    for step in range(600):
        mujoco.mj_step(model, data)
        touch = hand.touch(geoms)
        ref = _touch_reference(hand, geoms)
        got = {"parts": touch[k.TOUCH_PARTS], "index": touch[[k.TOUCH_INDEX]], "middle": touch[[k.TOUCH_MIDDLE]],
               "force": touch[k.TOUCH_FORCE], "push_thumb": touch[k.TOUCH_PUSH_THUMB],
               "push_finger": touch[k.TOUCH_PUSH_FINGER], "mu": touch[[k.TOUCH_MU]], "counts": touch[k.TOUCH_COUNTS]}
        for name, value in ref.items():
            assert got[name].tobytes() == value.tobytes(), (step, name, got[name], value)
        sense = hand.sense("object", data.time, object_geoms=geoms)
        assert sense.touching_other == HumanHand.touching_other(hand, geoms)
        assert (sense.palm_n, sense.thumb_n, sense.finger_n) == tuple(ref["parts"])
        seen["thumb"] += bool(touch[15])
        seen["finger"] += bool(touch[16])
        seen["palm"] += bool(touch[17])
        seen["most"] = max(seen["most"], hand.contact_arrays(geoms).geom.size)
        seen["other"] += sense.touching_other
    # The test saw what it is meant to check: a squeeze from both sides, several contacts.
    assert seen["thumb"] > 100 and seen["finger"] > 100 and seen["palm"] > 20 and seen["most"] >= 8, seen
    assert seen["other"] > 100, seen


def test_sense_sets_every_field_like_the_constructor():
    """`sense` fills the frozen dataclass without its __init__: every field is there and
    equal to what the constructor would hold."""
    import dataclasses

    from handover_sim.human.hand import HumanSense

    model, data = _pinch_scene()
    hand = HumanHand(model, data)
    for _ in range(50):
        mujoco.mj_step(model, data)
    sense = hand.sense("object", data.time)
    fields = [f.name for f in dataclasses.fields(HumanSense)]
    assert sorted(sense.__dict__) == sorted(fields)
    rebuilt = HumanSense(**{name: getattr(sense, name) for name in fields})
    for name in fields:
        assert np.array_equal(getattr(rebuilt, name), getattr(sense, name)), name
        assert type(getattr(rebuilt, name)) is type(getattr(sense, name)), name
    with pytest.raises(dataclasses.FrozenInstanceError):
        sense.palm_n = 1.0


def test_apply_writes_clipped_targets_like_numpy():
    model, data = _pinch_scene()
    hand = HumanHand(model, data)
    rng = np.random.default_rng(3)
    for _ in range(50):
        target = hand.rest_pos_m + rng.normal(0.0, 0.5, 3)
        rpy, pads = rng.normal(0.0, 3.0, 3), rng.normal(0.0, 50.0, 3)
        hand.apply(HandCommand(target_pos_m=target, target_rpy_rad=rpy, pad_force_n=pads))
        arm = np.clip(np.concatenate([target - hand.rest_pos_m, rpy]), hand._ctrl_lo, hand._ctrl_hi)
        assert data.ctrl[hand._arm_act].tobytes() == arm.tobytes()
        assert data.ctrl[hand._pad_act].tobytes() == np.clip(pads, hand._pad_lo, hand._pad_hi).tobytes()
    hand.apply(HandCommand(target_pos_m=[0.0, 0.0, 0.0], target_rpy_rad=(0.0, 0.1, 0.0), pad_force_n=[1, 2, 3]))
    assert data.ctrl[hand._pad_act].tolist() == [1.0, 2.0, 3.0]
