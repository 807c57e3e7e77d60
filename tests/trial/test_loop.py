"""The steppable trial core (handover_sim/trial/loop.py): `advance` stops at the policy's
step period, `act` resumes, and driving it by hand is `Trial.run`."""

from __future__ import annotations

import pytest

from handover_sim.experiment.plan import resolve_job
from handover_sim.experiment.protocol import TrialSettings, TrialSpec
from handover_sim.trial.loop import Trial
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS


def _job(method: str, max_s: float):
    return resolve_job(TrialSpec(trial_id=f"X01/mug/{method}", experiment="tests", participant="X01",
                                 population="pilot", object="mug", method=method, session_order=0, plan_index=0,
                                 seed=4, settings=TrialSettings(max_duration_s=max_s)))


def _row(result) -> dict:
    return {k: v for k, v in result.to_row().items() if k not in NONDETERMINISTIC_COLUMNS}


def test_driving_the_core_by_hand_is_run():
    """active_sensing (period 5 steps) for 0.3 s, stepped by hand: decision points at
    steps 1, 5, 10, … and the same result as `run`."""
    job = _job("active_sensing", 0.3)
    trial = Trial(job)
    trial.start()
    steps = []
    while (point := trial.advance()) is not None:
        steps.append(point.step)
        assert point.time_s == pytest.approx(point.step * 0.001)
        assert point.observation.time_s == point.time_s
        trial.act(trial.policy.step(point.observation))
    by_hand = trial.finish()
    assert steps == [1, *range(5, 301, 5)]
    assert by_hand.outcome == "no_release" and by_hand.reason == "no release within the 0.3 s cap"
    assert _row(by_hand) == _row(Trial(job).run())


def test_the_core_refuses_out_of_order_calls():
    trial = Trial(_job("force_thr", 0.01))
    trial.start(period=4)
    point = trial.advance()
    assert point.step == 1
    with pytest.raises(RuntimeError, match="act"):
        trial.advance()
    trial.act(trial.policy.step(point.observation))
    assert trial.advance().step == 4  # the driver's period, not the policy's (1 kHz)
    with pytest.raises(RuntimeError, match="not ended"):
        trial.finish()
