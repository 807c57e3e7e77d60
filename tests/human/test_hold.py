"""Ground truth and hand-over physics with the real robot opening its gripper
(scripted robot, no policy; see ``tests/human/robot_probe.py``):

- firm grasp → label firm at the opening, and the human holds each of the 30 objects
  for 2 s;
- touch from below / lateral push → label not firm, and the object drops for most
  objects (a sample of the catalogue by default, all 30 in the slow run).
"""

from __future__ import annotations

import pytest

from handover_sim.objects import load_catalog
from tests.human.robot_probe import ProbeTrial

NAMES = sorted(load_catalog())
#: Every fifth object (6 of 30), for the default run.
SAMPLE = NAMES[::5]
HOLD_CASES = NAMES


def _release_after(name, person, directory, behaviour, steady, seconds):
    p = ProbeTrial(name, person, directory, behaviour=behaviour, seed=2)
    assert p.run_until(steady, timeout_s=15.0), f"{name}: stuck in {p.agent.phase_name}"
    p.step(100)
    firm, details = p.release()
    p.step(int(seconds / p.rig.dt))
    assert p.warnings() == [], name
    assert p.finite(), name
    assert p.applied_forces_zero(), name
    return p, firm, details


@pytest.mark.parametrize("name", HOLD_CASES)
def test_firm_grasp_is_firm_and_holds_two_seconds(name, quick_person, participants_dir):
    p, firm, d = _release_after(name, quick_person, participants_dir, "firm_grasp", ("hold.still",), 2.0)
    assert firm, f"{name}: S={d.squeeze_n:.2f} N, capacity {d.capacity_n:.2f} N < weight {d.weight_n:.2f} N"
    assert d.capacity_n >= d.weight_n and d.opposition_angle_deg <= 60.0
    drop = p.trial.drop
    assert not drop.dropped, f"{name}: {drop.reason} (moved {drop.max_displacement_m:.3f} m)"
    assert drop.max_displacement_m < 0.05
    # Still held at 2 s (the detector judges the first 1 s): pads on the object, above the floor.
    s = p.sense
    assert s.thumb_n > 0.1 and s.finger_n > 0.1, name
    assert p.data.xpos[p.trial.object_id][2] > -0.7


def _incidental(behaviour, steady, names, person, directory):
    dropped = []
    for name in names:
        p, firm, _ = _release_after(name, person, directory, behaviour, steady, 1.0)
        assert not firm, name
        if p.trial.drop.dropped:
            dropped.append(name)
    assert len(dropped) >= 0.8 * len(names), f"held: {sorted(set(names) - set(dropped))}"


@pytest.mark.parametrize("behaviour, steady", [
    ("touch_from_below", ("touch_from_below.press",)),
    ("lateral_push", ("lateral_push.press",)),
])
def test_incidental_touch_is_not_firm_and_drops_most_objects(behaviour, steady, quick_person, participants_dir):
    _incidental(behaviour, steady, SAMPLE, quick_person, participants_dir)


@pytest.mark.slow
@pytest.mark.parametrize("behaviour, steady", [
    ("touch_from_below", ("touch_from_below.press",)),
    ("lateral_push", ("lateral_push.press",)),
])
def test_incidental_touch_drops_most_of_all_objects(behaviour, steady, quick_person, participants_dir):
    _incidental(behaviour, steady, NAMES, quick_person, participants_dir)
