"""The oracle release (policy/baselines/oracle.py) in a real trial: it lets go at the first
step after the ground-truth firm-grasp label turns firm, never before, and that release
succeeds in a firm-grasp trial. The label is read per step by a recorder with
``wants_labels`` (the same label the oracle is handed through ``see_truth``)."""

from dataclasses import replace

import pytest

from handover_sim.experiment.plan import resolve_job
from handover_sim.experiment.protocol import TrialSettings, TrialSpec
from handover_sim.trial.run import run_trial

DT_S = 0.001


class LabelRecorder:
    """Every step's firm-grasp label and the release event, as (time, firm, released)."""

    wants_labels = True

    def __init__(self) -> None:
        self.steps: list[tuple[float, bool | None, bool]] = []

    def start(self, info, frame) -> None:
        pass

    def step(self, frame) -> None:
        self.steps.append((frame.time_s, frame.truth.firm_now, "release" in frame.events))

    def finish(self, info, result) -> None:
        pass


@pytest.mark.parametrize("obj", ["mustard_bottle"])
def test_oracle_releases_at_the_first_step_after_the_label_turns_firm_and_succeeds(obj):
    spec = TrialSpec(trial_id=f"X01/{obj}/oracle", experiment="test", participant="X01", population="pilot",
                     object=obj, method="oracle", session_order=0, plan_index=0, seed=3, behaviour="firm_grasp",
                     settings=replace(TrialSettings(), max_duration_s=15.0))
    recorder = LabelRecorder()
    result = run_trial(resolve_job(spec), recorder=recorder)
    assert result.outcome == "success", (result.outcome, result.reason)
    assert result.firm and result.released and not result.dropped
    firm_times = [t for t, firm, _ in recorder.steps if firm]
    release_times = [t for t, _, released in recorder.steps if released]
    assert len(release_times) == 1 and firm_times
    first_firm, release = firm_times[0], release_times[0]
    # The label is tracked every step once the hand has touched, and is not firm at once:
    # the grasp takes time to close, so a release at first contact would be premature.
    assert all(firm is not None for t, firm, _ in recorder.steps if t >= result.first_contact_time_s)
    assert first_firm > result.first_contact_time_s + 0.05
    assert not any(firm for t, firm, _ in recorder.steps if t < first_firm)
    # No earlier than the label: the oracle is handed the label as it stood after the
    # step before, so it lets go exactly one 1 kHz step after the label turned firm.
    assert release >= first_firm
    assert release - first_firm == pytest.approx(DT_S, abs=1e-9)
    assert result.release_time_s == pytest.approx(release)
