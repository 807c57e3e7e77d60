"""Running protocols: determinism across worker counts, resume after a kill, bad
output folders — all before or without losing trials."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pandas as pd
import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.store import RunFolder
from handover_sim.experiment.runner import run_protocol
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS

TINY = """
name = "tiny"
population = "pilot"
participants = ["X01", "X02"]
objects = ["toothbrush", "drink_can"]
objects_per_participant = 1
participants_per_object = 1
methods = ["active_sensing", "force_thr", "weight_thr"]
master_seed = 11

[trial]
max_duration_s = 4.0
"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(textwrap.dedent(TINY))
    return path


def _comparable(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=list(NONDETERMINISTIC_COLUMNS)).reset_index(drop=True)


def test_same_table_with_one_and_two_workers(tiny, tmp_path):
    one = run_protocol(tiny, tmp_path / "w1", workers=1, record="none", progress=False)
    two = run_protocol(tiny, tmp_path / "w2", workers=2, record="none", progress=False)
    assert len(one) == 6
    pd.testing.assert_frame_equal(_comparable(one), _comparable(two))
    assert list(one["plan_index"]) == list(range(6))


def test_killed_run_resumes_to_the_uninterrupted_table(tiny, tmp_path):
    reference = run_protocol(tiny, tmp_path / "ref", workers=1, record="none", progress=False)
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "handover_sim.cli", "protocol", str(tiny), "--out", str(out),
               "--workers", "1", "--record", "none", "--no-report"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = RunFolder(out)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if folder.trials_path.exists() and 1 <= len(folder.load()) < 6:
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    partial = folder.load()
    assert 1 <= len(partial) < 6, "the run should have been killed midway"
    with pytest.raises(ConfigError, match="--resume"):
        run_protocol(tiny, out, workers=1, record="none", progress=False)
    resumed = run_protocol(tiny, out, workers=2, resume=True, record="none", progress=False)
    assert resumed["trial_id"].is_unique and len(resumed) == 6
    pd.testing.assert_frame_equal(_comparable(resumed), _comparable(reference))


def test_unwritable_output_fails_before_any_trial(tiny, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ConfigError, match="not a folder"):
        run_protocol(tiny, blocker, workers=1, record="none", progress=False)
    with pytest.raises(ConfigError, match="not writable"):
        run_protocol(tiny, blocker / "run", workers=1, record="none", progress=False)
    if os.geteuid() != 0:  # root can write anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(ConfigError, match="not writable"):
            run_protocol(tiny, locked / "run", workers=1, record="none", progress=False)


def test_resume_refuses_a_different_experiment(tiny, tmp_path):
    out = tmp_path / "run"
    run_protocol(tiny, out, workers=1, record="none", progress=False, limit=1)
    other = tmp_path / "other.toml"
    other.write_text(textwrap.dedent(TINY).replace("master_seed = 11", "master_seed = 12"))
    with pytest.raises(ConfigError, match="differs"):
        run_protocol(other, out, workers=1, resume=True, record="none", progress=False)
