"""The report of a sweep folder: for each axis, every method's success rate (95 % CI)
and handover time against the axis value; at each point, the best method and whether
active_sensing leads both baselines by at least 20 points (ranking stability).

Rates, intervals and handover times are those of the run report
(`handover_sim.experiment.report.method_summaries`: a t interval over per-participant rates),
computed on each point's trials, and for an axis value on the trials of every point
with that value (pooled over the other axes). A trial shared by two points (run once,
`experiment/sweep_share.py`) counts at each of them. A participant is identified by its
population file and id, so two redrawn cohorts never merge into one person.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from handover_sim.errors import ConfigError
from handover_sim.experiment.document import Figure, Section, Table, to_markdown, write_html
from handover_sim.experiment.report import REPORT_JSON, REPORT_MD, method_summaries
from handover_sim.experiment.sweep import is_sweep_folder, read_sweep_metadata
from handover_sim.experiment.sweep_share import sweep_table

#: The method the sweep asks about and its baselines.
SUBJECT = "active_sensing"
BASELINES = ("force_thr", "weight_thr")
#: The issue's criterion for "the ranking holds": the subject's success rate at least
#: this far above both baselines' (a rate difference: 0.20 = 20 percentage points).
LEAD = 0.20
RANKING_PNG = "sweep_ranking.png"


def _methods(people: pd.DataFrame) -> dict[str, Any]:
    """Per method: success rate, CI, n and handover time, by the run report's rules
    (`people`: participants named `<population>:<id>`)."""
    out = {}
    for name, m in method_summaries(people).items():
        out[name] = {"success_rate": _clean(m["success_rate"]), "ci95": [_clean(x) for x in m["ci95"]], "n": m["n"],
                     "participants": m["participants"], "handover_time_s": {
                         "median": _clean(m["handover_time_s"]["median"]),
                         "iqr": [_clean(x) for x in m["handover_time_s"]["iqr"]], "n": m["handover_time_s"]["n"]}}
    return out


def _clean(x: Any) -> Any:
    return None if isinstance(x, float) and math.isnan(x) else x


def ranking(methods: dict[str, Any]) -> dict[str, Any]:
    """The best method(s) and the subject's lead over the better baseline."""
    rates = {k: v["success_rate"] for k, v in methods.items() if v["success_rate"] is not None}
    top = max(rates.values()) if rates else None
    best = [k for k, r in rates.items() if r == top]
    margin = None
    if SUBJECT in rates and all(b in rates for b in BASELINES):
        margin = rates[SUBJECT] - max(rates[b] for b in BASELINES)
    return {"best": best, "lead": margin, "holds": None if margin is None else bool(margin >= LEAD - 1e-12)}


def summarise_sweep(directory: str | Path) -> dict[str, Any]:
    """Everything the sweep report shows, as plain data (the `--json` output)."""
    directory = Path(directory)
    meta = read_sweep_metadata(directory)
    table = sweep_table(directory, meta)
    if not len(table):
        raise ConfigError("no trials in the sweep's results table yet", file=directory)
    table = table.assign(participant=table["population"].astype(str) + ":" + table["participant"].astype(str))
    # Row positions per point, found once (a filter per point would read the whole table
    # once per point: quadratic in a large sweep).
    at = table.groupby("point", sort=False).indices

    def rows_of(ids: list[str]) -> pd.DataFrame:
        found = [at[i] for i in ids if i in at]
        return table.iloc[np.sort(np.concatenate(found))] if found else table.iloc[:0]

    points = []
    for p in meta["points"]:
        rows = rows_of([p["id"]])
        entry = {"id": p["id"], "axes": p["axes"], "trials": int(len(rows)), "planned": p["trials"]}
        if len(rows):
            entry["methods"] = _methods(rows)
            entry |= ranking(entry["methods"])
        else:
            entry["methods"] = {}
        points.append(entry)
    by_axis = {}
    for axis in meta["axes"]:
        key, entries = axis["key"], []
        for value in axis["values"]:
            ids = [p["id"] for p in meta["points"]
                   if key in p["axes"] and json.dumps(p["axes"][key]) == json.dumps(value)]
            rows = rows_of(ids)
            if len(rows):
                entries.append({"value": value, "points": ids, "methods": _methods(rows)})
        by_axis[key] = entries
    ranked = [p for p in points if p.get("holds") is not None]
    return {"sweep": meta["name"], "experiment": meta["experiment"], "combine": meta["combine"],
            "trials": int(len(table)), "planned": meta["trials"], "axes": meta["axes"], "points": points,
            "by_axis": by_axis, "stability": {"criterion": f"{SUBJECT} ≥ {round(100 * LEAD)} points above "
                                                           f"{' and '.join(BASELINES)}",
                                              "holds": sum(p["holds"] for p in ranked), "points": len(ranked)}}


def _pct(x: Any) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def _value(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, str) else v


def markdown(summary: dict[str, Any]) -> str:
    """The sweep report as Markdown (report.md, and what `report` prints)."""
    return to_markdown(sections(summary))


def sections(summary: dict[str, Any]) -> list[Section]:
    """The sweep report's sections, rendered as report.md and report.html: a table per
    axis with its plot, then the ranking stability with its plot."""
    plots = set(summary.get("plots") or [])
    out = [Section(f"Sweep {summary['sweep']}", (
        f"{summary['trials']} of {summary['planned']} trials; base experiment {summary['experiment']}, "
        f"{summary['combine']} of {len(summary['axes'])} axes, {len(summary['points'])} points. "
        "Success rates in %, 95 % CI across participants (t interval); handover time median in s.",), level=1)]
    for key, entries in summary["by_axis"].items():
        methods = list(dict.fromkeys(m for e in entries for m in e["methods"]))
        rows = []
        for e in entries:
            cells = []
            for m in methods:
                s = e["methods"].get(m)
                cells += ["–", "–"] if s is None else [
                    f"{_pct(s['success_rate'])} ({_pct(s['ci95'][0])}–{_pct(s['ci95'][1])})",
                    "–" if s["handover_time_s"]["median"] is None else f"{s['handover_time_s']['median']:.2f}"]
            n = sum(s["n"] for s in e["methods"].values())
            rows.append((_value(e["value"]), *cells, str(n)))
        table = Table(columns=("value", *(c for m in methods for c in (f"{m} success (CI)", f"{m} time")), "n"),
                      rows=tuple(rows))
        figure = (Figure(plot_name(key), f"Success rate and handover time against {key}"),) \
            if plot_name(key) in plots else ()
        out.append(Section(key, (table, *figure)))
    st = summary["stability"]
    axes = [a["key"] for a in summary["axes"]]
    rows = []
    for p in summary["points"]:
        lead = p.get("lead")
        holds = {True: "yes", False: "no", None: "–"}[p.get("holds")]
        rows.append((p["id"], *(_value(p["axes"][a]) if a in p["axes"] else "base" for a in axes),
                     ", ".join(p.get("best", [])) or "–", "–" if lead is None else f"{100 * lead:+.1f}", holds,
                     f"{p['trials']}/{p['planned']}"))
    figure = (Figure(RANKING_PNG, f"{SUBJECT}'s lead over the better baseline at each point"),) \
        if RANKING_PNG in plots else ()
    out.append(Section("Ranking stability", (
        f"Criterion: {st['criterion']}; it holds at {st['holds']} of {st['points']} points.",
        Table(columns=("point", *axes, "best", "lead (points)", "holds", "trials"), rows=tuple(rows)), *figure)))
    return out


def plot_name(key: str) -> str:
    return "sweep_" + re.sub(r"[^A-Za-z0-9_-]+", "_", key) + ".png"


def write_sweep_report(directory: str | Path) -> dict[str, Any]:
    """Build report.md, report.json, one PNG per axis and report.html in the sweep folder."""
    from handover_sim.viz.sweep_plots import axis_plot, ranking_plot

    directory = Path(directory)
    if not is_sweep_folder(directory):
        raise ConfigError("not a sweep folder (no sweep.json)", file=directory)
    summary = summarise_sweep(directory)
    summary["plots"] = []
    for key, entries in summary["by_axis"].items():
        if entries:
            axis_plot(key, entries, directory / plot_name(key))
            summary["plots"].append(plot_name(key))
    if any(p.get("lead") is not None for p in summary["points"]):
        ranking_plot(summary["points"], lead=LEAD, subject=SUBJECT, path=directory / RANKING_PNG)
        summary["plots"].append(RANKING_PNG)
    document = sections(summary)
    (directory / REPORT_MD).write_text(to_markdown(document))
    (directory / REPORT_JSON).write_text(json.dumps(summary, indent=2, default=str) + "\n")
    write_html(document, directory)
    return summary


__all__ = ["markdown", "ranking", "sections", "summarise_sweep", "write_sweep_report"]
