"""The trial loop's rates (handover_sim/trial/loop.py): the human senses and re-plans at
its update rate and holds its command in between; the policy is stepped at its
components' rates; the firm-grasp labeler runs only over the steps its window can hold.
The last two are exact: forcing the old every-step behaviour gives the same row."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import handover_sim.trial.loop as loop
from handover_sim.errors import ConfigError
from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.human.agent import HumanAgent
from handover_sim.human.behaviours import AgentConstants
from handover_sim.policy.active_sensing.policy import ActiveSensing
from handover_sim.policy.baselines.threshold import ThresholdPolicy
from handover_sim.policy.interface import step_period
from handover_sim.trial.loop import Trial
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS


def _spec(obj: str, method: str, seed: int, *, participant: str = "X01", max_s: float = 12.0) -> TrialSpec:
    return TrialSpec(trial_id=f"{participant}/{obj}/{method}", experiment="tests", participant=participant,
                     population="pilot", object=obj, method=method, session_order=0, plan_index=0, seed=seed,
                     settings=TrialSettings(max_duration_s=max_s))


def _row(trial: Trial) -> dict:
    row = trial.run().to_row()
    for key in NONDETERMINISTIC_COLUMNS:
        row.pop(key, None)
    return row


def _agent_constants(**changes) -> AgentConstants:
    job = resolve_job(_spec("mug", "force_thr", 0))
    return replace(job.behaviours.agent, **changes)


def test_update_rate_must_divide_the_physics_rate():
    assert _agent_constants(update_rate_hz=200.0).update_period_steps == 5
    assert _agent_constants(update_rate_hz=1000.0).update_period_steps == 1
    for bad in (300.0, 0.0, 2000.0):
        with pytest.raises(ConfigError, match="update_rate_hz"):
            _agent_constants(update_rate_hz=bad)


def test_the_human_updates_at_its_rate_and_holds_its_command(monkeypatch):
    trial = Trial(resolve_job(_spec("mug", "force_thr", 0, max_s=1.0)))
    every = trial.agent.constants.update_period_steps
    assert every == 5  # scenarios/behaviours.toml: 200 Hz
    calls: list[float] = []
    original = HumanAgent.step

    def counted(self, t, sense):
        calls.append(round(t / trial.rig.dt))
        assert sense.t_s == pytest.approx(t - trial.rig.dt) or sense.t_s == 0.0  # felt at the last step's end
        return original(self, t, sense)

    monkeypatch.setattr(HumanAgent, "step", counted)
    arm = trial.hand._arm_act
    ctrl: list[np.ndarray] = []

    class Probe:
        def start(self, info, frame): ...
        def finish(self, info, result): ...
        def step(self, frame):
            ctrl.append(trial.data.ctrl[arm].copy())

    trial.run(Probe())
    steps = len(ctrl)
    assert calls == list(range(1, steps + 1, every))
    # Between two updates the human's actuators keep their command.
    for k in range(steps):
        if k % every:
            np.testing.assert_array_equal(ctrl[k], ctrl[k - 1])
    assert any(not np.array_equal(ctrl[k], ctrl[k - 1]) for k in range(every, steps, every))


def test_policy_step_period_is_the_gcd_of_its_component_periods():
    dt = 0.001
    assert step_period(ActiveSensing(), dt) == 5  # 200, 50, 10 Hz
    threshold = resolve_job(_spec("mug", "force_thr", 0)).make_policy()
    assert isinstance(threshold, ThresholdPolicy) and step_period(threshold, dt) == 1  # release check at 1 kHz

    class Odd(ActiveSensing):
        def rates_hz(self):
            return (200.0, 300.0)

    assert step_period(Odd(), dt) == 1


@pytest.mark.parametrize("method, obj, seed", [("active_sensing", "mustard_bottle", 1), ("weight_thr", "mug", 2)])
def test_policy_rate_and_label_window_change_no_number(monkeypatch, method, obj, seed):
    """The loop as it is vs the policy stepped every step and the labeler updated every
    step from the first contact: the same row, cell for cell."""
    spec = _spec(obj, method, seed)
    fast = _row(Trial(resolve_job(spec)))
    assert fast["outcome"] in ("success", "premature_release"), fast["reason"]
    monkeypatch.setattr(loop, "step_period", lambda policy, dt: 1)
    monkeypatch.setattr(loop.Trial, "_wants_labels", staticmethod(lambda recorder: True))  # the window: always
    slow = _row(Trial(resolve_job(spec)))
    assert fast == slow


def test_a_recorder_gets_the_frames_it_wants_and_changes_no_number(tmp_path):
    from handover_sim.viz.recording import TrialRecorder

    spec = _spec("mustard_bottle", "active_sensing", 1)
    plain = _row(Trial(resolve_job(spec)))
    steps: list[int] = []
    events: list[int] = []

    class Counting(TrialRecorder):
        def step(self, frame):
            steps.append(frame.step)
            if frame.events:
                events.append(frame.step)
            super().step(frame)

    recorder = Counting.to_file(tmp_path / "trial.rrd")
    trial = Trial(resolve_job(spec))
    recorded = trial.run(recorder).to_row()
    for key in NONDETERMINISTIC_COLUMNS:
        recorded.pop(key, None)
    assert recorded == plain
    last = round(trial.time_s / trial.rig.dt)
    wanted = {k for k in range(1, last + 1) if recorder.wants(k)}
    assert set(steps) == wanted | set(events) | {last}
    assert len(steps) < 0.7 * last  # 500, 200 and 100 Hz of 1 kHz steps
    assert events  # first contact, behaviours, release: delivered at their steps
