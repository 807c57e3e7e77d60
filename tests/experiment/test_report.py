"""The report from a results table: t intervals, outcome counts, times, JSON keys."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from handover_sim.cli import main
from handover_sim.experiment.report import summarise, t_interval, write_report
from handover_sim.experiment.store import RunFolder


def _table():
    rows = []
    rng = np.random.default_rng(0)
    for p in range(4):
        for i in range(10):
            for method, p_success in (("active_sensing", 0.9), ("force_thr", 0.5)):
                success = rng.random() < p_success
                rows.append({
                    "trial_id": f"P{p}/o{i}/{method}", "plan_index": len(rows), "participant": f"P{p}",
                    "object": f"o{i}", "method": method, "weight_class": "light" if i < 5 else "heavy",
                    "first_behaviour": "firm_grasp", "outcome": "success" if success else "premature_release",
                    "reason": "", "behaviours": "reach>firm_grasp", "first_contact_time_s": 1.0,
                    "release_time_s": 1.0 + (3.0 if method == "active_sensing" else 0.2) + 0.01 * i,
                    "handover_time_s": (3.0 if method == "active_sensing" else 0.2) + 0.01 * i,
                    "peak_lateral_force_n": 1.0, "peak_force_n": 2.0,
                })
    return pd.DataFrame(rows)


def test_t_interval_matches_scipy():
    rates = np.array([1.0, 0.9, 0.8, 1.0, 0.7])
    lo, hi = t_interval(rates)
    ref = stats.t.interval(0.95, len(rates) - 1, loc=rates.mean(), scale=stats.sem(rates))
    assert (lo, hi) == pytest.approx((ref[0], min(1.0, ref[1])))


def test_summary_rates_counts_and_times():
    table = _table()
    summary = summarise(table)
    m = summary["methods"]["active_sensing"]
    per = table[table.method == "active_sensing"].groupby("participant")["outcome"].apply(
        lambda s: (s == "success").mean())
    assert m["success_rate"] == pytest.approx(per.mean())
    assert m["ci95"] == pytest.approx(list(t_interval(per.to_numpy())))
    assert m["n"] == 40 and sum(m["outcomes"].values()) == 40
    assert m["handover_time_s"]["median"] == pytest.approx(3.045)
    assert set(summary["breakdown"]["weight_class"]) == {"light", "heavy"}


def test_report_command_writes_files_and_json_keys(tmp_path, capsys):
    folder = RunFolder(tmp_path / "run")
    folder.prepare(resume=False)
    folder.append(_table().to_dict("records"))
    assert main(["report", str(folder.directory), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for method in ("active_sensing", "force_thr"):
        entry = data["methods"][method]
        assert set(entry) >= {"success_rate", "ci95", "n", "outcomes", "handover_time_s"}
        assert "median" in entry["handover_time_s"]
    for name in ("report.md", "report.json", "success_rates.png"):
        assert (folder.directory / name).stat().st_size > 0


def test_report_on_missing_folder_is_a_clear_error(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nope")]) == 2
    assert "run folder not found" in capsys.readouterr().err


def test_paired_difference_ci_and_exact_mcnemar():
    table = _table()
    summary = summarise(table)
    (pair,) = summary["paired"]
    assert pair["methods"] == ["active_sensing", "force_thr"] and pair["cells"] == 40 and pair["participants"] == 4
    wide = table.assign(ok=table["outcome"] == "success").pivot_table(
        index=["participant", "object"], columns="method", values="ok", aggfunc="first")
    a, f = wide["active_sensing"].astype(bool), wide["force_thr"].astype(bool)
    b, c = int((a & ~f).sum()), int((~a & f).sum())
    assert (pair["only_first_success"], pair["only_second_success"]) == (b, c)
    assert pair["mcnemar_p"] == pytest.approx(stats.binomtest(b, b + c, 0.5).pvalue)
    per_participant = (a.astype(float) - f.astype(float)).groupby(level="participant").mean().to_numpy()
    assert pair["difference"] == pytest.approx(per_participant.mean())
    ref = stats.t.interval(0.95, 3, loc=per_participant.mean(), scale=stats.sem(per_participant))
    assert pair["ci95"] == pytest.approx([max(-1.0, ref[0]), min(1.0, ref[1])])


def test_mcnemar_counts_only_discordant_cells_and_skips_sim_errors():
    rows = []
    # 6 cells: 3 where only A succeeds, 1 where only B does, 1 both, 1 with a sim error in B
    for i, (a, b) in enumerate([("success", "no_release")] * 3 + [("no_release", "success"), ("success", "success"),
                                                                    ("success", "sim_error")]):
        for method, outcome in (("A", a), ("B", b)):
            rows.append({"trial_id": f"P{i % 2}/o{i}/{method}", "plan_index": len(rows), "participant": f"P{i % 2}",
                         "object": f"o{i}", "method": method, "outcome": outcome, "handover_time_s": 1.0})
    (pair,) = summarise(pd.DataFrame(rows))["paired"]
    assert pair["cells"] == 5 and (pair["only_first_success"], pair["only_second_success"]) == (3, 1)
    assert pair["mcnemar_p"] == pytest.approx(0.625)  # two-sided exact: 2 · P(X ≥ 3 | n = 4, ½) = 10/16


def test_report_shows_the_non_default_settings_at_the_top(tmp_path, capsys):
    from handover_sim.experiment.report import markdown

    table = _table()
    plain = markdown(summarise(table))
    assert "Settings" not in plain  # a table without the settings column (an older run)
    table["settings"] = json.dumps({"robot": {"gripper_latency_s": 0.3}, "policy": {"force_thr": {"release_force_n": 2.0}}})
    summary = summarise(table)
    assert summary["settings"] == [{"settings": {"robot.gripper_latency_s": 0.3,
                                                 "policy.force_thr.release_force_n": 2.0}, "trials": 80}]
    text = markdown(summary)
    assert text.index("robot.gripper_latency_s = 0.3") < text.index("| method |")
    table["settings"] = "{}"
    assert "the defaults" in markdown(summarise(table))
    json.dumps(summary)  # the --json output


def _report_run(tmp_path):
    """A run folder of `_table()` with one failed trial's recording kept."""
    from handover_sim.viz.rrd import recording_path

    folder = RunFolder(tmp_path / "run")
    folder.prepare(resume=False)
    table = _table()
    folder.append(table.to_dict("records"))
    failed = table[table["outcome"] != "success"]["trial_id"].iloc[0]
    folder.recordings.mkdir(exist_ok=True)
    recording_path(folder.recordings, failed).write_bytes(b"not read by the report")
    return folder, failed


def test_report_html_has_every_heading_and_table_of_report_md(tmp_path):
    import base64
    import html
    import re

    folder, failed = _report_run(tmp_path)
    summary = write_report(folder.directory)
    md = (folder.directory / "report.md").read_text()
    page = (folder.directory / "report.html").read_text()
    headings = [line.lstrip("#").strip() for line in md.splitlines() if line.startswith("#")]
    assert {"Paired comparisons", "Success by weight class", "Failed trials"} <= {h.split(" (")[0] for h in headings}
    for heading in headings:
        assert re.search(rf"<h[12] id=\"[a-z0-9-]+\">{re.escape(heading)}</h[12]>", page), heading
    # the same tables, with the same header rows, in the same order
    lines = md.splitlines()
    md_tables = [line for line, below in zip(lines, lines[1:]) if line.startswith("| ") and below.startswith("|---")]
    html_tables = re.findall(r"<thead><tr>(.*?)</tr></thead>", page)
    assert len(html_tables) == len(md_tables) == 6
    for md_head, html_head in zip(md_tables, html_tables):
        columns = [c.strip() for c in md_head.strip("|").split("|")]
        assert re.findall(r"<th>(.*?)</th>", html_head)[:len(columns)] == columns
    # every cell of the tables as text
    for row in lines:
        if row.startswith("| "):
            for cell in row.strip("|").split("|"):
                assert f">{html.escape(cell.strip())}</t" in page, cell
    # self-contained: no URL to fetch, the chart inline and the same bytes as the PNG
    assert not re.search(r"(src|href)=\"(?!data:|#)", page) and "http://" not in page and "https://" not in page
    (data,) = re.findall(r'src="data:image/png;base64,([^"]+)"', page)
    assert base64.b64decode(data) == (folder.directory / "success_rates.png").read_bytes()
    # the recorded failure has its command, the others say they were not recorded
    assert f"handover-sim view {folder.directory} --web --trial {failed}</code>" in page
    assert page.count("<td>not recorded</td>") == len(summary["failures"]) - 1
    assert summary["failures"][[f["trial_id"] for f in summary["failures"]].index(failed)]["recording"] \
        == f"recordings/{failed.replace('/', '__')}.rrd"


def test_sweep_report_html_has_its_plots(tmp_path):
    import re

    from tests.experiment.test_sweep_report import _folder
    from handover_sim.experiment.sweep_report import write_sweep_report

    directory, _ = _folder(tmp_path)
    summary = write_sweep_report(directory)
    page = (directory / "report.html").read_text()
    assert len(re.findall(r'<img src="data:image/png;base64,', page)) == len(summary["plots"]) == 3
    for heading in ("robot.gripper_latency_s", "cohort_seed", "Ranking stability"):
        assert f">{heading}</h2>" in page


def test_a_no_release_at_the_cap_is_not_called_a_give_up():
    import pandas as pd

    from handover_sim.experiment.report import explain

    cap = pd.Series({"outcome": "no_release", "behaviours": "reach>firm_grasp>hold", "intervention": False,
                     "reason": "no release within the 30 s cap"})
    assert explain(cap) == "grasped; no release within the 30 s cap"
    assert explain(pd.Series({**cap, "behaviours": "reach>touch_from_below"})) == \
        "never grasped; no release within the 30 s cap"
    gave_up = pd.Series({**cap, "intervention": True,
                         "reason": "participant requested intervention (patience exceeded)"})
    assert explain(gave_up) == "grasped, but no release before the participant's patience ran out"


def test_object_files_inside_the_project_are_named_relative_to_it():
    """A user's object files read the same from any checkout: the by-object breakdown names
    ``objects/shapes/bun_70x50.toml``, not the absolute path the trial table holds."""
    from handover_sim import paths

    table = _table()
    inside = str(paths.ROOT / "experiments" / ".." / "objects" / "shapes" / "bun_70x50.toml")
    table.loc[table["object"] == "o1", "object"] = inside
    table.loc[table["object"] == "o2", "object"] = "/elsewhere/lemon.toml"
    breakdown = summarise(table)["breakdown"]["object"]
    assert "objects/shapes/bun_70x50.toml" in breakdown and inside not in breakdown
    assert "/elsewhere/lemon.toml" in breakdown and "o3" in breakdown  # outside: as given; names kept
