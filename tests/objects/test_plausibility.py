"""Bad and physically absurd objects are refused at load (objects/spec.py,
objects/plausibility.py), each with one ConfigError naming file, object and field."""

from __future__ import annotations

import pytest

from handover_sim.errors import ConfigError
from handover_sim.objects import get_object
from handover_sim.objects.plausibility import DENSITY_RANGE_KG_M3, FRICTION_RANGE, MIN_THICKNESS_M

from .conftest import MINIMAL_OBJECT

CYLINDER_OBJECT = """
[[object]]
name = "test_can"
source = "test"
weight_class = "medium"
mass_kg = 0.3
size_m = [0.06, 0.06, 0.1]
friction = 0.4

[object.grasp]
width_m = 0.06
z_min_m = 0.06
z_max_m = 0.09
tcp_in_object_m = [0.0, 0.0, 0.075]
approach = "-y"

[object.human_grasp]
z_m = [0.0, 0.05]

[[object.part]]
name = "body"
type = "cylinder"
radius_m = 0.03
length_m = 0.1
pos_m = [0.0, 0.0, 0.05]
mass_fraction = 1.0
"""


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


CASES = [
    # non-finite numbers: named as such, on their own field
    (MINIMAL_OBJECT, "friction = 0.5", "friction = inf", "friction", "finite"),
    (MINIMAL_OBJECT, "friction = 0.5", "friction = nan", "friction", "finite"),
    (MINIMAL_OBJECT, 'approach = "-y"', 'approach = "-y"\nyaw_deg = nan', "grasp.yaw_deg", "finite"),
    (MINIMAL_OBJECT, 'approach = "-y"', 'approach = "-y"\nyaw_deg = inf', "grasp.yaw_deg", "finite"),
    (MINIMAL_OBJECT, "size_m = [0.03, 0.04, 0.1]", "size_m = [0.03, nan, 0.1]", "size_m", "finite"),
    (MINIMAL_OBJECT, "mass_kg = 0.05", "mass_kg = nan", "mass_kg", "finite"),
    (MINIMAL_OBJECT, "tcp_in_object_m = [0.0, 0.0, 0.075]", "tcp_in_object_m = [0.0, nan, 0.075]",
     "grasp.tcp_in_object_m", "finite"),
    (MINIMAL_OBJECT, "pos_m = [0.0, 0.0, 0.025]", "pos_m = [0.0, nan, 0.025]", "part[lower].pos_m", "finite"),
    (MINIMAL_OBJECT, 'pos_m = [0.0, 0.0, 0.025]', 'pos_m = [0.0, 0.0, 0.025]\nquat = [1.0, nan, 0.0, 0.0]',
     "part[lower].quat", "finite"),
    (MINIMAL_OBJECT, "[object.human_grasp]", "[object.contact]\ntorsional_friction_m = nan\n[object.human_grasp]",
     "contact.torsional_friction_m", "finite"),
    (MINIMAL_OBJECT, "[object.human_grasp]", "[object.contact]\nsolref = [0.01, nan]\n[object.human_grasp]",
     "contact.solref", "finite"),
    (CYLINDER_OBJECT, "radius_m = 0.03", "radius_m = nan", "part[body].radius_m", "finite"),
    (MINIMAL_OBJECT, "[object.human_grasp]", "[object.contact]\ncondim = 4.0\n[object.human_grasp]", "contact.condim",
     "expected one of"),
    # missing and unknown fields: named once
    (MINIMAL_OBJECT, 'source = "test"\n', "", "source", "missing"),
    (MINIMAL_OBJECT, 'source = "test"', 'source = "test"\ncolour = "red"', "colour", "unknown field"),
    (MINIMAL_OBJECT, "width_m = 0.03", "width_m = 0.03\ngrip = 1", "grasp.grip", "unknown field"),
    (MINIMAL_OBJECT, "width_m = 0.03\n", "", "grasp.width_m", "missing"),
    (MINIMAL_OBJECT, "mass_fraction = 0.6", "mass_fraction = 0.6\ncolor = 1", "part[lower].color", "unknown field"),
    # physically absurd: refused by the plausibility checks
    (MINIMAL_OBJECT, 'weight_class = "light"\nmass_kg = 0.05', 'weight_class = "heavy"\nmass_kg = 1e6', "mass_kg", "density"),
    (MINIMAL_OBJECT, 'weight_class = "light"\nmass_kg = 0.05', 'weight_class = "heavy"\nmass_kg = 1e30', "mass_kg",
     "density"),
    (MINIMAL_OBJECT, "mass_kg = 0.05", "mass_kg = 1e-9", "mass_kg", "density"),
    (MINIMAL_OBJECT, "friction = 0.5", "friction = 1e6", "friction", "physical range"),
    (MINIMAL_OBJECT, "friction = 0.5", "friction = 0.001", "friction", "physical range"),
    (MINIMAL_OBJECT, "[object.human_grasp]", "[object.contact]\ntorsional_friction_m = 3.0\n[object.human_grasp]",
     "contact.torsional_friction_m", "above"),
    (MINIMAL_OBJECT, "width_m = 0.03", "width_m = 0.05", "grasp.width_m", "wide along the closing axis"),
]


@pytest.mark.parametrize("template,old,new,field,words", CASES, ids=[f"{c[3]}:{c[2][:30]}" for c in CASES])
def test_bad_object_names_file_object_and_field_once(template, old, new, field, words, write_toml):
    path = write_toml(_edit(template, old, new))
    with pytest.raises(ConfigError) as info:
        get_object(path)
    err = info.value
    assert err.file == str(path.resolve())
    assert err.field == field, str(err)
    assert words in err.message, str(err)
    assert str(err).count(field.split(".")[-1].split("]")[-1] or field) == 1, str(err)


def test_wide_object_with_narrow_grasp_is_refused(write_toml):
    """A 0.20 m wide object held at grasp.width_m = 0.05."""
    text = CYLINDER_OBJECT.replace("radius_m = 0.03", "radius_m = 0.1").replace(
        "size_m = [0.06, 0.06, 0.1]", "size_m = [0.2, 0.2, 0.1]").replace("width_m = 0.06", "width_m = 0.05")
    with pytest.raises(ConfigError, match=r"0\.2000 m wide") as info:
        get_object(write_toml(text))
    assert info.value.field == "grasp.width_m"


def test_a_1_micrometre_thin_part_is_refused(write_toml):
    text = _edit(MINIMAL_OBJECT, "size_m = [0.03, 0.04, 0.05]\npos_m = [0.0, 0.0, 0.025]",
                 "size_m = [0.03, 0.000001, 0.05]\npos_m = [0.0, 0.0, 0.025]")
    with pytest.raises(ConfigError, match="thin") as info:
        get_object(write_toml(text))
    assert info.value.field == "part[lower]"


def test_the_valid_templates_load(write_toml):
    assert get_object(write_toml(MINIMAL_OBJECT)).name == "test_block"
    assert get_object(write_toml(CYLINDER_OBJECT, "can.toml")).name == "test_can"


def test_catalogue_lies_inside_every_bound():
    from handover_sim.objects import load_catalog
    from handover_sim.objects.plausibility import _volume_and_thickness

    for obj in load_catalog().values():
        assert FRICTION_RANGE[0] <= obj.friction <= FRICTION_RANGE[1], obj.name
        for part in obj.parts:
            volume, thickness = _volume_and_thickness(part)
            assert thickness >= MIN_THICKNESS_M, (obj.name, part.name)
            density = obj.mass_kg * part.mass_fraction / volume
            assert DENSITY_RANGE_KG_M3[0] <= density <= DENSITY_RANGE_KG_M3[1], (obj.name, part.name)


def test_a_receiver_band_reaching_into_the_pads_band_is_refused(write_toml):
    """The hold check passed, and every trial had the hand and the fingers on the same
    part of the object."""
    text = CYLINDER_OBJECT.replace("z_m = [0.0, 0.05]", "z_m = [0.0, 0.08]")
    with pytest.raises(ConfigError, match=r"receiver's region \(z 0…0\.08 m\) overlaps the pads' \(grasp z_min_m … "
                                          r"z_max_m = 0\.06…0\.09 m") as info:
        get_object(write_toml(text))
    assert info.value.field == "human_grasp.z_max_m"
    # touching bands are fine
    assert get_object(write_toml(CYLINDER_OBJECT.replace("z_m = [0.0, 0.05]", "z_m = [0.0, 0.06]"), "b.toml"))


def test_no_catalogue_object_has_its_receiver_region_on_the_pads():
    from handover_sim.objects import load_catalog
    from handover_sim.objects.plausibility import _check_regions_apart

    catalogue = load_catalog()
    assert len(catalogue) == 30
    for obj in catalogue.values():
        _check_regions_apart(obj)
