"""The trial's compiled step after physics (handover_sim/trial/step.py) and the contacts
it reads in place (handover_sim/mjdata.py): the same answers, step for step, as the Python
classes it stands in for, and the same rows on its slower paths."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

import handover_sim.trial.loop as loop
from handover_sim import mjdata
from handover_sim.errors import SimulationError
from handover_sim.experiment.plan import plan, resolve_job
from handover_sim.experiment.protocol import load_experiment
from handover_sim.human.labels import FirmGraspLabeler
from handover_sim.trial import step as trial_step
from handover_sim.trial.loop import Trial
from handover_sim.trial.outcome import CONTACT_FORCE_N
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS


def _spec(trial_id: str):
    """A regression trial: P03/pill_box/force_thr is released, let go and falls from the hand."""
    return next(s for s in plan(load_experiment("regression")) if s.trial_id == trial_id)


def _row(trial: Trial) -> dict:
    return {k: v for k, v in trial.run().to_row().items() if k not in NONDETERMINISTIC_COLUMNS}


def test_the_layout_is_read_in_place_with_the_locked_mujoco():
    assert mjdata.layout().data is not None  # else every table would take the shadow's slow path


def test_the_contact_rows_are_the_bindings_arrays_step_after_step():
    trial = Trial(resolve_job(_spec("P03/pill_box/force_thr")))
    trial.start()
    data = trial.data
    table = mjdata.DataTable(data)
    c = table.table
    seen = 0
    while (point := trial.advance()) is not None:
        trial.act(trial.policy.step(point.observation))
        n, ints, doubles = mjdata.contact_rows(c)
        assert n == data.ncon
        if n:
            contact = data.contact
            g, f, fr = c[mjdata.C_GEOM], c[mjdata.C_FRAME], c[mjdata.C_FRICTION]
            assert np.array_equal(ints[:, g:g + 2], contact.geom)
            assert np.array_equal(doubles[:, f:f + 9], contact.frame)
            assert np.array_equal(doubles[:, fr:fr + 5], contact.friction)
            assert np.array_equal(ints[:, c[mjdata.C_DIM]], contact.dim)
            assert np.array_equal(ints[:, c[mjdata.C_EFC_ADDRESS]], contact.efc_address)
            seen += 1
        assert np.array_equal(mjdata.efc_forces(c), data.efc_force)
    assert seen > 1000


def test_the_compiled_step_answers_what_the_python_classes_say(monkeypatch):
    """At every step: the first contact where `HumanHand.felt_n` first exceeds the
    threshold, the touch `HumanHand.sense` reports, the let-go where `RobotRig.let_go`
    says, the labeler's window as `FirmGraspLabeler.update` fills it where
    `LabelWindow.needed`, the drop where `DropDetector.update` finds it."""
    trial = Trial(resolve_job(_spec("P03/pill_box/force_thr")))
    hand, watch, rig = trial.hand, trial.watch, trial.rig
    shadow = FirmGraspLabeler(trial.model, trial.object_id, hand)
    compiled = loop.end_step
    seen = {"first": 0, "sense": 0, "labels": 0, "let_go": 0, "fell": 0}

    def checked(table):
        t = trial.time_s  # the step the call ends
        first_pending, opened, released = (watch.first_contact_time_s is None, watch.open_time_s is not None,
                                           trial._hold is not None)
        answer = compiled(table)
        if answer < 0:
            return answer
        geoms = trial.object_geoms
        first = first_pending and hand.felt_n(geoms) > CONTACT_FORCE_N
        assert bool(answer & trial_step.FIRST_CONTACT) == first
        if not opened:
            if not (first_pending and not first) and trial._labels.needed(t, released):
                shadow.update(trial.data)
                seen["labels"] += 1
            assert bool(answer & trial_step.LET_GO) == (released and rig.let_go(geoms))
        if answer & trial_step.SENSE:
            got = hand.sense_of(trial._step.touch, answer & trial_step.OTHER, trial.object_id, t)
            want = hand.sense(trial.object_id, t, object_geoms=geoms)
            for field in dataclasses.fields(want):
                assert np.array_equal(getattr(got, field.name), getattr(want, field.name)), field.name
        seen["first"] += first
        seen["sense"] += bool(answer & trial_step.SENSE)
        seen["let_go"] += bool(answer & trial_step.LET_GO)
        seen["fell"] += bool(answer & trial_step.FELL)
        return answer

    monkeypatch.setattr(loop, "end_step", checked)
    result = trial.run()
    assert result.dropped and trial.drop.reason == "fell_from_hand"
    assert seen["first"] == seen["let_go"] == seen["fell"] == 1 and seen["sense"] > 300 and seen["labels"] > 20, seen
    assert np.array_equal(shadow.ring, watch.labeler.ring) and np.array_equal(shadow.cursor, watch.labeler.cursor)


def test_the_slower_paths_give_the_same_row(monkeypatch):
    """A table that reads a shadow the bindings fill (a MuJoCo whose layout is not
    understood), and the touch computed in Python (pyramidal cones), forced on the same
    trial: the same row."""
    spec = _spec("P03/pill_box/force_thr")
    fast = _row(Trial(resolve_job(spec)))
    measured = mjdata.layout()
    monkeypatch.setattr(mjdata, "layout", lambda: measured._replace(data=None))
    shadow = Trial(resolve_job(spec))
    assert _row(shadow) == fast and not shadow._step.contacts.fast
    monkeypatch.undo()
    python_touch = Trial(resolve_job(spec))
    monkeypatch.setattr(type(python_touch.hand), "elliptic", property(lambda self: False))
    assert _row(python_touch) == fast and python_touch._step.table[trial_step.MODE] & trial_step.PY_TOUCH


def test_sum3_is_numpys_sum_here_or_numpy_keeps_it(monkeypatch):
    """`sum3` in the modes `sum3_modes` found gives numpy's bits on new random numbers; and
    where numpy's sums were not one it knows, the reach limit and the drop watch stay
    numpy's: the same row."""
    from handover_sim import numba_ext
    from handover_sim.human import labels
    from handover_sim.robot import limits

    dot, gemv = numba_ext.sum3_modes()
    assert numba_ext.SUM_NUMPY not in (dot, gemv)  # this machine's: the compiled path runs
    rng = np.random.default_rng(99)
    for _ in range(2000):
        m, x, y = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-3, 3, (3, 3)), rng.normal(size=3), rng.normal(size=3)
        assert numba_ext.sum3(x[0], y[0], x[1], y[1], x[2], y[2], dot) == x.dot(y)
        assert [numba_ext.sum3(m[0, r], x[0], m[1, r], x[1], m[2, r], x[2], gemv) for r in range(3)] == (m.T @ x).tolist()
    spec = _spec("P03/pill_box/force_thr")
    fast = _row(Trial(resolve_job(spec)))
    for module in (limits, labels):
        monkeypatch.setattr(module, "sum3_modes", lambda: (numba_ext.SUM_NUMPY, numba_ext.SUM_NUMPY))
    numpy_sums = Trial(resolve_job(spec))
    assert _row(numpy_sums) == fast and not numpy_sums.drop.compiled


def test_the_compiled_state_check_finds_what_numpy_finds():
    trial = Trial(resolve_job(_spec("P03/pill_box/force_thr")))
    trial.start()
    trial.advance()
    table = trial._step.contacts
    assert mjdata.state_fine(table.table) == 0
    trial.data.qvel[3] = np.nan
    assert mjdata.state_fine(table.table) == 2
    with pytest.raises(SimulationError, match="non-finite state during the trial"):
        trial_step.check_state(trial.data, "the trial", 1.0, table)
    trial.data.qvel[3] = 0.0
    trial.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 2  # as MuJoCo counts a warning
    assert mjdata.state_fine(table.table) == 1
    with pytest.raises(SimulationError, match="MuJoCo warning mjWARN_BADQACC during the trial"):
        trial_step.check_state(trial.data, "the trial", 1.0, table)
