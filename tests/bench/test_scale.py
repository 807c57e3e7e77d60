"""`bench scale` at a small size: the sweep is planned, stored and reported as synthetic
rows (no physics), every row marked, one part file per flushed batch."""

import pandas as pd

from handover_sim.bench.scale import measure, synthetic_row
from handover_sim.experiment.plan import plan, resolve_job
from handover_sim.experiment.protocol import load_experiment
from handover_sim.experiment.store import RunFolder


def test_a_small_scale_run_stores_and_reports_every_synthetic_row(tmp_path):
    figures = measure(60, tmp_path, per_point=30)
    assert figures["trials"] == 60 and figures["points"] == 2
    table = RunFolder(tmp_path / "sweep").load()
    assert len(table) == 60 and (table.groupby("point").size() == 30).all()
    assert table["synthetic"].all() and table["trial_id"].is_unique
    assert set(table["point"]) == {"p000", "p001"} and set(table["axis.trial.max_duration_s"]) == {20.0, 20.01}
    assert 1 <= figures["parts"] == len(RunFolder(tmp_path / "sweep").part_files())
    assert figures["planning_us_per_trial"] > 0 and figures["report_s"] > 0
    assert (tmp_path / "sweep" / "report.md").read_text().startswith("# Sweep scale")


def test_synthetic_rows_follow_from_the_job():
    job = resolve_job(plan(load_experiment("smoke"))[0])
    row = synthetic_row(job)
    assert row == synthetic_row(job) and row["synthetic"] is True and row["trial_id"] == job.trial_id
    assert row["outcome"] in ("success", "premature_release") and not pd.isna(row["handover_time_s"])
