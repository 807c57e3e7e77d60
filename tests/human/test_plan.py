"""The trial draw and the object facts the agent reads at 1 kHz."""

from __future__ import annotations

import pytest

from handover_sim.human.plan import ObjectFacts, TrialDraw
from handover_sim.objects import get_object


def test_draw_values_read_as_attributes_and_never_shadow_a_field():
    draw = TrialDraw(aim_error_m=(0.0, 0.0, 0.0), grasp_height_m=0.05, weight_estimate_n=1.0, plan=("reach",),
                     values={"patience_s": 7.5, "grasp_height_m": 99.0})
    assert draw.patience_s == 7.5
    assert draw.grasp_height_m == 0.05  # the field, not the value of the same name
    with pytest.raises(AttributeError, match="no value 'missing_s'"):
        draw.missing_s  # noqa: B018


def test_object_facts_are_computed_once_per_equal_spec():
    spec = get_object("mug")
    first = ObjectFacts.from_spec(spec)
    assert ObjectFacts.from_spec(spec) is first
    assert first == ObjectFacts._from_spec(spec)
    assert ObjectFacts.from_spec(get_object("banana")) != first
