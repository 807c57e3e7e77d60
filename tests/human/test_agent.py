"""The behaviour state machine: plans drawn from the profile, overrides, patience,
determinism (same seed same trajectory, different seeds different timings), and that
the agent moves only targets (no applied forces)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from handover_sim.errors import ConfigError
from handover_sim.human.agent import HumanAgent
from handover_sim.human.plan import ObjectFacts
from handover_sim.human.hand import HumanSense
from handover_sim.human.hand_model import PAD_TRAVEL_M
from handover_sim.human.phase import Phase
from handover_sim.objects import get_object
from tests.human.robot_probe import ProbeTrial

FACTS = ObjectFacts.from_spec(get_object("potted_meat_can"))
OBJECT_POS = np.array([0.55, 0.0, 0.9])


def _no_touch(t: float, hand: np.ndarray) -> HumanSense:
    return HumanSense(
        t_s=t, grasp_pos_m=hand, hand_xmat=np.eye(3), palm_n=0.0, thumb_n=0.0, finger_n=0.0, index_n=0.0,
        middle_n=0.0, force_on_hand_n=np.zeros(3), object_pos_m=OBJECT_POS, object_xmat=np.eye(3),
        touching_other=False, pad_closure_m=np.zeros(3),
    )


def _agent(profile, library, seed, **kw) -> HumanAgent:
    agent = HumanAgent(profile, library, FACTS, np.random.default_rng(seed), **kw)
    agent.reset(t_s=0.0, hand_pos_m=np.array([0.9, 0.0, 0.85]), object_pos_m=OBJECT_POS)
    return agent


def test_overrides_fix_the_plan(person, library):
    assert _agent(person, library, 0, behaviour="firm_grasp").draw.plan == ("reach", "firm_grasp")
    assert _agent(person, library, 0, behaviour="upward_pull").draw.plan == ("reach", "firm_grasp", "upward_pull")
    assert _agent(person, library, 0, behaviour="touch_from_below").draw.plan == ("reach", "touch_from_below")
    assert _agent(person, library, 0, behaviour="lateral_push").draw.plan == ("reach", "lateral_push")
    with pytest.raises(ConfigError, match="unknown behaviour override 'juggle'"):
        HumanAgent(person, library, FACTS, np.random.default_rng(0), behaviour="juggle")


def test_plans_follow_the_profile_tendencies(pilot, library):
    explorer = pilot["X02"]  # from_below style
    direct = pilot["X03"]
    n = 600
    first = [_agent(explorer, library, s).draw.plan[1] for s in range(n)]
    share = first.count("touch_from_below") / n
    # Binomial: 3 σ ≈ 0.055 at p ≈ 0.7, n = 600.
    assert share == pytest.approx(explorer.tendencies.p_touch_from_below, abs=0.06)
    assert first.count("lateral_push") / n == pytest.approx(explorer.tendencies.p_lateral_push, abs=0.04)
    assert [_agent(direct, library, s).draw.plan[1] for s in range(200)].count("firm_grasp") >= 170
    for s in range(200):
        plan = _agent(explorer, library, s).draw.plan
        assert plan[0] == "reach" and plan[-1] == "firm_grasp" and len(plan) <= 5


def test_trial_values_lie_in_the_persons_ranges(pilot, library):
    p = pilot["X01"]
    for seed in range(50):
        d = _agent(p, library, seed).draw
        assert p.give_up.patience_s.lo <= d.patience_s <= p.give_up.patience_s.hi
        assert p.firm_grasp.grip_load_ratio.lo <= d.grip_load_ratio <= p.firm_grasp.grip_load_ratio.hi
        assert abs(d.weight_estimate_n / (FACTS.mass_kg * 9.81) - 1.0) <= library.agent.weight_estimate_error


def test_patience_exceeded_requests_intervention(person, library):
    """Never touched (nothing there): the person gropes, then gives up at its patience."""
    agent = _agent(person, library, 3, behaviour="firm_grasp")
    hand = np.array([0.9, 0.0, 0.85])
    t, dt = 0.0, 0.005
    while not agent.intervention and t < 40.0:
        t += dt
        command = agent.step(t, _no_touch(t, hand))
        hand = command.target_pos_m  # a perfectly tracking hand
    assert agent.intervention
    assert agent.sequence[-1] == "give_up"
    assert agent.events[-1][0] == pytest.approx(agent.draw.patience_s, abs=dt)
    assert agent.draw.patience_s == pytest.approx(np.mean(person.give_up.patience_s.as_list()))


def _trajectory(profile, directory, seed: int, seconds: float = 3.0):
    p = ProbeTrial("potted_meat_can", profile, directory, behaviour=None, seed=seed)
    rows = []
    for _ in range(int(seconds / 0.01)):
        p.step(10)
        rows.append(np.concatenate([p.agent.hand.target, p.agent.hand.rpy, p.agent.hand.pads, p.data.qpos]))
    assert p.applied_forces_zero()  # only contacts push
    return np.array(rows), list(p.agent.events)


def test_same_seed_same_trajectory_different_seed_different_timing(pilot, participants_dir):
    explorer = pilot["X02"]
    a, events_a = _trajectory(explorer, participants_dir, seed=11)
    b, events_b = _trajectory(explorer, participants_dir, seed=11)
    c, events_c = _trajectory(explorer, participants_dir, seed=12)
    np.testing.assert_array_equal(a, b)
    assert events_a == events_b
    assert not np.array_equal(a, c)
    # Same plan or not, the timing of behaviour changes differs between the seeds.
    assert [t for t, _ in events_a] != [t for t, _ in events_c]


def test_object_facts_from_catalogue(objects):
    facts = ObjectFacts.from_spec(objects["mug"])
    lo, hi = facts.human_z_m
    assert facts.mass_kg == objects["mug"].mass_kg
    assert lo <= facts.region_centre_m[2] <= hi


def _preshaped_gap(agent: HumanAgent) -> float:
    """Pad closure the agent pre-shapes to: each pad ``aperture_margin_m`` outside the
    wider of the receiver's region and the whole object (along world y, palm forward)."""
    half = max(float(agent.half_extents()[1]), float((np.abs(agent.aim.xmat) @ np.asarray(agent.obj.half_size_m))[1]))
    return PAD_TRAVEL_M - half - agent.draw.aperture_margin_m


def test_pads_preshape_to_the_object_then_close_on_the_first_touch(person, participants_dir):
    """Reaching for a firm grasp the pads hold the object's width plus the person's margin;
    the first touch in the receiver's band starts the fingers closing after the reaction
    time, without a slide over the face, and the grip forms within the closing time."""
    p = ProbeTrial("potted_meat_can", person, participants_dir, behaviour="firm_grasp", seed=5)
    agent = p.agent
    assert p.run_until(("firm_grasp.approach",), timeout_s=10.0)
    p.step(50)
    np.testing.assert_allclose(p.trial.hand.pad_closure_m(), _preshaped_gap(agent), atol=2e-3)
    assert p.run_until(("firm_grasp.react",), timeout_s=10.0)
    touched = p.t
    phases = []
    while not agent.grasping and p.t < touched + 2.0:
        p.step(1)
        if not phases or phases[-1] != agent.phase_name:
            phases.append(agent.phase_name)
    assert agent.grasping, phases
    assert "firm_grasp.centre" not in phases
    d = agent.draw
    travel_s = (d.aperture_margin_m + 0.01) / d.grip_speed_m_per_s  # margin + centring slack
    assert p.t - touched <= d.reaction_s + travel_s + 0.05


def test_arm_damping_rises_to_the_hold_ratio_while_gripping(person, library):
    agent = _agent(person, library, 0, behaviour="firm_grasp")
    hand = np.array([0.9, 0.0, 0.85])
    assert agent.step(0.001, _no_touch(0.001, hand)).damping_scale == 1.0
    agent.grip.closed = True
    agent.grip.closing_force_n, agent.grip.force_n = 1.0, 1.0
    expected = agent.draw.hold_damping_ratio / person.arm.damping_ratio
    assert expected > 1.0
    assert agent.step(0.002, _no_touch(0.002, hand)).damping_scale == pytest.approx(expected)


def test_object_lowered_onto_the_upturned_palm_does_not_stop_the_way_to_the_grasp(person, library):
    """Leaving a touch from below, the robot's reach may lower the object onto the palm:
    the hand goes on around to grasp instead of pausing at every such touch."""
    agent = _agent(person, library, 0, behaviour="firm_grasp")
    hand = np.array([0.55, 0.0, 0.85])
    agent.hand.rpy = agent.palm_up()
    agent.start_primitive("firm_grasp", 0.5)
    assert agent.phase == Phase.TRANSPORT == "transport"
    touch = replace(_no_touch(0.501, hand), palm_n=1.0, force_on_hand_n=np.array([0.0, 0.0, -1.0]))
    agent.step(0.501, touch)
    assert agent.phase == "transport"


def test_step_command_sets_every_field_like_the_constructor(person, library):
    """`HumanAgent.step` builds its HandCommand without the dataclass __init__: every
    field is set, equal to the constructor's, and owns its arrays (the agent's state
    changes later without touching a returned command)."""
    from dataclasses import fields

    from handover_sim.human.hand import HandCommand

    agent = _agent(person, library, 3)
    command = agent.step(0.001, _no_touch(0.001, np.array([0.9, 0.0, 0.85])))
    hand = agent.hand
    reference = HandCommand(target_pos_m=hand.target.copy(), target_rpy_rad=hand.rpy.copy(),
                            pad_force_n=hand.pads.copy(), damping_scale=command.damping_scale)
    for f in fields(HandCommand):
        np.testing.assert_array_equal(getattr(command, f.name), getattr(reference, f.name))
    assert command.target_pos_m is not hand.target and command.pad_force_n is not hand.pads
    assert set(vars(command)) == {f.name for f in fields(HandCommand)}


def test_the_phase_is_entered_never_assigned(person, library):
    """A primitive's phase changes only through `HumanAgent.enter` (typed, one writer)."""
    agent = _agent(person, library, 0, behaviour="firm_grasp")
    agent.start_primitive("firm_grasp", 0.5)
    with pytest.raises(AttributeError):
        agent.phase = "squeeze"
    with pytest.raises(AttributeError):
        agent.t_phase = 1.0
    agent.enter(Phase.SQUEEZE, 0.7)
    assert (agent.phase, agent.t_phase, agent.phase_name) == (Phase.SQUEEZE, 0.7, "firm_grasp.squeeze")
    with pytest.raises(ValueError, match="unknown phase 'squeze'"):
        agent.enter("squeze", 0.8)  # not a phase

