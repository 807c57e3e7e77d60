"""Catalogue loading and validation (handover_sim/objects/catalog.py)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from handover_sim import paths
from handover_sim.errors import ConfigError
from handover_sim.objects import ObjectSpec, get_object, load_catalog

from .conftest import MINIMAL_OBJECT

#: Hand opening (Franka Hand, 2 × 0.04 m), stated here independently of the catalogue.
HAND_OPENING_M = 0.08
#: Grasp widths changed on purpose vs the reference (see the comments in catalog.toml).
CHANGED_GRASP_WIDTHS = {"adjustable_wrench", "bleach_cleanser"}


@pytest.fixture(scope="module")
def catalog() -> dict[str, ObjectSpec]:
    return load_catalog()


def test_catalogue_holds_the_30_reference_objects(catalog, reference_rows):
    assert len(catalog) == 30
    assert set(catalog) == set(reference_rows)


def test_masses_equal_the_reference_within_1_percent(catalog, reference_rows):
    for name, obj in catalog.items():
        reference = float(reference_rows[name]["mass_kg"])
        assert obj.mass_kg == pytest.approx(reference, rel=0.01), name


def test_weight_class_and_friction_follow_the_reference(catalog, reference_rows):
    for name, obj in catalog.items():
        assert obj.weight_class == reference_rows[name]["weight_class"], name
        assert obj.friction == pytest.approx(float(reference_rows[name]["friction_mu_est"])), name


def test_every_grasp_fits_the_hand_opening(catalog):
    for name, obj in catalog.items():
        assert 0 < obj.grasp.width_m < HAND_OPENING_M, name


def test_grasp_widths_follow_the_reference_except_the_documented_changes(catalog, reference_rows):
    for name, obj in catalog.items():
        reference = float(reference_rows[name]["grasp_width_m"])
        if name in CHANGED_GRASP_WIDTHS:
            assert obj.grasp.width_m != reference and abs(obj.grasp.width_m - reference) <= 0.0025, name
        else:
            assert obj.grasp.width_m == pytest.approx(reference), name


#: Objects whose TCP height is moved inside the reference band (reason in the catalogue):
#: the padlock's fingers sit low so the receiver has the upper body and shackle.
CHANGED_TCP_HEIGHTS = {"padlock": 0.0185}


def test_grasp_band_and_tcp_follow_the_reference(catalog, reference_rows):
    for name, obj in catalog.items():
        row = reference_rows[name]
        assert obj.grasp.z_min_m == pytest.approx(float(row["grasp_z_min_m"])), name
        assert obj.grasp.z_max_m == pytest.approx(float(row["grasp_z_max_m"])), name
        centre = (obj.grasp.z_min_m + obj.grasp.z_max_m) / 2
        assert obj.grasp.tcp_in_object_m[2] == pytest.approx(CHANGED_TCP_HEIGHTS.get(name, centre)), name


def test_sizes_are_within_2_5_mm_of_the_measured_dimensions(catalog, reference_rows):
    # size_m is the part model's bounding box; the measured dims differ by up to 2.5 mm (windex y)
    for name, obj in catalog.items():
        row = reference_rows[name]
        measured = [float(row["dim_x_m"]), float(row["dim_y_m"]), float(row["dim_z_m"])]
        assert obj.size_m == pytest.approx(measured, abs=0.0026), name


def test_mass_fractions_sum_to_one_in_the_file_and_after_expansion(catalog):
    with paths.object_catalog().open("rb") as handle:
        raw = tomllib.load(handle)
    for entry in raw["object"]:
        assert sum(p["mass_fraction"] for p in entry["part"]) == pytest.approx(1.0, abs=1e-9), entry["name"]
    for name, obj in catalog.items():
        assert sum(p.mass_fraction for p in obj.parts) == pytest.approx(1.0, abs=1e-9), name


def test_tube_expands_into_wall_boxes_and_a_bottom_disc(catalog):
    body = [p for p in catalog["mug"].parts if p.group == "body"]
    assert [p.type for p in body] == ["box"] * 16 + ["cylinder"]
    assert sum(p.mass_fraction for p in body) == pytest.approx(0.8)
    lo, hi = catalog["mug"].aabb_m()
    assert hi[0] == pytest.approx(0.041) and lo[1] == pytest.approx(-0.041)  # outer radius on ±x, ±y


def test_human_grasp_regions_name_existing_parts_and_lie_on_the_object(catalog):
    for name, obj in catalog.items():
        region = obj.human_grasp
        assert 0 <= region.z_min_m < region.z_max_m <= obj.size_m[2] + 1e-9, name
        assert region.sides, name
    assert catalog["mug"].human_grasp.parts == ("handle_bar", "handle_top", "handle_bottom")
    assert "+y" not in catalog["pitcher_base"].human_grasp.sides  # the handle and the gripper are there


def test_defaults_table_reaches_every_object(catalog):
    with paths.object_catalog().open("rb") as handle:
        defaults = tomllib.load(handle)["defaults"]
    for obj in catalog.values():
        assert obj.contact.condim == defaults["condim"]
        assert obj.contact.priority == defaults["priority"]
        assert obj.mujoco_friction == (obj.friction, defaults["torsional_friction_m"], defaults["rolling_friction_m"])


def test_min_grip_force_matches_the_reference(catalog, reference_rows):
    for name, obj in catalog.items():
        assert obj.min_grip_force_n() == pytest.approx(float(reference_rows[name]["min_grip_force_N"]), abs=0.01), name


def test_get_object_by_name_and_unknown_name_lists_valid_names(catalog):
    assert get_object("drink_can") == catalog["drink_can"]
    with pytest.raises(ConfigError) as err:
        get_object("teapot")
    assert "teapot" in str(err.value) and "bleach_cleanser" in str(err.value) and "large_marker" in str(err.value)


def test_users_own_file_by_path_works_like_a_name(write_toml):
    path = write_toml(MINIMAL_OBJECT)
    obj = get_object(str(path))
    assert obj.name == "test_block" and obj.mass_kg == 0.05 and obj.file == path.resolve()
    assert obj.contact.condim == load_catalog()["drink_can"].contact.condim  # inherits [defaults]
    assert obj.human_grasp.sides == ("+x", "-x", "+y", "-y")


def test_file_with_several_objects_needs_a_name(write_toml):
    second = MINIMAL_OBJECT.replace('name = "test_block"', 'name = "test_block_b"')
    path = write_toml(MINIMAL_OBJECT + second)
    assert set(load_catalog(path)) == {"test_block", "test_block_b"}
    assert get_object(f"{path}:test_block_b").name == "test_block_b"
    with pytest.raises(ConfigError, match="holds 2 objects"):
        get_object(str(path))


def test_users_defaults_override_the_catalogue_defaults(write_toml):
    obj = get_object(str(write_toml("[defaults]\ncondim = 6\n" + MINIMAL_OBJECT)))
    assert obj.contact.condim == 6


BAD_INPUTS = {
    "negative mass": (("mass_kg = 0.05", "mass_kg = -0.05"), "mass_kg"),
    "zero mass": (("mass_kg = 0.05", "mass_kg = 0.0"), "mass_kg"),
    "mass as text": (("mass_kg = 0.05", 'mass_kg = "light"'), "mass_kg"),
    "unknown part type": (('type = "box"\nsize_m = [0.03, 0.04, 0.05]\npos_m = [0.0, 0.0, 0.075]',
                           'type = "torus"\nsize_m = [0.03, 0.04, 0.05]\npos_m = [0.0, 0.0, 0.075]'), "type"),
    "grasp wider than the hand": (("width_m = 0.03", "width_m = 0.09"), "width_m"),
    "fractions sum to 0.9": (("mass_fraction = 0.4", "mass_fraction = 0.3"), "mass_fraction"),
    "missing mass": (("mass_kg = 0.05\n", ""), "mass_kg"),
    "missing grasp width": (("width_m = 0.03\n", ""), "width_m"),
    "size as a number": (("size_m = [0.03, 0.04, 0.1]", "size_m = 0.1"), "size_m"),
    "radius on a box": (("pos_m = [0.0, 0.0, 0.025]", "pos_m = [0.0, 0.0, 0.025]\nradius_m = 0.01"), "radius_m"),
    "misspelled field": (("friction = 0.5", "frictoin = 0.5"), "frictoin"),
    "size disagrees with parts": (("size_m = [0.03, 0.04, 0.1]", "size_m = [0.03, 0.04, 0.2]"), "size_m"),
    "weight class disagrees with mass": (('weight_class = "light"', 'weight_class = "heavy"'), "weight_class"),
    "bad approach side": (('approach = "-y"', 'approach = "left"'), "approach"),
    "tcp outside the band": (("tcp_in_object_m = [0.0, 0.0, 0.075]", "tcp_in_object_m = [0.0, 0.0, 0.02]"), "tcp_in_object_m"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_raises_config_error_naming_file_object_and_field(case, write_toml):
    (old, new), field = BAD_INPUTS[case]
    assert old in MINIMAL_OBJECT, "the mutation must apply to the valid file"
    text = MINIMAL_OBJECT.replace(old, new, 1)
    path = write_toml(text)
    with pytest.raises(ConfigError) as err:
        load_catalog(path)
    message = str(err.value)
    assert str(path.resolve()) in message, message
    assert "test_block" in message, message
    assert field in message, message
    assert err.value.entry == "test_block" and field in (err.value.field or ""), message


def test_the_valid_file_used_by_the_bad_input_cases_loads(write_toml):
    assert list(load_catalog(write_toml(MINIMAL_OBJECT))) == ["test_block"]


def test_invalid_toml_and_missing_file_raise_config_error(write_toml, tmp_path):
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_catalog(write_toml("[[object]\nname = 1"))
    with pytest.raises(ConfigError, match="no such object file"):
        get_object(str(tmp_path / "absent.toml"))


def test_mug_is_presented_with_its_handle_toward_the_person():
    """grasp.yaw_deg turns object and gripper together: the mug's handle (object −x)
    faces the person (world +x), and the gripper still closes across the object's x."""
    from handover_sim.robot.scene import grasp_rotations

    mug = load_catalog()["mug"]
    assert mug.grasp.yaw_deg == 90.0
    tcp, obj = grasp_rotations(mug.grasp.approach, mug.grasp.yaw_deg)
    np.testing.assert_allclose(obj @ np.array([-1.0, 0.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-12)
    # The fingers close along the TCP's y axis; it stays along the object's x axis.
    np.testing.assert_allclose(abs(float((tcp[:, 1]) @ (obj[:, 0]))), 1.0, atol=1e-12)
    # Without the turn (the drill) the same approach keeps its standard presentation.
    tcp0, obj0 = grasp_rotations("+z")
    np.testing.assert_allclose(abs(float(tcp0[:, 1] @ obj0[:, 0])), 1.0, atol=1e-12)
    # The gripper turns by at most 90°: the two-finger hand is symmetric under a half turn.
    np.testing.assert_allclose(abs(float(tcp[:, 0] @ tcp0[:, 0])), 0.0, atol=1e-12)
