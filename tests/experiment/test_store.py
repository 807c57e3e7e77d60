"""The run folder's append-only trial table: parts, legacy folders, damaged files,
duplicates, file modes, and the resume identity checks."""

import os
import stat
import textwrap

import pandas as pd
import pyarrow.parquet as pq
import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.plan import plan
from handover_sim.experiment.protocol import load_experiment, resolve_names
from handover_sim.experiment.runner import run_protocol
from handover_sim.experiment.store import FINGERPRINT_KEY, RunFolder


def _row(i: int, **extra) -> dict:
    return {"trial_id": f"P{i:05d}/obj/m", "experiment": "t", "plan_index": i, "seed": 1000 + i,
            "outcome": "success", "firm": None, "release_time_s": 1.5, "count": 3} | extra


def _written_at_once(rows: list[dict], tmp_path) -> pd.DataFrame:
    """The table as the earlier store wrote it: one DataFrame, one file."""
    path = tmp_path / "whole.parquet"
    pd.DataFrame(rows).sort_values("plan_index", kind="stable").reset_index(drop=True).to_parquet(path, index=False)
    return pd.read_parquet(path)


def test_parts_read_as_one_table_like_the_whole_table(tmp_path):
    rows = [_row(i) for i in range(7)]
    rows[1] |= {"firm": True, "count": 2.5}        # bool after null, float after int
    rows[4] |= {"extra_column": "x"}                 # a column only some rows have
    folder = RunFolder(tmp_path / "run", flush_seconds=0)
    folder.prepare(resume=False)
    for i in (3, 0, 6, 1, 5, 2, 4):                  # any order, one part each
        folder.append([rows[i]])
    parts = sorted(p.name for p in (tmp_path / "run" / "trials").iterdir())
    assert parts == [f"part-{i:06d}.parquet" for i in range(7)]
    expected = _written_at_once(rows, tmp_path)
    pd.testing.assert_frame_equal(folder.load(), expected)
    # pandas and pyarrow read the folder as one table, with the same columns and values.
    for direct in (pd.read_parquet(folder.trials_dir), pq.read_table(folder.trials_dir).to_pandas()):
        direct = direct.sort_values("plan_index").reset_index(drop=True)
        assert list(direct.columns) == list(expected.columns)
        pd.testing.assert_frame_equal(direct, expected, check_dtype=False)
    assert RunFolder(tmp_path / "run").done_ids() == {r["trial_id"] for r in rows}


def test_buffered_rows_are_written_by_the_timer_and_on_close(tmp_path):
    folder = RunFolder(tmp_path, flush_seconds=0.3)
    folder.append([_row(0)])                          # the first row goes to disk at once
    folder.append([_row(1)])
    folder.append([_row(2)])
    assert len(RunFolder(tmp_path).load()) == 1       # another reader sees what is on disk
    deadline = __import__("time").monotonic() + 5
    while len(RunFolder(tmp_path).load()) < 3 and __import__("time").monotonic() < deadline:
        __import__("time").sleep(0.05)
    assert len(RunFolder(tmp_path).load()) == 3       # …the timer wrote the batch as one part
    assert len(folder.part_files()) == 2
    batched = RunFolder(tmp_path / "b", flush_rows=2, flush_seconds=3600)
    batched.append([_row(0)])
    batched.append([_row(1)])
    batched.append([_row(2)])
    batched.append([_row(3)])
    batched.append([_row(4)])
    assert [len(pq.read_table(p)) for p in batched.part_files()] == [1, 2, 2]
    batched.append([_row(5)])
    batched.close()
    assert len(RunFolder(tmp_path / "b").load()) == 6


def test_duplicate_ids_are_refused_at_append_without_rereading(tmp_path, monkeypatch):
    folder = RunFolder(tmp_path)
    folder.append([_row(0), _row(1)])
    import handover_sim.experiment.store as store

    monkeypatch.setattr(store, "_read_part", lambda *a, **k: pytest.fail("the dataset was reread"))
    with pytest.raises(ValueError, match="already stored"):
        folder.append([_row(1)])
    with pytest.raises(ValueError, match="already stored"):
        folder.append([_row(5), _row(5)])
    monkeypatch.undo()
    # a fresh store on the same folder knows the stored ids from disk
    with pytest.raises(ValueError, match="already stored"):
        RunFolder(tmp_path).append([_row(0)])
    assert len(RunFolder(tmp_path).load()) == 2


def test_legacy_single_file_loads_and_resumes_with_parts_beside_it(tmp_path):
    rows = [_row(i) for i in range(4)]
    pd.DataFrame(rows[:2]).to_parquet(tmp_path / "trials.parquet", index=False)
    folder = RunFolder(tmp_path)
    assert folder.done_ids() == {rows[0]["trial_id"], rows[1]["trial_id"]}
    with pytest.raises(ConfigError, match="--resume"):
        folder.prepare(resume=False)
    folder.prepare(resume=True)
    folder.append(rows[2:])
    folder.close()
    assert (tmp_path / "trials.parquet").exists() and len(list((tmp_path / "trials").iterdir())) == 1
    pd.testing.assert_frame_equal(RunFolder(tmp_path).load(), _written_at_once(rows, tmp_path))


@pytest.mark.parametrize("damage", ["truncated", "empty", "garbage", "no_trial_id"])
def test_damaged_part_is_a_clear_error_naming_the_file(tmp_path, damage):
    folder = RunFolder(tmp_path / "run", flush_seconds=0)
    folder.append([_row(0)])
    folder.append([_row(1)])
    bad = folder.part_files()[1]
    if damage == "truncated":
        bad.write_bytes(bad.read_bytes()[:-30])
    elif damage == "empty":
        bad.write_bytes(b"")
    elif damage == "garbage":
        bad.write_bytes(b"this is not parquet" * 20)
    else:
        pd.DataFrame([{"x": 1}]).to_parquet(bad)
    for read in (lambda: RunFolder(tmp_path / "run").load(), lambda: RunFolder(tmp_path / "run").done_ids()):
        with pytest.raises(ConfigError) as err:
            read()
        assert str(bad) in str(err.value) and "remove this file" in str(err.value)


def test_damaged_legacy_table_is_a_clear_error(tmp_path):
    (tmp_path / "trials.parquet").write_bytes(b"PAR1 torn")
    with pytest.raises(ConfigError, match="trials.parquet.*remove this file"):
        RunFolder(tmp_path).load()


def test_files_honour_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        folder = RunFolder(tmp_path / "run")
        folder.prepare(resume=False)
        folder.write_metadata({"name": "t"}, ["cmd"])
        folder.append([_row(0)])
        folder.close()
    finally:
        os.umask(old)
    files = [tmp_path / "run" / "experiment.json", tmp_path / "run" / "run.json", *folder.part_files()]
    for path in files:
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path
    assert stat.S_IMODE(folder.trials_dir.stat().st_mode) == 0o755
    assert not [p for p in folder.trials_dir.iterdir() if p.name.startswith(".")]  # no temporary file left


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


def _fake_rows(path, out, *, limit=None):
    """Store rows shaped by the plan (no physics): what the identity checks look at."""
    config = load_experiment(path)
    names = resolve_names(config)
    specs = plan(config, names)
    resolved = config.to_dict() | {"resolved_participants": list(names.participants),
                                   "resolved_objects": list(names.objects), "trials": len(specs)}
    folder = RunFolder(out)
    done = folder.begin(resolved, specs, resume=True, command=["test"])
    folder.append([s.to_row() | {"outcome": "success"} for s in specs[:limit] if s.trial_id not in done])
    folder.close()
    return folder


def test_resume_identity_checks_the_rows_not_only_experiment_json(tmp_path):
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(textwrap.dedent(TINY))
    out = tmp_path / "run"
    folder = _fake_rows(tiny, out, limit=2)
    assert all(pq.read_schema(p).metadata[FINGERPRINT_KEY] for p in folder.part_files())
    _fake_rows(tiny, out)                               # limit 2, then the rest: one experiment
    assert len(RunFolder(out).load()) == 6
    (out / "experiment.json").unlink()
    for change in ('master_seed = 12', 'name = "tiny"\nbehaviour = "firm_grasp"'):
        other = tmp_path / "other.toml"
        other.write_text(textwrap.dedent(TINY).replace("master_seed = 11" if "seed" in change else 'name = "tiny"',
                                                       change))
        with pytest.raises(ConfigError, match="another experiment|does not plan|plans"):
            _fake_rows(other, out)
    longer = tmp_path / "longer.toml"                   # same trials, other settings: the fingerprint
    longer.write_text(textwrap.dedent(TINY).replace("max_duration_s = 4.0", "max_duration_s = 5.0"))
    with pytest.raises(ConfigError, match="another experiment definition"):
        _fake_rows(longer, out)
    legacy = tmp_path / "legacy"                        # no fingerprint in a legacy file: the rows decide
    legacy.mkdir()
    RunFolder(out).load().to_parquet(legacy / "trials.parquet", index=False)
    renamed = tmp_path / "renamed.toml"
    renamed.write_text(textwrap.dedent(TINY).replace('name = "tiny"', 'name = "tiny2"'))
    with pytest.raises(ConfigError, match="experiment = 'tiny'"):
        _fake_rows(renamed, legacy)


def test_limit_then_resume_completes_the_run(tmp_path):
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(textwrap.dedent(TINY))
    out = tmp_path / "run"
    first = run_protocol(tiny, out, workers=1, record="none", progress=False, limit=1)
    assert len(first) == 1
    full = run_protocol(tiny, out, workers=1, record="none", progress=False, resume=True)
    assert len(full) == 6 and full["trial_id"].is_unique and list(full["plan_index"]) == list(range(6))


def test_report_and_resume_on_a_torn_part_name_the_file(tmp_path, capsys):
    from handover_sim.cli import main

    tiny = tmp_path / "tiny.toml"
    tiny.write_text(textwrap.dedent(TINY))
    out = tmp_path / "run"
    folder = _fake_rows(tiny, out, limit=2)
    bad = folder.part_files()[0]
    bad.write_bytes(bad.read_bytes()[: len(bad.read_bytes()) // 2])
    assert main(["report", str(out)]) == 2
    assert main(["protocol", str(tiny), "--out", str(out), "--workers", "1", "--resume", "--record", "none"]) == 2
    err = capsys.readouterr().err
    assert err.count(f"{bad}: is not a readable part of the trial table") == 2 and "Traceback" not in err
    assert "remove this file" in err and "ArrowInvalid" not in err


def test_a_part_of_another_experiment_is_refused_by_load_and_report(tmp_path, capsys):
    """`--resume` refused such a folder, but `report` merged the foreign part."""
    import shutil

    from handover_sim.cli import main

    runs = {}
    for seed in (1, 2):
        folder = RunFolder(tmp_path / f"run{seed}")
        folder.begin({"name": "e", "master_seed": seed}, [], resume=False, command=["test"])
        folder.append([_row(seed)])
        folder.close()
        runs[seed] = folder
    shutil.copy(runs[2].part_files()[0], runs[1].trials_dir / "part-000009.parquet")
    with pytest.raises(ConfigError, match=r"part-000009\.parquet: holds trials of another experiment \(fingerprint"):
        RunFolder(tmp_path / "run1").load()
    assert main(["report", str(tmp_path / "run1")]) == 2
    assert "holds trials of another experiment" in capsys.readouterr().err
