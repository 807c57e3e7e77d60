"""`handover-sim trial --set KEY=VALUE` (handover_sim/commands/trial.py): the settings
build the one-trial job, reach the rig and come back in the JSON under `settings`."""

from __future__ import annotations

import json

import pytest

from handover_sim.cli import main
from handover_sim.robot.gripper import GRIPPER_LATENCY_S

MUST_SHOW = ["trial", "--object", "drink_can", "--participant", "P01", "--method", "force_thr",
             "--behaviour", "firm_grasp", "--seed", "7", "--json"]


def _run(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse
        code = int(stop.code)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("latency", [0.3, 1.0])
def test_gripper_latency_from_set_delays_the_opening(latency, capsys):
    code, out, _ = _run(MUST_SHOW + ["--set", f"robot.gripper_latency_s={latency}"], capsys)
    assert code == 0
    result = json.loads(out)
    assert result["released"]
    assert result["gripper_open_time_s"] - result["release_time_s"] >= latency
    # the fingers start to open right after the latency (the first step without contact)
    assert result["gripper_open_time_s"] - result["release_time_s"] < latency + 0.1
    assert result["settings"] == {"robot": {"gripper_latency_s": latency}}


def test_defaults_report_no_settings_and_the_default_latency(capsys):
    code, out, _ = _run(MUST_SHOW, capsys)
    assert code == 0
    result = json.loads(out)
    assert result["settings"] == {}
    assert result["gripper_open_time_s"] - result["release_time_s"] >= GRIPPER_LATENCY_S


@pytest.mark.parametrize("item, words", [
    ("robot.gripper_latency_s=-1", "--set robot.gripper_latency_s"),
    ("robot.latency=1", "--set robot.latency"),
    ("sensing.ft.bias_n=[0,0]", "--set sensing.ft.bias_n"),
    ("policy.force_thr.release_force_n=x", "--set policy.force_thr.release_force_n"),
    ("policy.active_sensing.confidence=0.9", "this trial runs --method 'force_thr'"),
    ("population=pilot", "--set population"),
    ("trial.workspace_half_extent_m=[0.1,0.1,0.1]", "robot.workspace_half_extent_m"),
    ("robot", "KEY=VALUE"),
    ("sensing.ft.latency_s=1e7", "must be in [0, 1] s"),  # a 447 GiB allocation error before
    ("sensing.load_window_s=1e9", "must be in [0.001, 5] s"),  # a hang before
])
def test_bad_set_exits_2_naming_the_key_before_any_trial(item, words, capsys, monkeypatch):
    from handover_sim.trial import run

    monkeypatch.setattr(run, "run_trial", lambda *a, **k: pytest.fail("a trial ran"))
    code, _, err = _run(MUST_SHOW + ["--set", item], capsys)
    assert code == 2
    assert words in err


def test_an_implausible_max_duration_exits_2_with_its_range(capsys):
    code, _, err = _run(MUST_SHOW + ["--max-duration", "1e-9"], capsys)
    assert code == 2 and "'--max-duration': must be a number of seconds in [0.01, 600], got 1e-09" in err
