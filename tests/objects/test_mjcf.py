"""MuJoCo bodies of catalogue objects (handover_sim/objects/mjcf.py)."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from handover_sim.objects import add_object_body, geometry, get_object, load_catalog, object_spec
from handover_sim.objects.mjcf import COLLISION_GROUP, VISUAL_GROUP

CATALOG = load_catalog()
#: Object at rest after 1 s on the floor: speed below 1 mm/s (and 0.01 rad/s).
REST_SPEED = 1e-3


def _warnings(data: mujoco.MjData) -> dict[str, int]:
    return {mujoco.mjtWarning(i).name: int(data.warning[i].number) for i in range(len(data.warning)) if data.warning[i].number}


@pytest.mark.parametrize("name", list(CATALOG))
def test_object_compiles_steps_1_s_on_the_floor_and_comes_to_rest(name):
    obj = CATALOG[name]
    model = object_spec(obj).compile()
    data = mujoco.MjData(model)
    for _ in range(int(round(1.0 / model.opt.timestep))):
        mujoco.mj_step(model, data)
    assert _warnings(data) == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert np.linalg.norm(data.qvel[:3]) < REST_SPEED and np.linalg.norm(data.qvel[3:]) < 10 * REST_SPEED
    w, x, y, z = data.qpos[3:7]
    tilt_deg = np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))  # angle of the object's z from up
    body = model.body("object").id
    vertices = geometry.visual_mesh(obj).vertices @ data.xmat[body].reshape(3, 3).T + data.xpos[body]
    assert -0.0005 < vertices[:, 2].min() < 0.0005  # resting on the floor, sunk < 0.5 mm
    if name == "banana":  # stands on a capsule end with its COM outside: topples and lies, as the real one
        assert tilt_deg > 45
    else:
        assert tilt_deg < 0.1 and abs(data.qpos[2]) < 0.0005  # stays standing, sunk < 0.5 mm


def test_body_carries_the_catalogue_mass_properties_and_contact_settings():
    obj = CATALOG["power_drill"]
    model = object_spec(obj).compile()
    body = model.body("object")
    assert body.mass[0] == pytest.approx(obj.mass_kg)
    np.testing.assert_allclose(body.ipos, geometry.mass_properties(obj).com, atol=1e-12)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, body.iquat)
    rot = rot.reshape(3, 3)
    np.testing.assert_allclose(rot @ np.diag(body.inertia) @ rot.T, geometry.mass_properties(obj).inertia, rtol=1e-6, atol=1e-12)
    assert model.joint("object_freejoint").type[0] == mujoco.mjtJoint.mjJNT_FREE
    for part in obj.parts:
        geom = model.geom(f"object_{part.name}")
        assert geom.priority[0] == 1 and geom.condim[0] == obj.contact.condim
        assert geom.group[0] == COLLISION_GROUP and geom.contype[0] == 1 and geom.conaffinity[0] == 1
        np.testing.assert_allclose(geom.friction, obj.mujoco_friction)
    visual = model.geom("object_visual")
    assert visual.group[0] == VISUAL_GROUP and visual.contype[0] == 0 and visual.conaffinity[0] == 0


def test_body_frame_is_the_object_frame():
    """Geom AABBs in the compiled model reproduce size_m with the origin at the lowest point."""
    for name in ("mug", "power_drill", "pitcher_base"):  # box and cylinder AABBs are exact
        obj = CATALOG[name]
        model = object_spec(obj).compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != model.body("object").id or model.geom_group[g] != COLLISION_GROUP:
                continue
            centre, half = model.geom_aabb[g][:3], model.geom_aabb[g][3:]
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half + centre
            world = corners @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
            lo, hi = np.minimum(lo, world.min(axis=0)), np.maximum(hi, world.max(axis=0))
        assert lo[2] == pytest.approx(0.0, abs=1e-6), name
        np.testing.assert_allclose(hi - lo, obj.size_m, atol=1e-6)


def test_two_objects_with_prefixes_share_one_spec_and_round_trip_through_xml():
    spec = mujoco.MjSpec()
    add_object_body(spec.worldbody, CATALOG["mug"], pos=(0.0, 0.0, 0.0), name_prefix="left")
    add_object_body(spec.worldbody, CATALOG["mug"], pos=(0.3, 0.0, 0.0), quat=(0.0, 0.0, 0.0, 1.0), name_prefix="right")
    model = spec.compile()
    assert model.body("left").id != model.body("right").id
    assert model.geom("right_handle_bar").id >= 0 and model.joint("left_freejoint").id >= 0
    assert model.nmesh == 2
    again = mujoco.MjModel.from_xml_string(spec.to_xml())
    assert again.ngeom == model.ngeom and again.nbody == model.nbody


def _squeeze_drop_mm(obj, force_n: float, *, seconds: float = 0.5) -> float:
    """Object held in the air between two µ = 1 pads pushed together with ``force_n`` each.

    Returns how far it sank in ``seconds`` (mm). MuJoCo's default solver options
    (pyramidal cone), 1 ms step, pads 8 × 18 × 20 mm at the TCP.
    """
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    add_object_body(spec.worldbody, obj, pos=(0.0, 0.0, 0.5), visual=False)
    tcp = np.array(obj.grasp.tcp_in_object_m) + [0.0, 0.0, 0.5]
    half = [0.004, 0.009, min(0.01, (obj.grasp.z_max_m - obj.grasp.z_min_m) / 2)]
    for sign, side in ((-1, "a"), (1, "b")):
        pad = spec.worldbody.add_body(name=f"pad_{side}", pos=list(tcp + [sign * (obj.grasp.width_m / 2 + half[0] + 5e-4), 0, 0]))
        pad.add_joint(name=f"slide_{side}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0], damping=5.0)
        pad.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=half, friction=[1.0, 0.005, 0.0001], mass=0.05)
        spec.add_actuator(target=f"slide_{side}", trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[-sign, 0, 0, 0, 0, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    data.ctrl[:] = force_n
    start = data.qpos[2]
    for _ in range(int(round(seconds / model.opt.timestep))):
        mujoco.mj_step(model, data)
    assert _warnings(data) == {}
    return (start - data.qpos[2]) * 1e3


@pytest.mark.parametrize("name", ["pill_box", "drink_can", "sugar_box", "bleach_cleanser"])
def test_the_objects_own_friction_governs_the_grip_against_grippy_pads(name):
    """m g / (2 µ_object) per pad is the boundary: 0.7 × slips, 2 × holds — with µ_pad = 1.

    Without priority MuJoCo would use µ = 1 (the larger), and 0.7 × would hold; the
    control case with the object's priority removed shows the test can tell.
    Measured: 0.7 × sinks 550-820 mm in 0.5 s, 2 × 0.6-1.2 mm, the control 3-17 mm.
    """
    obj = CATALOG[name]
    f_min = obj.min_grip_force_n()
    assert _squeeze_drop_mm(obj, 0.7 * f_min) > 300.0
    assert _squeeze_drop_mm(obj, 2.0 * f_min) < 3.0  # soft-contact creep only
    no_priority = replace(obj, contact=replace(obj.contact, priority=0))
    assert _squeeze_drop_mm(no_priority, 0.7 * f_min) < 25.0


def test_a_users_object_file_builds_a_body(write_toml):
    from .conftest import MINIMAL_OBJECT

    obj = get_object(str(write_toml(MINIMAL_OBJECT)))
    model = object_spec(obj).compile()
    assert [model.geom(i).name for i in range(model.ngeom)] == ["floor", "object_lower", "object_upper", "object_visual"]


def test_mesh_part_sits_where_its_vertices_say(write_toml):
    """A convex-hull part (a wedge) keeps its place: MuJoCo re-centres mesh assets internally."""
    path = write_toml("""
        [[object]]
        name = "wedge"
        source = "test"
        weight_class = "light"
        mass_kg = 0.08
        size_m = [0.04, 0.06, 0.05]
        friction = 0.5
        [object.grasp]
        width_m = 0.032  # the wedge's width along x at the TCP height
        z_min_m = 0.005
        z_max_m = 0.02
        tcp_in_object_m = [0.01, 0.0, 0.01]
        approach = "-y"
        [object.human_grasp]
        z_m = [0.025, 0.05]  # above the pads' band (an overlap is refused)
        [[object.part]]
        name = "wedge"
        type = "mesh"
        vertices_m = [[-0.01, -0.03, 0.0], [0.03, -0.03, 0.0], [-0.01, 0.03, 0.0],
                      [0.03, 0.03, 0.0], [-0.01, -0.03, 0.05], [-0.01, 0.03, 0.05]]
        mass_fraction = 1.0
    """)
    obj = get_object(str(path))
    # triangle (-0.01, 0), (0.03, 0), (-0.01, 0.05) in x-z extruded along y: centroid of the triangle
    np.testing.assert_allclose(geometry.mass_properties(obj).com, [(-0.01 + 0.03 - 0.01) / 3, 0.0, 0.05 / 3], atol=1e-9)
    model = object_spec(obj).compile()
    data = mujoco.MjData(model)
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert _warnings(data) == {}
    geom = model.geom("object_wedge")
    world = model.mesh_vert[model.mesh_vertadr[geom.dataid[0]] : model.mesh_vertadr[geom.dataid[0]] + model.mesh_vertnum[geom.dataid[0]]]
    world = world @ data.geom_xmat[geom.id].reshape(3, 3).T + data.geom_xpos[geom.id]
    body = model.body("object").id
    local = (world - data.xpos[body]) @ data.xmat[body].reshape(3, 3)
    np.testing.assert_allclose(local.min(axis=0), [-0.01, -0.03, 0.0], atol=1e-6)
    np.testing.assert_allclose(local.max(axis=0), [0.03, 0.03, 0.05], atol=1e-6)
    assert abs(data.qpos[2]) < 0.0005 and np.linalg.norm(data.qvel) < REST_SPEED
