"""Paired trials and runs that never mix content (experiment/plan.py, runner.py,
store.py, trial/fingerprint.py), on smoke-sized runs with a 5 s cap."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from handover_sim import paths
from handover_sim.cli import main
from handover_sim.experiment.runner import run_protocol

METHODS = ("active_sensing", "force_thr", "weight_thr")


def _experiment(tmp_path: Path, *, pairing: str) -> Path:
    """A copy of smoke.toml whose methods are copies of the policy files (by path)."""
    (tmp_path / "policies").mkdir()
    for method in METHODS:
        shutil.copy(paths.policy_file(method), tmp_path / "policies" / f"{method}.toml")
    methods = ", ".join(f'"policies/{m}.toml"' for m in METHODS)
    file = tmp_path / "paired.toml"
    file.write_text(f'''name = "paired"
population = "pilot"
participants = ["X01", "X02"]
objects = ["toothbrush", "mustard_bottle"]
objects_per_participant = 2
participants_per_object = 2
methods = [{methods}]
master_seed = 7
pairing = "{pairing}"

[trial]
max_duration_s = 5.0
''')
    return file


def test_common_pairing_gives_every_method_the_same_human_and_start_pose(tmp_path):
    table = run_protocol(_experiment(tmp_path, pairing="common"), tmp_path / "run", workers=1, record="none",
                         progress=False)
    assert len(table) == 12 and (table["outcome"] != "sim_error").all()
    columns = ["seed", "first_behaviour", "start_tcp_x_m", "start_tcp_y_m", "start_tcp_z_m"]
    for (participant, obj), cell in table.groupby(["participant", "object"]):
        assert cell["method"].nunique() == 3
        assert (cell[columns].nunique() == 1).all(), (participant, obj, cell[columns])
    # the robot's decisions still differ: not every cell has one outcome for all methods
    assert table.groupby(["participant", "object"])["release_time_s"].nunique().max() > 1


def test_resume_refuses_rows_run_with_an_edited_policy_file_and_names_it(tmp_path, capsys):
    experiment = _experiment(tmp_path, pairing="common")
    out = tmp_path / "run"
    argv = ["protocol", str(experiment), "--out", str(out), "--workers", "1", "--record", "none", "--no-report"]
    assert main(argv + ["--limit", "2"]) == 0
    stored = pd.read_parquet(out / "trials")
    assert set(stored.columns) >= {"settings", "fingerprint", "fingerprints"}
    used = Path(stored["method"].iloc[0])
    assert used.parent == tmp_path / "policies"
    text = used.read_text()
    # a changed controller gain (a one-key [controller] table); the experiment file is the same
    edited = text + "\n[controller]\nposition_gain_per_s = 5.0\n"
    assert "\n[controller]" not in text  # the shipped files take the shared tuned gains
    assert edited != text
    used.write_text(edited)
    capsys.readouterr()
    assert main(argv + ["--resume"]) == 2
    err = capsys.readouterr().err
    assert str(used) in err and "changed since" in err
    used.write_text(text)  # restored: the same content resumes
    assert main(argv + ["--resume"]) == 0
    assert len(pd.read_parquet(out / "trials")) == 12
