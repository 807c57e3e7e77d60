"""`handover-sim protocol --set KEY=VALUE` (handover_sim/commands/protocol.py): the
override reaches every trial and its row; a bad one exits 2 before anything is written."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from handover_sim.cli import main


def test_set_reaches_the_trials_and_their_rows(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["protocol", "smoke", "--out", str(out), "--workers", "1", "--record", "none", "--no-report", "--limit", "1",
            "--set", "robot.gripper_latency_s=0.3", "--set", "trial.max_duration_s=3.0"]
    assert main(argv) == 0
    row = pd.read_parquet(out / "trials").iloc[0]
    assert json.loads(row["settings"]) == {"robot": {"gripper_latency_s": 0.3}, "trial": {"max_duration_s": 3.0}}
    assert json.loads((out / "experiment.json").read_text())["robot"]["gripper_latency_s"] == 0.3
    # resuming without the same --set is another experiment: refused
    assert main(argv[:-4] + ["--resume"]) == 2
    assert "differs in robot, trial" in capsys.readouterr().err


@pytest.mark.parametrize("item, words", [
    ("robot.gripper_latency_s=-1", "--set robot.gripper_latency_s"),
    ("policy.force_thr.release_force_n=[1]", "--set policy.force_thr.release_force_n"),
    ("policy.nobody.x=1", "--set policy.nobody"),
    ("sensing.camera.rate_hz=0", "--set sensing.camera.rate_hz"),
    ("pairing=sometimes", "--set pairing"),
    ("robot", "KEY=VALUE"),
])
def test_bad_set_exits_2_and_writes_nothing(item, words, tmp_path, capsys):
    assert main(["protocol", "smoke", "--out", str(tmp_path / "run"), "--set", item]) == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
