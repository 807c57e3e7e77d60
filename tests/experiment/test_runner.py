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


DYING = TINY.replace('methods = ["active_sensing", "force_thr", "weight_thr"]',
                     'methods = ["force_thr", "tests.policy.misbehaving:{name}"]').replace("4.0", "1.0")


@pytest.mark.parametrize("name, workers, reason", [
    ("ExitsOnHeavy", 1, "SystemExit: 3"), ("ExitsOnHeavy", 2, "SystemExit: 3"),
    ("HardExitsOnHeavy", 2, "exit code 3"),
], ids=["sys.exit-1-worker", "sys.exit-2-workers", "os._exit-2-workers"])
def test_a_policy_that_ends_its_process_gives_that_trials_error_row(tmp_path, capsys, name, workers, reason):
    """The dying trial becomes its error row with the reason, every other trial runs, and
    the exit code says errors happened (exit 3 with no row, or a BrokenProcessPool
    traceback, before)."""
    from handover_sim.cli import main

    experiment = tmp_path / "dying.toml"
    experiment.write_text(textwrap.dedent(DYING.format(name=name)))
    out = tmp_path / "out"
    code = main(["protocol", str(experiment), "--out", str(out), "--workers", str(workers), "--record", "none",
                 "--no-report"])
    table = RunFolder(out).load()
    assert code == 1
    assert len(table) == 4 and table["trial_id"].is_unique
    bad = table[table["outcome"] == "sim_error"]
    assert list(bad["object"]) == ["drink_can"] and list(bad["method"]) == [f"tests.policy.misbehaving:{name}"]
    assert reason in bad["reason"].iloc[0]
    assert set(table.loc[table["outcome"] != "sim_error", "outcome"]) <= {"success", "premature_release",
                                                                           "no_release"}
    assert "1 of 4 trials ended in sim_error" in capsys.readouterr().err
