"""``handover-sim compare`` (handover_sim/experiment/compare.py): cell-by-cell, timing
and versions excluded, NaN equal to NaN, changed outcomes listed."""

from __future__ import annotations

import math

import pandas as pd

from handover_sim.cli import main
from handover_sim.experiment.compare import compare_tables


def _table(**changes) -> pd.DataFrame:
    table = pd.DataFrame({"trial_id": ["a", "b"], "plan_index": [0, 1], "outcome": ["success", "no_release"],
                          "release_time_s": [1.5, math.nan], "wall_time_s": [3.0, 4.0], "versions": ["x", "x"]})
    for column, (row, value) in changes.items():
        table.loc[row, column] = value
    return table


def test_timing_versions_and_nan_do_not_count():
    result = compare_tables(_table(), _table(wall_time_s=(0, 9.0), versions=(1, "y")))
    assert result.identical and result.rows == 2 and "wall_time_s" not in result.columns


def test_a_changed_cell_and_outcome_are_listed():
    result = compare_tables(_table(), _table(outcome=(1, "success"), release_time_s=(0, 1.6)))
    assert not result.identical
    assert {(t, c) for t, c, *_ in result.cells} == {("a", "release_time_s"), ("b", "outcome")}
    assert result.outcome_changes() == [("b", "no_release", "success")]


def test_command_exit_codes(tmp_path, capsys):
    for name, table in (("one", _table()), ("same", _table()), ("other", _table(outcome=(0, "premature_release")))):
        (tmp_path / name).mkdir()
        table.to_parquet(tmp_path / name / "trials.parquet")  # a run folder of the earlier layout
    assert main(["compare", str(tmp_path / "one"), str(tmp_path / "same")]) == 0
    assert "IDENTICAL: 2 trials" in capsys.readouterr().out
    assert main(["compare", str(tmp_path / "one"), str(tmp_path / "other")]) == 1
    assert "a: success → premature_release" in capsys.readouterr().out


def test_paths_inside_the_run_folder_compare_relative_to_it(tmp_path):
    """The same sweep run into two folders: its cohort files' paths differ only by the
    folder, and compare as equal; a path outside the folder still counts."""
    from handover_sim.experiment.compare import inside_run_relative

    def table(run, outside="scenarios/population.toml"):
        return pd.DataFrame({"trial_id": ["a", "b"], "population": [f"{run}/cohorts/p000.toml", outside]})

    first = inside_run_relative(table(tmp_path / "one"), str(tmp_path / "one"))
    second = inside_run_relative(table(tmp_path / "two"), str(tmp_path / "two"))
    assert first["population"][0] == "<run>/cohorts/p000.toml"
    assert compare_tables(first, second).identical
    third = inside_run_relative(table(tmp_path / "two", outside="scenarios/other.toml"), str(tmp_path / "two"))
    assert [(t, c) for t, c, _, _ in compare_tables(first, third).cells] == [("b", "population")]
