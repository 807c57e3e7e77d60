"""``handover-sim view`` (handover_sim/commands/view.py) and ``protocol --record failed``."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pandas as pd
import pytest
import rerun as rr

from handover_sim.cli import main
from handover_sim.commands import view
from handover_sim.experiment.store import RunFolder
from handover_sim.viz.recording import APPLICATION_ID, recording_filename

#: Two short trials of a pilot participant who grasps firmly and never pulls up, on the
#: bleach cleanser: ActiveSensing probes and hands over (success, not recorded); WeightThr
#: never sees 80 % of the load taken and does not let go (no release, recorded). (Master
#: seed 12: with 11, since the sensors' own noise streams, ActiveSensing's probes found
#: no firm grasp in the 8 s — both trials failed and the test lost its success.)
TINY_EXPERIMENT = """
name = "tiny"
population = "pilot"
participants = ["X03"]
objects = ["bleach_cleanser"]
objects_per_participant = 1
participants_per_object = 1
methods = ["active_sensing", "weight_thr"]
master_seed = 12
pairing = "independent"
behaviour = "firm_grasp"

[trial]
max_duration_s = 8.0
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    base = tmp_path_factory.mktemp("view")
    experiment = base / "tiny.toml"
    experiment.write_text(textwrap.dedent(TINY_EXPERIMENT))
    out = base / "run"
    code = main(["protocol", str(experiment), "--out", str(out), "--workers", "1", "--record", "failed",
                 "--no-report"])
    assert code == 0
    return out


@pytest.fixture
def no_display(monkeypatch):
    for name in view.DISPLAY_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")


def test_record_failed_writes_one_recording_per_failed_trial(run_dir):
    table = RunFolder(run_dir).load()
    failed = table[table["outcome"] != "success"]
    assert len(table) == 2 and set(table["outcome"]) >= {"success"} and len(failed) == 1
    files = sorted(p.name for p in (run_dir / "recordings").iterdir())
    assert files == sorted(recording_filename(t) for t in failed["trial_id"])


def test_list_shows_outcomes(run_dir, capsys):
    assert main(["view", str(run_dir), "--list"]) == 0
    out = capsys.readouterr().out
    table = RunFolder(run_dir).load()
    for row in table[table["outcome"] != "success"].itertuples():
        line = next(line for line in out.splitlines() if line.startswith(row.trial_id))
        assert row.outcome in line and recording_filename(row.trial_id) in line


def test_without_display_prints_the_files(run_dir, capsys, no_display):
    assert main(["view", str(run_dir), "--failed"]) == 0
    captured = capsys.readouterr()
    assert "no display" in captured.err
    assert sorted(captured.out.split()) == sorted(str(p) for p in (run_dir / "recordings").glob("*.rrd"))


def test_trial_by_id_or_file_name(run_dir, capsys):
    name = next((run_dir / "recordings").glob("*.rrd"))
    table = RunFolder(run_dir).load()
    trial_id = next(t for t in table["trial_id"] if recording_filename(t) == name.name)
    for wanted in (trial_id, name.stem, name.name):
        assert main(["view", str(run_dir), "--trial", wanted, "--print"]) == 0
        assert capsys.readouterr().out.split() == [str(name)]


def test_spawns_the_viewer_with_a_display(run_dir, monkeypatch, capsys):
    calls = []

    class FakePopen:
        def __init__(self, args, **kwargs):
            calls.append((args, kwargs))

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(subprocess, "Popen", FakePopen)
    assert main(["view", str(run_dir)]) == 0
    (args, kwargs), = calls
    assert args[:3] == [sys.executable, "-m", "rerun_cli"]
    # The layout first (a blueprint the viewer reads), then the recordings.
    layout = rr.chunk.RrdReader(args[3]).blueprints()
    assert args[3].endswith(".rbl") and [b.application_id for b in layout] == [APPLICATION_ID]
    assert sorted(args[4:]) == sorted(str(p) for p in (run_dir / "recordings").glob("*.rrd"))
    assert kwargs["start_new_session"] is True
    assert "opened the rerun viewer" in capsys.readouterr().out


def test_unknown_trial_lists_the_recorded_ids(run_dir, capsys):
    assert main(["view", str(run_dir), "--trial", "P99/nothing/none"]) == 2
    err = capsys.readouterr().err
    assert "no recording of trial 'P99/nothing/none'" in err and "recorded: X03/bleach_cleanser/weight_thr" in err
    assert "Traceback" not in err


def test_missing_folder(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert "no such run folder" in err and "Traceback" not in err


def test_folder_without_recordings(tmp_path, capsys):
    assert main(["view", str(tmp_path), "--list"]) == 1
    err = capsys.readouterr().err  # an empty folder is no run that used --record none
    assert "no recordings in" in err and "not a run folder: it holds no trials" in err and "--record" not in err
    (tmp_path / "recordings").mkdir()
    assert main(["view", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "no recordings in" in err and "--record all" in err


def test_failed_when_every_recorded_trial_succeeded(tmp_path, capsys):
    recordings = tmp_path / "recordings"
    recordings.mkdir()
    (recordings / recording_filename("X01/mug/active_sensing")).write_bytes(b"")
    pd.DataFrame([{"trial_id": "X01/mug/active_sensing", "outcome": "success", "reason": "",
                   "plan_index": 0}]).to_parquet(tmp_path / "trials.parquet")
    assert main(["view", str(tmp_path), "--failed"]) == 2
    assert "no failed trial is recorded" in capsys.readouterr().err


def test_web_serves_the_selected_recordings_with_the_layout(run_dir, monkeypatch):
    served = {}

    def serve_web(files, *, port, bind):
        served.update(files=files, port=port, bind=bind)
        return 0

    monkeypatch.setattr(view, "serve_web", serve_web)
    assert main(["view", str(run_dir), "--failed", "--web", "--port", "9400"]) == 0
    layout, *files = served["files"]
    assert layout.endswith(".rbl") and (served["port"], served["bind"]) == (9400, "127.0.0.1")
    table = RunFolder(run_dir).load()
    failed = table[table["outcome"] != "success"]["trial_id"]
    assert sorted(files) == sorted(str(run_dir / "recordings" / recording_filename(t)) for t in failed)


def test_without_display_the_message_points_to_web(run_dir, capsys, no_display):
    assert main(["view", str(run_dir)]) == 0
    assert f"handover-sim view {run_dir} --web" in capsys.readouterr().err
