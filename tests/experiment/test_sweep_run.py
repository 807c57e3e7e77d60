"""Running a sweep: one writer per sweep folder (the lock `protocol` takes too)."""

import textwrap

import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.executors import SerialExecutor
from handover_sim.experiment.provenance import hold_writer_lock
from handover_sim.experiment.sweep_run import run_sweep

TINY = """
name = "tiny"
population = "pilot"
participants = ["X01", "X02"]
objects = ["toothbrush", "drink_can"]
objects_per_participant = 1
participants_per_object = 1
methods = ["force_thr"]
master_seed = 11

[trial]
max_duration_s = 0.5
"""


@pytest.fixture
def sweep_file(tmp_path):
    (tmp_path / "tiny.toml").write_text(textwrap.dedent(TINY))
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nexperiment = "tiny.toml"\nlimit = 1\n[[axis]]\nkey = "master_seed"\n'
                    "values = [1, 2]\n")
    return path


@pytest.mark.parametrize("resume", [False, True], ids=["fresh", "resume"])
def test_a_sweep_refuses_a_folder_another_process_writes(sweep_file, tmp_path, resume):
    """Two writers of one folder stored 38 rows for 24 trials; now the second is refused
    before it writes anything, naming the writer (a flock held on another open file
    description conflicts as another process's would)."""
    out = tmp_path / "out"
    out.mkdir()
    other = hold_writer_lock(out)
    try:
        with pytest.raises(ConfigError, match=r"is being written by process \d+"):
            run_sweep(sweep_file, out, executor=SerialExecutor(), resume=resume, progress=False)
    finally:
        other.close()
    assert not (out / "trials").exists() and not (out / "sweep.json").exists()
    table = run_sweep(sweep_file, out, executor=SerialExecutor(), resume=resume, progress=False)
    assert sorted(table["point"]) == ["p000", "p001"] and table["trial_id"].is_unique
