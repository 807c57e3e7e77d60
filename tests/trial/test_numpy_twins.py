"""Two computations keep a numpy twin beside their compiled kernel: the reach pull
(`ReachLimits.within_reach`'s numpy lines beside `pull_within_reach`) and the drop watch
(`DropDetector._numpy_step` beside `drop_step`). The compiled kernels sum three products
in the order numpy's BLAS does here (`numba_ext.sum3_modes`, probed per process); the
twins run only where the probe finds an order `sum3` does not model — on CPUs the BLAS pin
does not cover, never on this project's machines. Forced here, a real trial in which both
act must give the compiled path's row cell for cell, so the twins cannot rot unseen."""

from __future__ import annotations

import pytest

from handover_sim.experiment.plan import resolve_job
from handover_sim.human import labels
from handover_sim.numba_ext import SUM_NUMPY, sum3_modes
from handover_sim.robot import limits
from handover_sim.robot.settings import RobotSettings
from handover_sim.trial.loop import Trial
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS
from handover_sim.trial.spec import TrialSettings, TrialSpec


def _row(*, count: dict | None = None) -> dict:
    # The mug from above with a short reach: the vision reach drives the wrist into the
    # reach limit (pulled in 0.55 m from the shoulder), and the release starts the drop watch.
    spec = TrialSpec(trial_id="X02/mug/force_thr", experiment="tests", participant="X02", population="pilot",
                     object="mug", method="force_thr", session_order=0, plan_index=0, seed=3,
                     settings=TrialSettings(max_duration_s=20.0), robot=RobotSettings(wrist_reach_m=0.55))
    trial = Trial(resolve_job(spec))
    row = trial.run().to_row()
    twins = not trial.watch.drop.compiled and int(trial.rig.limits.packed[limits.LIM_SUM]) == SUM_NUMPY
    assert twins == (count is not None)
    row["drop_peak_m"] = trial.watch.drop.max_displacement_m  # the watch's own figure, bit for bit
    for key in NONDETERMINISTIC_COLUMNS:
        row.pop(key, None)
    return row


def test_the_numpy_twins_give_the_compiled_paths_trial_cell_for_cell(monkeypatch):
    if SUM_NUMPY in sum3_modes():
        pytest.skip("numpy's BLAS here sums in an order `sum3` does not model: every trial runs the twins already")
    compiled = _row()
    count = {"pulled": 0, "watched": 0}
    within_reach, numpy_step = limits.ReachLimits.within_reach, labels.DropDetector._numpy_step

    def counted_reach(self, target):
        before = target.copy()
        within_reach(self, target)
        count["pulled"] += bool((before != target).any())

    def counted_watch(self, data, t_s):
        answer = numpy_step(self, data, t_s)
        count["watched"] += answer == labels.DROP_HELD
        return answer

    monkeypatch.setattr(limits, "sum3_modes", lambda: (SUM_NUMPY, SUM_NUMPY))
    monkeypatch.setattr(labels, "sum3_modes", lambda: (SUM_NUMPY, SUM_NUMPY))
    monkeypatch.setattr(limits.ReachLimits, "within_reach", counted_reach)
    monkeypatch.setattr(labels.DropDetector, "_numpy_step", counted_watch)
    twins = _row(count=count)
    assert count["pulled"] > 0 and count["watched"] > 0, count  # both twins acted
    assert twins == compiled
