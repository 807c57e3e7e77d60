"""Ground truth and hand-over physics on every catalogue object, with the stand-in robot
releasing the object (see ``tests/human/standin.py``; replaced by the robot when the
trial runner exists):

- firm grasp → label firm at the release, and the human holds the object for 2 s;
- touch from below / lateral push → label not firm, and the object drops for most objects;
- every object × behaviour compiles and runs without MuJoCo warnings or non-finite values.
"""

from __future__ import annotations

import pytest

from handover_sim.human.agent import GRAVITY_M_PER_S2
from tests.human.standin import FALLBACK, StandIn, catalogue

_CATALOGUE = catalogue()
NAMES = sorted(_CATALOGUE) if _CATALOGUE is not None else sorted(FALLBACK)


def _obj(name):
    return _CATALOGUE[name] if _CATALOGUE is not None else FALLBACK[name]


def _release_after(name, person, library, behaviour, steady, seconds):
    s = StandIn(_obj(name), person, library, seed=2, behaviour=behaviour)
    assert s.run_until(steady, timeout_s=15.0), f"{name}: stuck in {s.agent.phase_name}"
    s.step(100)
    firm, details = s.firm()
    s.release()
    s.step(int(seconds / s.model.opt.timestep))
    assert s.warnings() == 0, name
    assert s.finite(), name
    return s, firm, details


@pytest.mark.parametrize("name", NAMES)
def test_firm_grasp_is_firm_and_holds_two_seconds(name, quick_person, library):
    s, firm, d = _release_after(name, quick_person, library, "firm_grasp", ("hold.still",), 2.0)
    assert firm, f"{name}: S={d.squeeze_n:.2f} N, capacity {d.capacity_n:.2f} N < weight {d.weight_n:.2f} N"
    assert d.capacity_n >= d.weight_n and d.opposition_angle_deg <= 60.0
    assert not s.drop.dropped, f"{name}: {s.drop.reason} (moved {s.drop.max_displacement_m:.3f} m)"
    assert s.drop.max_displacement_m < 0.05


@pytest.mark.parametrize("behaviour, steady", [
    ("touch_from_below", ("touch_from_below.press",)),
    ("lateral_push", ("lateral_push.press",)),
])
def test_incidental_touch_is_not_firm_and_drops_most_objects(behaviour, steady, quick_person, library):
    dropped = []
    for name in NAMES:
        s, firm, _ = _release_after(name, quick_person, library, behaviour, steady, 1.0)
        assert not firm, name
        if s.drop.dropped:
            dropped.append(name)
    assert len(dropped) >= 0.8 * len(NAMES), f"held: {sorted(set(NAMES) - set(dropped))}"


@pytest.mark.parametrize("name", NAMES)
def test_upward_pull_runs_and_pulls(name, quick_person, library):
    s = StandIn(_obj(name), quick_person, library, seed=2, behaviour="upward_pull")
    assert s.run_until(("upward_pull.pull",), timeout_s=15.0), f"{name}: stuck in {s.agent.phase_name}"
    s.step(200)
    f = s.mean_force(0.05)
    assert s.warnings() == 0 and s.finite()
    assert f[2] >= 0.5 * s.facts.mass_kg * GRAVITY_M_PER_S2
