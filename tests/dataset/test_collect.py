"""The labelled dataset: its label at the fingers' opening is the trial's, its columns
are the documented ones, the study draw is refused, a folder resumes."""

from __future__ import annotations

import re
import subprocess
import sys

import pandas as pd
import pytest

from handover_sim.dataset import STEP_COLUMNS, collect, dataset_plan, load_trials
from handover_sim.dataset.folder import IDENTITY_COLUMNS
from handover_sim.errors import ConfigError
from handover_sim.paths import ROOT


@pytest.fixture(scope="module")
def smoke_dataset(tmp_path_factory):
    """The smoke experiment (2 pilot participants × 2 objects) recorded with force_thr
    (it releases: the label at the fingers' opening) and hold (it never does), 5 s cap."""
    out = tmp_path_factory.mktemp("dataset") / "smoke"
    plan = dataset_plan("smoke", collectors=("force_thr", "hold"), max_duration_s=5.0)
    collect(plan, out, workers=1, progress=False)
    return out, plan


def test_label_at_the_fingers_opening_is_the_trials_label(smoke_dataset):
    out, _ = smoke_dataset
    trials, steps = load_trials(out), pd.read_parquet(out / "steps")
    opened = 0
    for row in trials.itertuples():
        mine = steps[steps.trial_id == row.trial_id]
        at_open = mine[mine.events.str.contains("fingers_open")]
        if row.released and not pd.isna(row.gripper_open_time_s):
            assert len(at_open) == 1, row.trial_id
            assert at_open.time_s.iloc[0] == pytest.approx(row.gripper_open_time_s)
            assert bool(at_open.firm_now.iloc[0]) == bool(row.firm), row.trial_id
            # Frozen from then on: every later row holds the same label.
            later = mine[mine.step >= at_open.step.iloc[0]]
            assert (later.firm_now == bool(row.firm)).all()
            opened += 1
        else:
            assert at_open.empty and not mine.fingers_open.any()
    assert opened == 4  # every force_thr trial released and opened
    hold = trials[trials.method == "hold"]
    assert len(hold) == 4 and (hold.outcome == "no_release").all() and not hold.released.any()
    # The label is not constant: the hold trials reach a firm grasp within 5 s, force_thr's
    # first-touch releases do not all meet one.
    assert steps[steps.method == "hold"].groupby("trial_id").firm_now.any().sum() >= 1


def test_steps_load_in_pandas_with_the_documented_columns(smoke_dataset):
    out, plan = smoke_dataset
    steps = pd.read_parquet(out / "steps")
    assert list(steps.columns) == [*IDENTITY_COLUMNS, *STEP_COLUMNS]
    documented = set(re.findall(r"`([a-z_]+)`", (ROOT / "docs" / "dataset.md").read_text()))
    for column in steps.columns:
        stem = re.sub(r"_[xyz]_", "_x_", column)
        assert column in documented or stem in documented or column.startswith("ft_"), column
    # 200 Hz grid: consecutive grid rows 5 steps apart; one split by participant is one line.
    grid = steps[steps.on_grid & (steps.trial_id == steps.trial_id.iloc[0])]
    assert set(grid.step.diff().dropna()) == {5}
    assert set(steps[steps.participant == "X01"].participant) == {"X01"}
    trials = load_trials(out)
    assert len(trials) == len(plan.jobs) == 8
    assert set(trials.trial_id) == set(steps.trial_id)
    assert steps.load_n.gt(0).all() and steps.human_contact_n.ge(0).all()
    assert (steps.human_touch == (steps.human_contact_n > 0.1)).all()


def test_a_finished_folder_resumes_with_nothing_to_do_and_refuses_without_resume(smoke_dataset):
    out, plan = smoke_dataset
    before = sorted(p.stat().st_mtime_ns for p in (out / "steps").iterdir())
    collect(plan, out, workers=1, progress=False, resume=True)
    assert sorted(p.stat().st_mtime_ns for p in (out / "steps").iterdir()) == before
    with pytest.raises(ConfigError, match="--resume"):
        collect(plan, out, workers=1, progress=False)


def test_the_study_draw_is_refused_unless_asked_for():
    with pytest.raises(ConfigError, match="study draw") as err:
        dataset_plan("paper")
    assert err.value.field == "SOURCE"
    with pytest.raises(ConfigError, match="study draw"):
        dataset_plan("study")
    plan = dataset_plan("study", objects_per_participant=5, allow_study=True)
    assert len(plan.jobs) == 12 * 5 * 2 and {j.spec.method for j in plan.jobs} == {"hold", "probe"}


def test_cli_refuses_the_study_with_exit_code_2_and_no_traceback(tmp_path):
    run = subprocess.run([sys.executable, "-m", "handover_sim.cli", "dataset", "paper", "--out", str(tmp_path / "d")],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert "study draw" in run.stderr and "--allow-study" in run.stderr and "Traceback" not in run.stderr


def test_unknown_collector_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="hold, probe") as err:
        dataset_plan("smoke", collectors=("wiggle",))
    assert err.value.field == "--collect"
