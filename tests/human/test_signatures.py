"""Force signatures of the behaviours, measured while the "robot" probes ±1 cm vertically.

STAND-IN: the robot is the slide-joint stand-in of ``tests/human/standin.py`` and the
force is the sum of the hand's contact forces on the object. When the robot and its
momentum observer exist, these tests measure the same signatures through the robot's
observer (with its noise) and the stand-in goes away.

Sign convention: f is the force of the human on the object (world); f_z > 0 pushes up.
"""

from __future__ import annotations

import pytest

from handover_sim.human.agent import GRAVITY_M_PER_S2
from tests.human.standin import FALLBACK, StandIn

#: Light, medium, heavy: the catalogue names (the paper names toothbrush and bleach).
OBJECTS = {"light": "toothbrush", "medium": "potted_meat_can", "heavy": "bleach_cleanser"}
STEADY = {
    "firm_grasp": ("hold.still",),
    "touch_from_below": ("touch_from_below.press",),
    "lateral_push": ("lateral_push.press",),
    "upward_pull": ("upward_pull.pull",),
}


def _object(objects, weight: str):
    return objects[OBJECTS[weight]] if objects is not None else FALLBACK[weight]


def _signature(obj, person, library, behaviour: str):
    s = StandIn(obj, person, library, seed=5, behaviour=behaviour)
    assert s.run_until(STEADY[behaviour], timeout_s=15.0), s.agent.phase_name
    s.step(300)
    rest = s.mean_force(0.1)
    down = s.probe(-0.01)
    s.probe(0.0)
    up = s.probe(+0.01)
    assert s.warnings() == 0 and s.finite()
    assert s.agent.phase_name in STEADY[behaviour]
    return s, rest, down, up


@pytest.mark.parametrize("weight", ["light", "medium", "heavy"])
def test_touch_from_below_resists_only_downward_motion(objects, person, library, weight):
    _, rest, down, up = _signature(_object(objects, weight), person, library, "touch_from_below")
    assert down[2] >= 0.5
    assert abs(up[2]) <= 0.2
    assert rest[2] == pytest.approx(person.touch_from_below.preload_n.lo, abs=0.3)


@pytest.mark.parametrize("weight", ["light", "medium", "heavy"])
def test_firm_grasp_resists_both_directions(objects, person, library, weight):
    s, rest, down, up = _signature(_object(objects, weight), person, library, "firm_grasp")
    assert down[2] >= 0.5
    assert up[2] <= -0.5
    # The arm impedance: ≈ K · 1 cm each way (4 N at K = 400 N/m), within the slip/lag.
    assert down[2] - up[2] == pytest.approx(2 * 0.01 * person.arm.stiffness_n_per_m, rel=0.25)
    assert s.firm()[0]


@pytest.mark.parametrize("weight", ["light", "medium", "heavy"])
def test_lateral_push_gives_horizontal_force(objects, person, library, weight):
    _, rest, down, up = _signature(_object(objects, weight), person, library, "lateral_push")
    for f in (rest, down, up):
        assert (f[0] ** 2 + f[1] ** 2) ** 0.5 >= 1.0


@pytest.mark.parametrize("weight", ["light", "medium", "heavy"])
def test_upward_pull_exceeds_half_the_load(objects, person, library, weight):
    obj = _object(objects, weight)
    s, rest, down, up = _signature(obj, person, library, "upward_pull")
    load = s.facts.mass_kg * GRAVITY_M_PER_S2
    assert rest[2] >= 0.5 * load
    assert s.firm()[0]
