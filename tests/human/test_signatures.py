"""Force signatures of the behaviours, measured through the robot's momentum observer
while the real robot (FR3 + Franka Hand holding the object) probes ±1 cm vertically
(scripted reference, no policy; see ``tests/human/robot_probe.py``).

Sign convention: f is the observer's estimate of the human's force on the held object
(world); f_z > 0 pushes up. F/T noise on z is σ = 0.1 N; 100 ms means are compared.
"""

from __future__ import annotations

import pytest

from tests.human.robot_probe import STEADY, WEIGHTS, ProbeTrial

#: |f_z| allowed while the robot moves away from a touch (issue: 0.2 N plus noise).
NO_RESISTANCE_N = 0.2 + 0.1


def _signature(person, directory, weight: str, behaviour: str):
    p = ProbeTrial(WEIGHTS[weight], person, directory, behaviour=behaviour, seed=5)
    assert p.run_until(STEADY[behaviour], timeout_s=15.0), p.agent.phase_name
    p.step(300)
    rest = p.mean_force(0.1)
    down = p.probe(-0.01)
    p.probe(0.0)
    up = p.probe(+0.01)
    assert p.warnings() == [] and p.finite()
    assert p.applied_forces_zero()  # every force comes from contacts
    assert p.hand_on_robot_s == 0.0  # the hand touched only the object
    assert p.agent.phase_name in STEADY[behaviour]
    return p, rest, down, up


@pytest.mark.parametrize("weight", ["light", "medium", "heavy"])
def test_touch_from_below_resists_only_downward_motion(person, participants_dir, weight):
    p, rest, down, up = _signature(person, participants_dir, weight, "touch_from_below")
    assert down[2] >= 0.5
    assert abs(up[2]) <= NO_RESISTANCE_N
    preload = person.touch_from_below.preload_n.lo
    assert 0.3 * preload <= rest[2] <= preload + 0.3
    assert not p.trial.labeler.label()[0]


@pytest.mark.parametrize("weight", ["light", "medium", "heavy"])
def test_firm_grasp_resists_both_directions(person, participants_dir, weight):
    p, rest, down, up = _signature(person, participants_dir, weight, "firm_grasp")
    assert down[2] >= 0.5
    assert up[2] <= -0.5
    # The arm impedance in series with the compliant robot: of the order of K · 1 cm.
    assert 0.2 * person.arm.stiffness_n_per_m * 0.01 <= down[2] - rest[2] <= 1.2 * person.arm.stiffness_n_per_m * 0.01
    assert p.trial.labeler.label()[0]


@pytest.mark.parametrize("weight", ["light", "medium", "heavy"])
def test_lateral_push_gives_horizontal_force(person, participants_dir, weight):
    p, rest, down, up = _signature(person, participants_dir, weight, "lateral_push")
    for f in (rest, down, up):
        assert (f[0] ** 2 + f[1] ** 2) ** 0.5 >= 1.0
    assert not p.trial.labeler.label()[0]


@pytest.mark.parametrize("weight", ["light", "medium", "heavy"])
def test_upward_pull_exceeds_half_the_load(person, participants_dir, weight):
    p, rest, down, up = _signature(person, participants_dir, weight, "upward_pull")
    assert rest[2] >= 0.5 * p.load_n
    # A light object is pulled with at least the person's smallest pull, not a ratio of
    # its weight (0.6–2 L would be under 0.4 N for the toothbrush).
    assert rest[2] >= 0.8 * person.upward_pull.min_force_n.lo
    assert p.trial.labeler.label()[0]
