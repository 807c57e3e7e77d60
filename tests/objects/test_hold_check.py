"""Every catalogue object, grasped by the robot, stays put at rest and while moving,
and the F/T sensor weighs it (issue: object library)."""

import pytest

from handover_sim.objects import load_catalog
from handover_sim.objects.hold_check import HoldCheckResult, hold_check

OBJECTS = sorted(load_catalog())


def test_catalogue_has_30_objects():
    assert len(OBJECTS) == 30


@pytest.mark.parametrize("name", OBJECTS)
def test_robot_holds_object_within_2mm_2deg_and_weighs_it(name):
    result = hold_check(load_catalog()[name], hold_s=5.0)
    assert result.rest_position_error_mm <= 2.0
    assert result.moving_position_error_mm <= 2.0
    assert result.rest_angle_error_deg <= 2.0
    assert result.moving_angle_error_deg <= 2.0
    assert result.load_vs_weight_pct == pytest.approx(100.0, abs=2.0)
    assert result.passed


def test_result_fails_past_any_limit():
    ok = dict(name="x", rest_position_error_mm=0.1, rest_angle_error_deg=0.1, moving_position_error_mm=0.3,
              moving_angle_error_deg=0.2, load_vs_weight_pct=100.5)
    assert HoldCheckResult(**ok).passed
    for field, bad in (("moving_position_error_mm", 2.01), ("rest_angle_error_deg", 2.1),
                       ("load_vs_weight_pct", 97.9)):
        assert not HoldCheckResult(**{**ok, field: bad}).passed
