"""Shape families generated through the mesh path (objects/families.py): the committed
objects/shapes/ are what the generator writes, every family loads as a user's mesh
object (plausibility: grasp width = the mesh at the TCP), its receiver band lies below
the pad band, and the robot holds it."""

import filecmp

import pytest

from handover_sim import paths
from handover_sim.objects import get_object
from handover_sim.objects.families import DENSITY_KG_M3, FAMILIES, family_mesh, write_families
from handover_sim.objects.hold_check import hold_check

SHAPES = paths.ROOT / "objects" / "shapes"


def test_the_committed_shapes_are_what_the_generator_writes(tmp_path):
    written = write_families(tmp_path)
    assert [p.stem for p in written] == [f.name for f in FAMILIES]
    for family in FAMILIES:
        for suffix in (".toml", ".obj"):
            assert filecmp.cmp(tmp_path / f"{family.name}{suffix}", SHAPES / f"{family.name}{suffix}", shallow=False), \
                f"objects/shapes/{family.name}{suffix} is stale: python -m handover_sim.objects.families objects/shapes"


@pytest.mark.parametrize("family", FAMILIES, ids=lambda f: f.name)
def test_each_family_is_a_mesh_object_of_its_size_with_separate_bands(family):
    obj = get_object(str(SHAPES / f"{family.name}.toml"))
    assert obj.parts[0].source.file == SHAPES / f"{family.name}.obj"
    a, b, c = family.half_m
    assert obj.size_m == pytest.approx((2 * a, 2 * b, 2 * c), abs=2e-4)
    assert obj.mass_kg == pytest.approx(DENSITY_KG_M3 * family_mesh(family).volume, rel=1e-3)
    assert obj.grasp.width_m < 2 * a + 1e-4 and obj.grasp.width_m > 0.8 * 2 * a
    lo, hi = obj.human_grasp.z_min_m, obj.human_grasp.z_max_m
    assert lo == 0.0 and hi < obj.grasp.z_min_m  # the receiver's band is below the gripper's pads


@pytest.mark.parametrize("name", ["sphere_40", "puck_60x25", "potato_60"])
def test_the_robot_holds_round_flat_and_irregular_families(name):
    result = hold_check(get_object(str(SHAPES / f"{name}.toml")))
    assert result.passed, result
    assert result.moving_position_error_mm < 1.0



@pytest.mark.parametrize("family", FAMILIES, ids=lambda f: f.name)
def test_a_family_leaves_the_persons_hand_room_below_the_pads_where_the_gripper_can_hold_higher(family):
    """Where the object allows it (tall enough, the surface at the raised pads no steeper
    than the pads' friction holds) the receiver's band is at least `receiver_room_m` tall
    (the hand's grasp band is not empty); else the person's pads close across the
    gripper's fingers (the 5 cm potato before: a 24.5 mm band, 2 of 4 receivers)."""
    from handover_sim.objects.families import (BAND_GAP_M, MAX_PAD_SLOPE_DEG, PAD_HALF_HEIGHT_M,
                                               _pad_slope_deg, receiver_room_m)

    obj = get_object(str(SHAPES / f"{family.name}.toml"))
    room = receiver_room_m()
    z_raised = room + BAND_GAP_M + PAD_HALF_HEIGHT_M
    tall = obj.size_m[2] >= z_raised + PAD_HALF_HEIGHT_M + 1e-4
    fits = tall and (family.kind == "cylinder" or _pad_slope_deg(family_mesh(family), z_raised) <= MAX_PAD_SLOPE_DEG)
    assert (obj.human_grasp.z_max_m - obj.human_grasp.z_min_m >= room) == fits, (family.name, obj.human_grasp)
    # The ones that cannot: too short (a 39 mm stack of pads below a 17 mm pad band), or
    # the bun (46.6° at the raised pads: the robot would drop it).
    assert fits == (family.name not in ("sphere_40", "can_72x35", "puck_60x25", "bun_70x50"))


def test_the_hand_stack_the_generator_plans_with_is_the_agents():
    from handover_sim.human.hand_model import WHOLE_HALF_HEIGHT_M
    from handover_sim.objects.families import HAND_PAD_HALF_HEIGHT_M

    assert HAND_PAD_HALF_HEIGHT_M == WHOLE_HALF_HEIGHT_M


@pytest.mark.parametrize("family", FAMILIES, ids=lambda f: f.name)
def test_the_shapes_too_short_for_the_whole_hand_are_pinched(family):
    """The can, the puck and the 4 cm ball leave less than the whole hand's half stack
    below the gripper: the person pinches them (`hand_model.grasp_kind`); the rest, and
    every catalogue object, take the whole hand."""
    from handover_sim.human.plan import ObjectFacts

    grasp = ObjectFacts.from_spec(get_object(str(SHAPES / f"{family.name}.toml"))).grasp
    assert grasp == ("pinch" if family.name in ("sphere_40", "can_72x35", "puck_60x25") else "whole")
