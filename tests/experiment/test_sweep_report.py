"""The sweep report from a synthetic sweep folder with known rates: per-point and
per-axis rates with the run report's intervals, the ranking-stability verdict, the
JSON shape and the PNGs."""

import json

import numpy as np
import pandas as pd
import pytest

from handover_sim.cli import main
from handover_sim.experiment.report import t_interval
from handover_sim.experiment.store import RunFolder, write_json
from handover_sim.experiment.sweep_report import ranking, summarise_sweep, write_sweep_report

#: (latency, seed) → success probability per method; at latency 1.0 force_thr catches up.
RATES = {0.5: {"active_sensing": 0.9, "force_thr": 0.4, "weight_thr": 0.5},
         1.0: {"active_sensing": 0.9, "force_thr": 0.8, "weight_thr": 0.5}}


def _folder(tmp_path):
    rng = np.random.default_rng(3)
    rows, points = [], []
    for latency in (0.5, 1.0):
        for seed in (1, 2):
            pid = f"p{len(points):03d}"
            points.append({"id": pid, "axes": {"robot.gripper_latency_s": latency, "cohort_seed": seed},
                           "experiment_file": f"points/{pid}.toml", "population": f"cohorts/{pid}.toml",
                           "trials": 60})
            for person in range(4):
                for obj in range(5):
                    for method, p in RATES[latency].items():
                        ok = rng.random() < p
                        rows.append({"trial_id": f"{pid}/X0{person}/o{obj}/{method}", "plan_index": len(rows),
                                     "point": pid, "axis.robot.gripper_latency_s": latency,
                                     "axis.cohort_seed": seed, "participant": f"X0{person}",
                                     "population": f"cohorts/{pid}.toml", "object": f"o{obj}", "method": method,
                                     "outcome": "success" if ok else "premature_release", "reason": "",
                                     "behaviours": "reach>firm_grasp", "handover_time_s": 0.5 + latency})
    directory = tmp_path / "sweep"
    RunFolder(directory).prepare(resume=False)
    RunFolder(directory).append(rows)
    write_json(directory / "sweep.json", {
        "name": "demo", "experiment": "smoke", "combine": "grid", "trials": len(rows), "points": points,
        "axes": [{"key": "robot.gripper_latency_s", "values": [0.5, 1.0]}, {"key": "cohort_seed", "values": [1, 2]}]})
    return directory, pd.DataFrame(rows)


def test_rates_and_intervals_are_the_run_reports(tmp_path):
    directory, table = _folder(tmp_path)
    summary = summarise_sweep(directory)
    assert [p["axes"] for p in summary["points"]][0] == {"robot.gripper_latency_s": 0.5, "cohort_seed": 1}
    for point in summary["points"]:
        rows = table[table["point"] == point["id"]]
        for method, stats in point["methods"].items():
            ok = rows[rows["method"] == method]
            per_person = ok.groupby("participant")["outcome"].apply(lambda s: (s == "success").mean())
            assert stats["success_rate"] == pytest.approx((ok["outcome"] == "success").mean())
            assert stats["ci95"] == pytest.approx(list(t_interval(per_person.to_numpy())))
            assert stats["n"] == 20
    # an axis value pools the points with that value; two cohorts' X01 are two people
    half = summary["by_axis"]["robot.gripper_latency_s"][0]
    assert half["value"] == 0.5 and half["points"] == ["p000", "p001"]
    assert half["methods"]["active_sensing"]["n"] == 40 and half["methods"]["active_sensing"]["participants"] == 8


def test_ranking_stability():
    def m(**rates):
        return {k: {"success_rate": v} for k, v in rates.items()}

    assert ranking(m(active_sensing=0.9, force_thr=0.7, weight_thr=0.6)) == {
        "best": ["active_sensing"], "lead": pytest.approx(0.2), "holds": True}
    assert ranking(m(active_sensing=0.9, force_thr=0.75, weight_thr=0.6))["holds"] is False
    assert ranking(m(active_sensing=0.5, force_thr=0.75, weight_thr=0.6))["best"] == ["force_thr"]
    assert ranking(m(active_sensing=0.9, force_thr=0.5))["holds"] is None  # a baseline missing: no verdict


def test_report_files_json_and_cli(tmp_path, capsys):
    directory, _ = _folder(tmp_path)
    summary = write_sweep_report(directory)
    holds = {p["axes"]["robot.gripper_latency_s"]: p["holds"] for p in summary["points"]}
    assert holds[1.0] is False  # force_thr at 0.8 is within 20 points of active_sensing's 0.9
    for name in ("sweep_robot_gripper_latency_s.png", "sweep_cohort_seed.png", "sweep_ranking.png"):
        assert (directory / name).stat().st_size > 1000
    assert main(["report", str(directory), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert len(printed["points"]) == 4
    for point in printed["points"]:
        assert set(point["axes"]) == {"robot.gripper_latency_s", "cohort_seed"}
        assert set(point["methods"]) == {"active_sensing", "force_thr", "weight_thr"}
        for stats in point["methods"].values():
            assert {"success_rate", "ci95", "n"} <= set(stats)
    assert main(["report", str(directory)]) == 0
    text = capsys.readouterr().out
    assert "## Ranking stability" in text and "## robot.gripper_latency_s" in text
    assert (directory / "report.md").read_text().strip() == text.strip()
