"""Part meshes and mass properties (handover_sim/objects/geometry.py)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import trimesh

from handover_sim.objects import get_object, load_catalog
from handover_sim.objects import geometry
from handover_sim.objects.mjcf import _GEOM_TYPES, mujoco_size

#: Objects whose reference COM/inertia come from a different model of the same parts:
#: - banana: the reference inertia is not that of its capsules; MuJoCo's exact capsule
#:   inertia for the same parts agrees with trimesh to 0.1 % and differs from the
#:   reference by −6 / −8 / +22 % (ixx, iyy, izz); the COM agrees to 0.05 mm.
#: - mug, pitcher_base: the concave shells are tubes of 16 wall boxes + a bottom disc
#:   with the tube's mass split by volume; the reference split its "cylinder_shell"
#:   differently (its mug COM implies ~10 % of the shell in the 6 mm bottom, the volume
#:   gives 25 %): COM 4.4 mm lower, inertia −8 … +10 %.
REFERENCE_MODEL_DIFFERS = {"banana", "mug", "pitcher_base"}
#: Tolerances against the reference CSV for the other 27 objects: facets (64 per
#: cylinder) cost 0.16 % of a cylinder's axial inertia, the CSV rounds to 4 digits.
COM_TOL_M = 0.0005
INERTIA_REL_TOL = 0.01


@pytest.fixture(scope="module")
def catalog():
    return load_catalog()


def test_part_meshes_are_watertight_convex_and_inside_the_bounding_box(catalog):
    for name, obj in catalog.items():
        lo, hi = obj.aabb_m()
        for part, mesh in zip(obj.parts, geometry.part_meshes(obj)):
            assert mesh.is_watertight and mesh.is_volume, (name, part.name)
            assert mesh.volume == pytest.approx(mesh.convex_hull.volume, rel=1e-9), (name, part.name)
            assert np.all(mesh.bounds[0] >= lo - 1e-9) and np.all(mesh.bounds[1] <= hi + 1e-9), (name, part.name)


def test_total_mass_is_the_catalogue_mass(catalog):
    for name, obj in catalog.items():
        props = geometry.mass_properties(obj)
        assert props.mass_kg == pytest.approx(obj.mass_kg, rel=1e-12), name
        assert sum(props.part_masses_kg) == pytest.approx(obj.mass_kg, rel=1e-12), name


def test_inertia_is_symmetric_positive_definite_and_physical(catalog):
    for name, obj in catalog.items():
        inertia = geometry.mass_properties(obj).inertia
        assert np.allclose(inertia, inertia.T, atol=1e-15), name
        moments = np.linalg.eigvalsh(inertia)
        assert moments[0] > 0, name
        assert moments[0] + moments[1] >= moments[2] * (1 - 1e-9), name  # triangle inequality
        lo, hi = obj.aabb_m()
        assert np.all(geometry.mass_properties(obj).com > lo) and np.all(geometry.mass_properties(obj).com < hi), name


def test_mass_properties_match_mujocos_exact_primitives(catalog):
    """Independent reference: MuJoCo computes each primitive's inertia analytically."""
    for name, obj in catalog.items():
        spec = mujoco.MjSpec()
        body = spec.worldbody.add_body(name="b")
        for part in obj.parts:
            body.add_geom(
                type=_GEOM_TYPES[part.type], size=mujoco_size(part), pos=list(part.pos_m),
                quat=list(part.quat), mass=obj.mass_kg * part.mass_fraction,
            )  # fmt: skip
        model = spec.compile()
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.body_iquat[1])
        rot = rot.reshape(3, 3)
        exact = rot @ np.diag(model.body_inertia[1]) @ rot.T
        assert model.body_mass[1] == pytest.approx(obj.mass_kg, rel=1e-9), name
        assert np.abs(model.body_ipos[1] - geometry.mass_properties(obj).com).max() < 1e-5, name
        # 64 facets: a cylinder's axial inertia is 0.16 % low; allow 0.3 % of the largest moment
        assert np.abs(exact - geometry.mass_properties(obj).inertia).max() < 0.003 * np.abs(exact).max(), name


def test_mass_properties_match_the_reference_csv(catalog, reference_rows):
    for name, obj in catalog.items():
        row = reference_rows[name]
        com = np.array([float(row["com_x_m"]), float(row["com_y_m"]), float(row["com_z_m"])])
        diagonal = np.array([float(row["ixx"]), float(row["iyy"]), float(row["izz"])])
        relative = np.abs(np.diag(geometry.mass_properties(obj).inertia) / diagonal - 1)
        if name in REFERENCE_MODEL_DIFFERS:
            assert np.abs(geometry.mass_properties(obj).com - com).max() < 0.005, name
            assert relative.max() < 0.25, name
        else:
            assert np.abs(geometry.mass_properties(obj).com - com).max() < COM_TOL_M, name
            assert relative.max() < INERTIA_REL_TOL, (name, relative)


def test_rotated_offset_box_matches_the_closed_form(write_toml):
    """A box turned 30° about z and offset: I = R diag(m(b²+c²)/12, …) Rᵀ about its centre."""
    angle = math.radians(30)
    path = write_toml(f"""
        [[object]]
        name = "turned_box"
        source = "test"
        weight_class = "medium"
        mass_kg = 0.2
        size_m = [{0.1 * math.cos(angle) + 0.02 * math.sin(angle)}, {0.1 * math.sin(angle) + 0.02 * math.cos(angle)}, 0.06]
        friction = 0.5
        [object.grasp]
        width_m = {0.02 / math.sin(angle)}  # the 2 cm thick box's chord along x at 30°
        z_min_m = 0.02
        z_max_m = 0.04
        tcp_in_object_m = [0.01, 0.0, 0.03]
        approach = "-y"
        [object.human_grasp]
        z_m = [0.0, 0.02]
        [[object.part]]
        name = "box"
        type = "box"
        size_m = [0.1, 0.02, 0.06]
        pos_m = [0.01, 0.0, 0.03]
        quat = [{math.cos(angle / 2)}, 0.0, 0.0, {math.sin(angle / 2)}]
        mass_fraction = 1.0
    """)
    obj = get_object(str(path))
    m, a, b, c = 0.2, 0.1, 0.02, 0.06
    local = np.diag([m * (b**2 + c**2), m * (a**2 + c**2), m * (a**2 + b**2)]) / 12
    rot = np.array([[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0], [0, 0, 1]])
    np.testing.assert_allclose(geometry.mass_properties(obj).com, [0.01, 0.0, 0.03], atol=1e-12)
    np.testing.assert_allclose(geometry.mass_properties(obj).inertia, rot @ local @ rot.T, rtol=1e-9, atol=1e-12)


def test_pads_span_the_grasp_width_at_the_tcp(catalog):
    """The solid along the closing axis through the TCP is as wide as grasp.width_m."""
    for name, obj in catalog.items():
        width = geometry.grasp_width_from_geometry_m(obj)
        assert width == pytest.approx(obj.grasp.width_m, abs=0.0005), name  # drill: 0.3 mm (chord above the axis)


def test_human_grasp_box_lies_in_its_band_and_on_the_named_parts(catalog):
    for name, obj in catalog.items():
        centre, half = geometry.human_grasp_box(obj)
        band = obj.human_grasp
        assert np.all(half > 0), name
        assert centre[2] - half[2] >= band.z_min_m - 1e-9 and centre[2] + half[2] <= band.z_max_m + 1e-9, name
        assert np.all(half[:2] <= np.asarray(obj.size_m[:2]) / 2 + 1e-9), name
    mug_centre, mug_half = geometry.human_grasp_box(catalog["mug"])
    assert mug_centre[0] == pytest.approx(-0.054, abs=0.001) and mug_half[1] == pytest.approx(0.007)  # the handle
    drill_centre, drill_half = geometry.human_grasp_box(catalog["power_drill"])
    np.testing.assert_allclose(drill_centre, [0.0, -0.018, 0.09], atol=1e-9)  # the pistol grip
    np.testing.assert_allclose(drill_half, [0.017, 0.0235, 0.045], atol=1e-9)


def test_visual_mesh_export_covers_the_object(catalog, tmp_path):
    obj = catalog["power_drill"]
    path = geometry.export_visual_mesh(obj, tmp_path)
    assert path == tmp_path / "power_drill.stl"
    mesh = trimesh.load(path)
    np.testing.assert_allclose(mesh.bounds[1] - mesh.bounds[0], obj.size_m, atol=0.001)
    assert mesh.bounds[0][2] == pytest.approx(0.0, abs=1e-6)  # origin at the lowest point
