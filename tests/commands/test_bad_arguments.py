"""Bad command-line arguments of ``trial``, ``protocol`` and ``report`` (handover_sim/
commands/{trial,protocol,report}.py): a clear error, exit code 2, before anything runs."""

from __future__ import annotations

import pandas as pd
import pytest

from handover_sim.cli import main

TRIAL = ["trial", "--object", "toothbrush", "--participant", "X01", "--population", "pilot", "--method", "force_thr"]


@pytest.fixture
def no_trial(monkeypatch):
    """Fail the test if a trial starts."""
    from handover_sim.trial import run

    def refuse(*args, **kwargs):
        raise AssertionError("a trial ran")

    monkeypatch.setattr(run, "run_trial", refuse)


def _exit_code(argv) -> int:
    try:
        return main(argv)
    except SystemExit as stop:  # argparse
        return int(stop.code)


@pytest.mark.parametrize("extra, words", [
    (["--population", ""], "--population"),
    (["--seed", "-1"], "--seed"),
    (["--seed", "x"], "--seed"),
    (["--max-duration", "-1"], "--max-duration"),
])
def test_bad_trial_arguments_exit_2(extra, words, no_trial, capsys):
    argv = TRIAL[:]
    if extra[0] in argv:
        i = argv.index(extra[0])
        argv[i:i + 2] = extra
    else:
        argv += extra
    assert _exit_code(argv) == 2
    assert words in capsys.readouterr().err


def test_trial_population_folder_and_record_folder_exit_2_before_the_trial(tmp_path, no_trial, capsys):
    argv = TRIAL[:]
    argv[argv.index("pilot")] = str(tmp_path)
    assert _exit_code(argv) == 2
    assert "is a folder" in capsys.readouterr().err
    assert _exit_code(TRIAL + ["--record", str(tmp_path)]) == 2
    assert "'--record'" in capsys.readouterr().err
    assert _exit_code(TRIAL + ["--record", str(tmp_path / "missing" / "t.rrd")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize("extra, words", [
    (["--out", ""], "--out"),
    (["--limit", "-1"], "--limit"),
    (["--limit", "0"], "--limit"),
    (["--workers", "0"], "--workers"),
])
def test_bad_protocol_arguments_exit_2_and_write_nothing(extra, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["protocol", "smoke", "--out", str(tmp_path / "run"), *extra]
    assert _exit_code(argv) == 2
    assert words in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_run_protocol_checks_its_arguments_before_the_run_folder(tmp_path):
    from handover_sim.errors import ConfigError
    from handover_sim.experiment.runner import run_protocol

    for kwargs in ({"workers": 0}, {"limit": -1}):
        with pytest.raises(ConfigError):
            run_protocol("smoke", tmp_path / "run", progress=False, **kwargs)
    with pytest.raises(ConfigError, match="--out"):
        run_protocol("smoke", "", progress=False)
    assert not (tmp_path / "run").exists()


def _damage(path, how: str) -> None:
    good = pd.DataFrame({"trial_id": ["a"], "plan_index": [0], "participant": ["X01"], "method": ["force_thr"],
                         "outcome": ["success"]})
    if how == "truncated":
        good.to_parquet(path)
        path.write_bytes(path.read_bytes()[:40])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "garbage":
        path.write_text("this is not parquet\n")
    else:
        good.drop(columns=["outcome"]).to_parquet(path)


@pytest.mark.parametrize("how", ["truncated", "empty", "garbage", "no_outcome"])
def test_report_on_a_damaged_table_exits_2(how, tmp_path, capsys):
    _damage(tmp_path / "trials.parquet", how)
    assert _exit_code(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "trials.parquet" in err and "Traceback" not in err
    if how == "no_outcome":
        assert "outcome" in err
