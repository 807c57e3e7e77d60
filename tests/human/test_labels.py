"""The ground-truth definitions on hand-made inputs, and the drop detector on free fall."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from handover_sim.trial.spec import TrialSettings
from handover_sim.human.hand import HumanHand
from handover_sim.human.hand_model import HandParams, add_human_hand
from handover_sim.human.labels import DropDetector, _decide

Y = np.array([0.0, 1.0, 0.0])


def test_opposed_squeeze_with_enough_friction_is_firm():
    # Thumb pushes +y with 5 N, fingers −y with 5 N: S = 5, capacity 2 · 0.4 · 5 = 4 N.
    d = _decide(5.0 * Y, -5.0 * Y, 0.4, 3.9, (4, 8, 2))
    assert d.firm and d.squeeze_n == pytest.approx(5.0) and d.capacity_n == pytest.approx(4.0)
    assert d.opposition_angle_deg == pytest.approx(0.0)
    assert not _decide(5.0 * Y, -5.0 * Y, 0.4, 4.1, (4, 8, 2)).firm  # weight above capacity


def test_unbalanced_squeeze_counts_only_the_balanced_part():
    d = _decide(8.0 * Y, -2.0 * Y, 0.5, 2.5, (1, 1, 0))
    assert d.squeeze_n == pytest.approx(2.0) and not d.firm  # 2 · 0.5 · 2 = 2 N < 2.5 N


def test_one_side_or_non_opposed_pushes_are_not_firm():
    assert not _decide(5.0 * Y, np.zeros(3), 1.0, 0.1, (4, 0, 1)).firm  # thumb only (lateral push)
    assert not _decide(np.zeros(3), np.zeros(3), 1.0, 0.1, (0, 0, 4)).firm  # palm only (touch from below)
    x = np.array([1.0, 0.0, 0.0])
    d = _decide(5.0 * Y, -5.0 * x, 1.0, 0.1, (2, 2, 0))  # 90° apart
    assert d.opposition_angle_deg == pytest.approx(90.0) and not d.firm
    tilted = np.array([0.0, np.cos(np.radians(50)), np.sin(np.radians(50))])
    assert _decide(5.0 * Y, -5.0 * tilted, 1.0, 0.1, (2, 2, 0)).firm  # 50° ≤ 60°



def _push(n, elevation_deg, toward_y):
    """A push of n N pressing along ±y (toward_y = ±1), tilted up by elevation_deg."""
    e = np.radians(elevation_deg)
    return n * np.array([0.0, toward_y * np.cos(e), np.sin(e)])


def test_cradle_from_below_sides_carries_the_weight_with_its_upward_push():
    # The bun of experiments/shapes.toml, receiver R03 (receiver check): thumb level-ish,
    # fingers up and in; 74° apart, so the squeeze rule alone says no.
    p_t, p_f = np.array([0.168, 2.864, 0.845]), np.array([-0.011, -2.335, 3.471])
    d = _decide(p_t, p_f, 0.5, 0.962, (1, 2, 0))
    assert d.opposition_angle_deg > 60.0  # not a pinch
    assert d.firm and d.firm_by == "cradle"
    assert d.support_n == pytest.approx(0.845 + 3.471)
    assert d.horizontal_angle_deg < 5.0 and d.horizontal_squeeze_n == pytest.approx(2.335, abs=0.01)
    # What it carries is friction on the horizontal squeeze plus the upward push:
    assert d.cradle_capacity_n == pytest.approx(2 * 0.5 * d.horizontal_squeeze_n + d.support_n)
    assert not _decide(p_t, p_f, 0.5, d.cradle_capacity_n + 0.01, (1, 2, 0)).firm  # heavier: no
    # Symmetric: both sides 50° up and in, 100° apart; 2 µ S_h + U = 2·0.5·1.29 + 3.06 = 4.35 N.
    q_t, q_f = _push(2.0, 50, +1), _push(2.0, 50, -1)
    assert _decide(q_t, q_f, 0.5, 4.3, (1, 2, 0)).firm and not _decide(q_t, q_f, 0.5, 4.4, (1, 2, 0)).firm


def test_touch_from_below_palm_alone_and_lateral_push_stay_not_firm():
    # A touch from below: both pads under the object (70° up), pushing 10× the weight.
    d = _decide(_push(5.0, 70, +1), _push(5.0, 70, -1), 1.0, 1.0, (1, 2, 0))
    assert d.support_n > 9.0 and not d.firm and d.firm_by == ""
    # One pad side at 62° beside a level thumb: no side presses from the side.
    assert not _decide(_push(3.0, 0, +1), _push(3.0, 62, -1), 0.5, 0.5, (1, 2, 0)).firm
    assert _decide(_push(3.0, 0, +1), _push(3.0, 58, -1), 0.5, 0.5, (1, 2, 0)).firm  # 58°: a cradle
    # Pads pressing upward but not against each other (horizontal parts 90° apart).
    x = np.array([1.0, 0.0, 0.0])
    assert not _decide(_push(3.0, 30, +1), 3.0 * (-0.866 * x + 0.5 * np.array([0, 0, 1.0])), 1.0, 0.1,
                       (1, 2, 0)).firm
    # Lateral push (one side) and palm alone, however light the object.
    assert not _decide(_push(5.0, 40, +1), np.zeros(3), 1.0, 0.01, (2, 0, 1)).firm
    assert not _decide(np.zeros(3), np.zeros(3), 1.0, 0.01, (0, 0, 4)).firm
    # A pinch that pushes the object down (both pads 40° from above) carries less, not more.
    down = _decide(_push(2.0, -40, +1), _push(2.0, -40, -1), 0.5, 1.0, (1, 2, 0))
    assert down.support_n < 0 and not down.firm


def test_drop_detector_free_fall_and_floor():
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.05])
    add_human_hand(spec, HandParams(stiffness_n_per_m=400, damping_ratio=1, rot_stiffness_nm_per_rad=5,
                                    shoulder_pos_m=(1.1, 0, 1.3), rest_offset_m=(-0.2, 0, -0.45)))
    for name, z in (("object", 1.0), ("low", 0.03)):
        body = spec.worldbody.add_body(name=name, pos=[0.5, 0.0, z])
        body.add_freejoint(name=f"{name}_joint")
        body.add_geom(name=f"{name}_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02], mass=0.1)
    model = spec.compile()
    data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    hand.reset()
    mujoco.mj_forward(model, data)
    fall, land = (DropDetector(model, name, hand, settle_s=TrialSettings().settle_after_release_s)
                  for name in ("object", "low"))
    fall.start(data, data.time)
    land.start(data, data.time)
    while data.time < 0.5 and not fall.dropped:
        mujoco.mj_step(model, data)
        fall.update(data, data.time)
        land.update(data, data.time)
    # 5 cm of free fall takes √(2 · 0.05 / 9.81) = 0.101 s.
    assert fall.dropped and fall.reason == "fell_from_hand"
    assert fall.t_dropped == pytest.approx(np.sqrt(2 * 0.05 / 9.81), abs=0.003)
    assert land.dropped and land.reason == "floor" and land.t_dropped < 0.1


def test_labeler_window_is_the_mean_of_the_last_20_ms_of_pushes():
    """The ring buffer of FirmGraspLabeler gives what a list of the last n steps' pushes
    gives (oldest first), bit for bit, also after it wrapped around many times."""
    from handover_sim.human.hand import HandCommand
    from handover_sim.human.labels import FirmGraspLabeler, _pushes
    from tests.human.test_hand import _pinch_scene

    model, data = _pinch_scene()
    hand = HumanHand(model, data)
    rest = hand.rest_command()
    hand.apply(HandCommand(target_pos_m=rest.target_pos_m, target_rpy_rad=rest.target_rpy_rad,
                           pad_force_n=np.array([4.0, 3.0, 3.0])))
    labeler = FirmGraspLabeler(model, "object", hand)
    geoms = hand.object_geoms("object")
    rows = []
    for step in range(400):
        mujoco.mj_step(model, data)
        labeler.update(data)
        rows = (rows + [_pushes(hand, geoms)])[-labeler.n:]
        if step in (3, 250, 399):
            firm, details = labeler.label()
            p_t = np.mean([r[0] for r in rows], axis=0)
            p_f = np.mean([r[1] for r in rows], axis=0)
            assert details.thumb_push_n.tobytes() == p_t.tobytes()
            assert details.finger_push_n.tobytes() == p_f.tobytes()
            assert details.friction == min(r[2] for r in rows) or not np.isfinite(min(r[2] for r in rows))
            assert (details.n_thumb_contacts, details.n_finger_contacts, details.n_palm_contacts) == rows[-1][3]
    assert firm and details.squeeze_n > 1.0  # the pinch holds the 0.22 kg box


def test_the_drop_watch_is_numpys_arithmetic_bit_for_bit():
    """`in_hand_frame` and `drop_step` (the trial's compiled step calls them) against the
    numpy the drop watch computed before: rot.T @ (position − grasp), np.linalg.norm of
    its change, the peak, on random poses, with numpy's sums as probed here."""
    from handover_sim.human.labels import D_MAX, D_REF, D_RELEASE, DROP_FELL, DROP_HELD, DROP_IDLE, drop_step, in_hand_frame
    from handover_sim.numba_ext import SUM_NUMPY, sum3_modes

    dot, gemv = sum3_modes()
    if SUM_NUMPY in (dot, gemv):
        pytest.skip("numpy's BLAS here sums three products in an order `sum3` does not model: the watch is numpy's")
    rng = np.random.default_rng(8)
    state = np.zeros(7)
    state[D_RELEASE] = 0.0
    peak = 0.0
    out = np.empty(3)
    answers = set()
    for k in range(3000):
        q = rng.normal(size=4)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, q / np.linalg.norm(q))
        rot = rot.reshape(3, 3)
        position, grasp = rng.normal(size=3) * 0.5, rng.normal(size=3) * 0.5
        in_hand_frame(rot, position, grasp, gemv, out)
        assert out.tobytes() == (rot.T @ (position - grasp)).tobytes()
        if k == 0:
            state[D_REF:D_REF + 3] = out
        displacement = float(np.linalg.norm(rot.T @ (position - grasp) - state[D_REF:D_REF + 3]))
        peak = max(peak, displacement)
        answer = drop_step(state, rot, position, grasp, 10.0, 0.6, 0.001 * k, dot, gemv)
        assert answer == (DROP_FELL if displacement > 0.6 else DROP_HELD)
        assert state[D_MAX] == peak
        answers.add(answer)
    assert answers == {DROP_FELL, DROP_HELD}
    assert drop_step(state, rot, position, grasp, 1.0, 0.6, 2.0, dot, gemv) == DROP_IDLE  # past the settle time
