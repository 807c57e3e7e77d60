"""The fingertip pinch (`hand_model.grasp_kind`, `shape_for_pinch`): a receiver band too
short for the whole hand's 39 mm pad stack is taken thumb tip against index fingertip,
the middle finger curled away. The hand model has that shape, the agent aims the tips
below the robot's fingers, and a firm-grasping receiver takes a short can with it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from handover_sim import paths
from handover_sim.human.aim import grasp_band
from handover_sim.human.hand_model import (
    PINCH_CLEARANCE_M,
    PINCH_HALF_HEIGHT_M,
    WHOLE_HALF_HEIGHT_M,
    HandParams,
    add_human_hand,
    grasp_kind,
)
from handover_sim.human.plan import ObjectFacts
from handover_sim.objects import get_object, load_catalog

SHAPES = paths.ROOT / "objects" / "shapes"


def _params(grasp: str) -> HandParams:
    return HandParams(stiffness_n_per_m=400.0, damping_ratio=1.0, rot_stiffness_nm_per_rad=5.0,
                      shoulder_pos_m=(1.1, 0.0, 1.3), rest_offset_m=(-0.25, 0.0, -0.35), grasp=grasp)


def _hand(grasp: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    spec = mujoco.MjSpec()
    add_human_hand(spec, _params(grasp))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _z_extent(model, data, geom: str) -> tuple[float, float]:
    g = model.geom("human_" + geom).id
    centre = data.geom_xpos[g][2] - data.site_xpos[model.site("human_grasp").id][2]
    return centre - model.geom_size[g][2], centre + model.geom_size[g][2]


def test_the_whole_hand_is_the_asset_unchanged():
    model, data = _hand("whole")
    assert _z_extent(model, data, "thumb_pad") == pytest.approx((-0.011, 0.011))
    assert _z_extent(model, data, "index_pad") == pytest.approx((0.0015, WHOLE_HALF_HEIGHT_M))
    assert _z_extent(model, data, "middle_pad") == pytest.approx((-WHOLE_HALF_HEIGHT_M, -0.0015))
    assert model.geom_contype[model.geom("human_middle_pad").id] == 2


def test_the_pinch_hand_opposes_two_level_fingertips_and_curls_the_middle_finger():
    model, data = _hand("pinch")
    for pad in ("thumb_pad", "index_pad"):
        assert _z_extent(model, data, pad) == pytest.approx((-PINCH_HALF_HEIGHT_M, PINCH_HALF_HEIGHT_M))
    middle = model.geom("human_middle_pad").id
    assert model.geom_contype[middle] == 0 and model.geom_conaffinity[middle] == 0
    assert model.geom_rgba[model.geom("human_middle_visual").id][3] == 0.0
    assert model.actuator_ctrlrange[model.actuator("human_middle").id][1] == 0.0
    # Closing on nothing, the curled middle finger stays at its open stop; the tips close.
    data.ctrl[[model.actuator(f"human_{n}").id for n in ("thumb", "index", "middle")]] = 5.0
    for _ in range(1000):
        mujoco.mj_step(model, data)
    q = data.qpos[[model.jnt_qposadr[model.joint(f"human_{n}").id] for n in ("thumb", "index", "middle")]]
    assert q[0] > 0.08 and q[1] > 0.08 and abs(q[2]) < 1e-3


def test_an_unknown_grasp_is_refused_with_the_allowed_values():
    with pytest.raises(ValueError, match="whole, pinch"):
        _params("fist")


def test_the_grasp_follows_the_band_and_every_catalogue_object_takes_the_whole_hand():
    assert grasp_kind(0.0, WHOLE_HALF_HEIGHT_M) == "whole"
    assert grasp_kind(0.01, 0.01 + WHOLE_HALF_HEIGHT_M - 1e-4) == "pinch"
    kinds = {name: ObjectFacts.from_spec(spec).grasp for name, spec in load_catalog().items()}
    assert set(kinds.values()) == {"whole"}, kinds


def test_the_pinch_aims_its_tips_clear_below_the_robots_fingers():
    facts = ObjectFacts.from_spec(get_object(str(SHAPES / "can_72x35.toml")))
    assert facts.grasp == "pinch"
    lo, hi = grasp_band(facts)
    # The band's top is the gripper finger's lower edge: the tips stay 3 mm below it.
    assert hi + PINCH_HALF_HEIGHT_M + PINCH_CLEARANCE_M == pytest.approx(facts.human_z_m[1])
    assert lo == pytest.approx(facts.human_z_m[0] + 0.5 * PINCH_HALF_HEIGHT_M)


def test_a_firm_grasping_receiver_pinches_the_short_can_and_takes_it():
    """A real trial: receiver R01 of the receiver check meets the oracle release on the
    7.2 × 3.5 cm can (band 16 mm, too short for the whole hand: 0 of 4 receivers took it
    before the pinch). The label turns firm on thumb and index alone, the curled middle
    finger never touches, and the object stays in the person's hand after the release."""
    from handover_sim.experiment.receiver_check import receiver_jobs
    from handover_sim.trial.loop import Trial

    obj = get_object(str(SHAPES / "can_72x35.toml"))
    _, job = receiver_jobs(obj)[0]
    trial = Trial(job)
    trial.start()
    middle_n, firm_at = [], None
    while (point := trial.advance()) is not None:
        trial.policy.see_truth(trial.truth_now())
        trial.act(trial.policy.step(point.observation))
        middle_n.append(trial.sense.middle_n)
        if firm_at is None and trial.firm_now():
            firm_at = (trial.sense.thumb_n, trial.sense.index_n)
    result = trial.finish()
    assert result.outcome == "success", (result.outcome, result.reason)
    assert firm_at is not None and min(firm_at) > 0.5
    assert max(middle_n) == 0.0


def test_a_pinch_retry_aims_at_the_object_where_it_is_felt_now():
    """Pilot X04 on the 4 cm ball (its oracle trial of experiments/shapes.toml, seed
    2180247451665723552): after the palm's touch the robot's reach lowered the ball by
    8.7 mm, so retries bounded by the first touch's pose kept the tips on the robot's
    fingers until the person gave up (26 s, no release). Bounded by where the palm feels
    the ball now, the tips go below the fingers and the person takes it."""
    from handover_sim.experiment.plan import resolve_job
    from handover_sim.trial.loop import Trial
    from handover_sim.trial.spec import TrialSettings, TrialSpec

    spec = TrialSpec(trial_id="X04/sphere_40/oracle", experiment="test", participant="X04", population="pilot",
                     object=str(SHAPES / "sphere_40.toml"), method="oracle", session_order=0, plan_index=0,
                     seed=2180247451665723552, settings=TrialSettings(max_duration_s=45.0))
    trial = Trial(resolve_job(spec))
    lowered = [0.0]

    def watch() -> None:  # how far below the aim (the first touch's pose) the ball is felt
        aim = trial.agent.aim
        if aim.felt_pos is not None:
            lowered[0] = max(lowered[0], float(aim.pos[2] - aim.felt_pos[2]))

    result = trial.run(tick=watch)
    assert result.outcome == "success", (result.outcome, result.reason)
    assert lowered[0] > 0.005  # the robot had moved the ball well below where it was first touched


def test_objects_check_says_how_people_take_an_object():
    from handover_sim.commands.objects import _grasp_words

    assert _grasp_words(get_object(str(SHAPES / "can_72x35.toml"))) == (
        "taken with a fingertip pinch (receiver band 16.0 mm < 19.5 mm, docs/human.md §1)")
    assert _grasp_words(get_object("rubiks_cube")) == "taken with the whole hand (receiver band 28.5 mm)"
