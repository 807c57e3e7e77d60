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


def test_a_sweep_of_a_million_points_is_refused_before_anything_is_prepared(tmp_path, sweep_file):
    huge = tmp_path / "huge.toml"
    huge.write_text('name = "huge"\nexperiment = "tiny.toml"\n' + "".join(
        f'[[axis]]\nkey = "{key}"\nvalues = {list(range(1, 101))}\n'
        for key in ("master_seed", "policy.force_thr.release_force_n", "trial.max_duration_s")))
    with pytest.raises(ConfigError, match=r"plans 1,000,000 points, more than the 1,000 allowed.*--max-points "
                                          r"1000000") as err:
        run_sweep(huge, tmp_path / "out", executor=SerialExecutor(), progress=False)
    assert err.value.field == "axis" and not (tmp_path / "out").exists()


def test_a_resting_hand_out_of_reach_is_refused_at_the_point(tmp_path, sweep_file):
    far = tmp_path / "far.toml"
    far.write_text('name = "far"\nexperiment = "tiny.toml"\ncohort_seed = 1\n[[axis]]\n'
                   'key = "population.placement.rest_offset_m"\nvalues = [[100, 0, 0]]\n')
    with pytest.raises(ConfigError, match=r"puts the resting hand 100 m from the shoulder; allowed ≤ 1") as err:
        run_sweep(far, tmp_path / "out", executor=SerialExecutor(), progress=False)
    assert err.value.field == "population.placement.rest_offset_m" and "point p000" in str(err.value)


def test_a_reused_folder_keeps_only_this_plans_point_files(tmp_path, sweep_file):
    out = tmp_path / "out"
    (out / "points").mkdir(parents=True)
    (out / "points" / "p007.toml").write_text('name = "an earlier plan"\n')
    run_sweep(sweep_file, out, executor=SerialExecutor(), progress=False)
    assert sorted(p.name for p in (out / "points").iterdir()) == ["p000.toml", "p001.toml"]


def test_more_workers_than_trials_are_clamped_to_the_work_and_said(tmp_path, sweep_file, caplog):
    import logging

    from handover_sim.experiment.executors import ProcessExecutor

    with caplog.at_level(logging.WARNING):
        table = run_sweep(sweep_file, tmp_path / "out", workers=500, progress=False)
    assert len(table) == 2
    assert "--workers 500: 2 trial(s) to run, so 2 worker process(es)" in caplog.text
    pids = set(ProcessExecutor(500).map_unordered(_pid, range(2)))
    assert 1 <= len(pids) <= 2


def _pid(_):
    import os
    import time

    time.sleep(0.3)
    return os.getpid()


def test_a_copied_sweep_folder_resumes(tmp_path, sweep_file):
    """sweep.json stored absolute paths: a copy of a finished sweep was refused as 'the
    sweep's points differ'."""
    import json
    import shutil

    first = run_sweep(sweep_file, tmp_path / "out", executor=SerialExecutor(), progress=False)
    shutil.copytree(tmp_path / "out", tmp_path / "copy")
    points = json.loads((tmp_path / "copy" / "sweep.json").read_text())["points"]
    assert [p["experiment_file"] for p in points] == ["points/p000.toml", "points/p001.toml"]
    ran = []

    class Counting(SerialExecutor):
        def map_unordered(self, fn, items, **kwargs):
            items = list(items)
            ran.extend(items)
            return super().map_unordered(fn, items, **kwargs)

    again = run_sweep(sweep_file, tmp_path / "copy", executor=Counting(), resume=True, progress=False)
    assert ran == [] and sorted(again["trial_id"]) == sorted(first["trial_id"])


def test_a_point_files_cohort_path_may_name_the_folders_new_place(tmp_path):
    from handover_sim.experiment.sweep_cohort import check_unchanged

    point = tmp_path / "p000.toml"
    point.write_text('population = "/old/place/cohorts/p000.toml"\nmaster_seed = 1\n')
    check_unchanged(point, 'population = "/new/place/cohorts/p000.toml"\nmaster_seed = 1\n', resume=True)
    with pytest.raises(ConfigError, match="differs from the file this sweep folder was started with"):
        check_unchanged(point, 'population = "/new/place/cohorts/p001.toml"\nmaster_seed = 1\n', resume=True)
