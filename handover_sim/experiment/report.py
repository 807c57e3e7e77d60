"""The report of a run, built from its trial table (`trials/`) alone (a separate step from
running): the run's non-default settings, per-method success rates with 95 %
confidence intervals across participants (t interval over per-participant rates, as
the paper's figure), diagnostics (the oracle) apart from the compared methods with the
headroom they measure (`headroom.py`), for each pair of methods the paired difference in success rate
(95 % t interval over per-participant differences) and an exact McNemar test on the
discordant participant × object trials, outcome counts, handover times, breakdowns by
object, weight class and behaviour, and the failures.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from handover_sim import paths
from handover_sim.errors import ConfigError, HandoverSimError
from handover_sim.experiment.document import Bullets, Figure, Section, Table, to_markdown, write_html
from handover_sim.experiment.headroom import diagnostic_methods, headroom, headroom_sections
from handover_sim.experiment.store import RunFolder

OUTCOMES = ("success", "premature_release", "no_release", "sim_error")
REPORT_MD = "report.md"
REPORT_JSON = "report.json"
REPORT_PNG = "success_rates.png"


def t_interval(rates: np.ndarray, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided t interval of the mean of per-participant rates, clipped to [0, 1]."""
    rates = np.asarray(rates, dtype=float)
    n = len(rates)
    mean = float(rates.mean()) if n else math.nan
    if n < 2:
        return (mean, mean)
    half = float(stats.t.ppf(0.5 + confidence / 2, n - 1) * rates.std(ddof=1) / math.sqrt(n))
    return (max(0.0, mean - half), min(1.0, mean + half))


def _flat(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out |= _flat(value, f"{prefix}{key}.")
        else:
            out[f"{prefix}{key}"] = value
    return out


def run_settings(table: pd.DataFrame) -> list[dict[str, Any]] | None:
    """The distinct non-default settings of the run's trials (dotted keys), each with
    its trial count; one entry with no settings when every trial ran the defaults;
    None for a table from before settings were recorded."""
    if "settings" not in table:
        return None
    counts = table["settings"].fillna("{}").value_counts(sort=False)
    return [{"settings": _flat(json.loads(text)), "trials": int(n)} for text, n in sorted(counts.items())]


def paired_comparisons(valid: pd.DataFrame, methods: list[str], confidence: float = 0.95) -> list[dict[str, Any]]:
    """For each pair of methods, over the participant × object cells both ran (no
    simulation error in either): the difference in success rate (first − second), a
    t interval over the per-participant differences of success rates, and an exact
    McNemar test (two-sided binomial test of the discordant cells against 1/2)."""
    success = valid.assign(ok=valid["outcome"] == "success").pivot_table(
        index=["participant", "object"], columns="method", values="ok", aggfunc="first")
    out = []
    for i, first in enumerate(methods):
        for second in methods[i + 1:]:
            if first not in success or second not in success:
                continue
            both = success[[first, second]].dropna().astype(bool)
            if not len(both):
                continue
            a, b = both[first], both[second]
            per_participant = (a.astype(float) - b.astype(float)).groupby(level="participant").mean()
            diffs = per_participant.to_numpy()
            mean = float(diffs.mean())
            if len(diffs) >= 2:
                half = float(stats.t.ppf(0.5 + confidence / 2, len(diffs) - 1) * diffs.std(ddof=1)
                             / math.sqrt(len(diffs)))
                ci = [max(-1.0, mean - half), min(1.0, mean + half)]
            else:
                ci = [mean, mean]
            only_first, only_second = int((a & ~b).sum()), int((~a & b).sum())
            discordant = only_first + only_second
            p = float(stats.binomtest(only_first, discordant, 0.5).pvalue) if discordant else 1.0
            out.append({"methods": [first, second], "cells": int(len(both)), "participants": int(len(diffs)),
                        "difference": mean, "ci95": ci, "only_first_success": only_first,
                        "only_second_success": only_second, "mcnemar_p": p})
    return out


def _method_order(table: pd.DataFrame) -> list[str]:
    preferred = ["active_sensing", "force_thr", "weight_thr"]
    present = list(dict.fromkeys(table["method"]))
    return [m for m in preferred if m in present] + [m for m in present if m not in preferred]


def method_summaries(table: pd.DataFrame) -> dict[str, Any]:
    """Per method: trials, success rate with its t interval over per-participant rates,
    outcome counts and handover times (simulation errors excluded from rates)."""
    valid = table[table["outcome"] != "sim_error"]
    success = valid["outcome"] == "success"
    methods: dict[str, Any] = {}
    for method in _method_order(table):
        rows = table[table["method"] == method]
        chosen = valid["method"] == method
        ok, ok_success = valid[chosen], success[chosen]
        per_participant = ok_success.groupby(ok["participant"]).mean()
        lo, hi = t_interval(per_participant.to_numpy(dtype=float))
        # Handover time: first human contact → release decision, for releases after a contact.
        times = ok["handover_time_s"].dropna().to_numpy(dtype=float)
        outcomes = rows["outcome"].value_counts()
        methods[method] = {
            "n": int(len(ok)),
            "success_rate": float(ok_success.mean()) if len(ok) else math.nan,
            "ci95": [lo, hi],
            "participants": int(per_participant.size),
            "per_participant": {k: float(v) for k, v in per_participant.items()},
            "outcomes": {o: int(outcomes.get(o, 0)) for o in OUTCOMES},
            "handover_time_s": {
                "median": float(np.median(times)) if len(times) else math.nan,
                "iqr": [float(np.percentile(times, 25)), float(np.percentile(times, 75))] if len(times) else [math.nan] * 2,
                "n": int(len(times)),
            },
        }
    return methods


def object_label(value: Any) -> Any:
    """How the report names an object: a catalogue name as it is; an object file inside the
    project relative to it (``objects/shapes/bun_70x50.toml``, the same from any checkout,
    instead of ``/home/…/experiments/../objects/…``); any other path as it is."""
    text = str(value)
    if not text.lower().endswith(".toml") or not os.path.isabs(text):
        return value
    try:
        return Path(os.path.normpath(text)).relative_to(paths.ROOT).as_posix()
    except ValueError:
        return text


def summarise(table: pd.DataFrame) -> dict[str, Any]:
    """Everything the report shows, as plain data (the `--json` output)."""
    if not len(table):
        raise ConfigError("no trials in the results table yet")
    if "object" in table:
        table = table.assign(object=table["object"].map(object_label))
    valid = table[table["outcome"] != "sim_error"]
    # Diagnostics (the oracle) apart from the compared methods: never ranked or paired.
    diagnostics = diagnostic_methods(table)
    stats_of = method_summaries(table)
    methods = {m: s for m, s in stats_of.items() if m not in diagnostics}
    breakdown = {}
    for key in ("weight_class", "first_behaviour", "object"):
        if key in valid:
            grouped = valid.groupby([key, "method"])["outcome"].apply(lambda s: float((s == "success").mean()))
            breakdown[key] = {str(k): {m: grouped[(k, m)] for m in stats_of if (k, m) in grouped}
                              for k in sorted(valid[key].astype(str).unique())}
    compared = valid[~valid["method"].isin(diagnostics)]
    paired = paired_comparisons(compared, list(methods)) if "object" in valid else []
    rooms = [r for d in diagnostics if (r := headroom(valid, list(methods), d)) is not None]
    return {"trials": int(len(table)), "sim_errors": int((table["outcome"] == "sim_error").sum()),
            "settings": run_settings(table), "methods": methods, "paired": paired, "breakdown": breakdown,
            "diagnostics": {d: stats_of[d] for d in diagnostics}, "headroom": rooms,
            "failures": _failures(table)}



#: Lateral observer force above which a push is called strong in explanations (N).
STRONG_LATERAL_N = 3.0


def explain(row: pd.Series) -> str:
    """One line on why a trial failed, from what was measured in it."""
    behaviours = str(row.get("behaviours", "")).split(">")
    lateral = float(row.get("peak_lateral_force_n", 0.0) or 0.0)
    outcome = row["outcome"]
    if outcome == "sim_error":
        return f"simulation error: {row.get('reason', '')}"
    if outcome == "no_release":
        reason = str(row.get("reason", "") or "")
        if row.get("intervention") == True or "patience" in reason:  # noqa: E712 (NumPy bools, NaN)
            if "firm_grasp" not in behaviours:
                return "never grasped; the participant gave up"
            return "grasped, but no release before the participant's patience ran out"
        grasped = "grasped" if "firm_grasp" in behaviours else "never grasped"
        return f"{grasped}; {reason}" if reason else f"{grasped}; no release"
    handover = row.get("handover_time_s")
    soon = handover is not None and not pd.isna(handover) and handover < 0.5
    last = next((b for b in reversed(behaviours) if b not in ("reach", "hold", "give_up")), "reach")
    what = {"reach": "a bump while reaching", "touch_from_below": "a touch from below",
            "lateral_push": "a lateral push", "firm_grasp": "a grasp not yet closed",
            "upward_pull": "a pull"}.get(last, last)
    text = f"released during {what}" + (" right after first contact" if soon else "")
    if last == "lateral_push" and lateral >= STRONG_LATERAL_N:
        text += f" (strong push, {lateral:.1f} N lateral: friction read as opposing forces)"
    return text


def _failures(table: pd.DataFrame) -> list[dict[str, Any]]:
    cols = [c for c in ("trial_id", "method", "object", "weight_class", "outcome", "reason", "behaviours",
                        "first_contact_time_s", "release_time_s", "handover_time_s", "peak_lateral_force_n",
                        "peak_force_n")
            if c in table]
    failed = table[table["outcome"] != "success"].copy()
    failed["explanation"] = [explain(row) for _, row in failed.iterrows()]
    return json.loads(failed[cols + ["explanation"]].to_json(orient="records"))


def _fmt_pct(x: float) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f} %"


def markdown(summary: dict[str, Any], *, title: str = "handover_sim report", run_dir: str = "RUN_DIR") -> str:
    """The report as Markdown (report.md, and what `report` prints)."""
    return to_markdown(sections(summary, title=title, run_dir=run_dir))


def sections(summary: dict[str, Any], *, title: str = "handover_sim report", run_dir: str = "RUN_DIR") -> list[Section]:
    """The report's sections, rendered as report.md and report.html; `run_dir` names the
    folder in the commands that open a failed trial's recording."""
    methods = summary["methods"]
    intro = (f"{summary['trials']} trials"
             + (f", {summary['sim_errors']} simulation errors (excluded from rates)" if summary["sim_errors"] else ""))
    overview = Table(columns=("method", *_STATS_COLUMNS), rows=tuple(_stats_row(n, m) for n, m in methods.items()))
    out = [Section(title, (intro,), level=1), *_settings_sections(summary),
           Section(None, (overview, Figure(REPORT_PNG, "Success rate per method, 95 % CI across participants")))]
    diagnostics = summary.get("diagnostics") or {}
    if diagnostics:
        out.append(Section("Diagnostics (not compared methods)", (
            "Release rules no robot could run (the oracle lets go at the first step the ground-truth firm-grasp "
            "label holds): the best any release rule could do with these draws. Never ranked or compared with "
            "the methods.",
            Table(columns=("diagnostic", *_STATS_COLUMNS),
                  rows=tuple(_stats_row(n, m) for n, m in diagnostics.items())))))
    for room in summary.get("headroom") or []:
        out += headroom_sections(room)
    paired = summary.get("paired") or []
    if paired:
        pairing = summary.get("pairing")
        out.append(Section("Paired comparisons" + (f" (pairing: {pairing})" if pairing else ""), (
            "Success-rate difference (first − second) over the participant × object cells both methods ran, "
            "95 % t interval over per-participant differences; exact McNemar test on the discordant cells.",
            Table(columns=("methods", "difference", "95 % CI", "cells", "only first succeeds",
                           "only second succeeds", "McNemar p"),
                  rows=tuple((f"{c['methods'][0]} − {c['methods'][1]}", f"{100 * c['difference']:+.1f} pp",
                              f"{100 * c['ci95'][0]:+.1f} – {100 * c['ci95'][1]:+.1f} pp", str(c["cells"]),
                              str(c["only_first_success"]), str(c["only_second_success"]), f"{c['mcnemar_p']:.3g}")
                             for c in paired)))))
    for key, label in (("weight_class", "weight class"), ("first_behaviour", "first behaviour"), ("object", "object")):
        table = summary["breakdown"].get(key)
        if not table:
            continue
        columns = [*methods, *diagnostics]
        out.append(Section(f"Success by {label}", (Table(
            columns=(label, *methods, *(f"{d} (diagnostic)" for d in diagnostics)), heat=True,
            rows=tuple((group, *(_fmt_pct(rates.get(m, math.nan)) for m in columns)) for group, rates in table.items())),)))
    failures = summary["failures"]
    if failures:
        recorded = [f"handover-sim view {run_dir} --web --trial {f['trial_id']}" if f.get("recording") else None
                    for f in failures]
        note = (f"Recorded failures open in a browser: `handover-sim view {run_dir} --web --trial ID` "
                "(`--failed` for all of them; without `--web`, in the desktop viewer).",) if any(recorded) else ()
        out.append(Section("Failed trials", (*note, Table(
            columns=("trial", "outcome", "reason", "behaviours", "first contact s", "release s", "peak lateral N",
                     "explanation"),
            rows=tuple((f["trial_id"], f["outcome"], str(f.get("reason") or "–"), str(f.get("behaviours", "")),
                        _num(f.get("first_contact_time_s")),
                        _num(f.get("release_time_s")), _num(f.get("peak_lateral_force_n")), f["explanation"])
                       for f in failures),
            command_column="open in the web viewer", commands=tuple(recorded) if any(recorded) else ()))))
    return out


_STATS_COLUMNS = ("success", "95 % CI (participants)", "n", "premature", "no release", "sim error",
                  "handover time median (IQR)")


def _stats_row(name: str, m: dict[str, Any]) -> tuple[str, ...]:
    o, ht = m["outcomes"], m["handover_time_s"]
    return (name, _fmt_pct(m["success_rate"]), f"{_fmt_pct(m['ci95'][0])} – {_fmt_pct(m['ci95'][1])}",
            str(m["n"]), str(o["premature_release"]), str(o["no_release"]), str(o["sim_error"]),
            f"{ht['median']:.2f} s ({ht['iqr'][0]:.2f}–{ht['iqr'][1]:.2f})")


def _settings_sections(summary: dict[str, Any]) -> list[Section]:
    groups = summary.get("settings")
    if groups is None:
        return []
    if all(not g["settings"] for g in groups):
        return [Section(None, ("Settings: the defaults (no robot, sensing, policy or trial setting changed).",))]
    items = []
    for g in groups:
        text = "; ".join(f"{k} = {json.dumps(v)}" for k, v in sorted(g["settings"].items())) or "the defaults"
        items.append(text + (f" ({g['trials']} trials)" if len(groups) > 1 else ""))
    return [Section("Settings (non-default)", (Bullets(tuple(items)),))]


def _num(x: Any) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.2f}"


def bar_chart(summary: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = summary["methods"]
    names = list(methods)
    rates = np.array([methods[n]["success_rate"] for n in names]) * 100
    lo = np.array([methods[n]["ci95"][0] for n in names]) * 100
    hi = np.array([methods[n]["ci95"][1] for n in names]) * 100
    fig, ax = plt.subplots(figsize=(4.5, 3.5), dpi=150)
    ax.bar(names, rates, color=["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd"][: len(names)],
           yerr=np.vstack([rates - lo, hi - rates]), capsize=6)
    for x, r in enumerate(rates):
        ax.text(x, min(r + 3, 103), f"{r:.1f}", ha="center", va="bottom", fontsize=8)
    ax.set_ylim(0, 110)
    ax.set_ylabel("success rate (%)")
    ax.set_title("Success rate, 95 % CI across participants", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


#: Columns the report cannot do without.
REQUIRED_COLUMNS = ("trial_id", "participant", "method", "outcome")


def _read_trials(folder: RunFolder) -> pd.DataFrame:
    """The run's results table; a damaged or foreign file is a clear ``ConfigError``."""
    try:
        table = folder.load()
    except HandoverSimError:
        raise
    except Exception as err:  # pyarrow's ArrowInvalid, OSError, … on a truncated or garbage file
        raise ConfigError(f"cannot read the results table ({type(err).__name__}: {err}); the file is damaged or "
                          "not a trials table — rerun into a new folder or restore it", file=folder.trials_path) from None
    missing = [c for c in REQUIRED_COLUMNS if c not in table.columns]
    if missing:
        raise ConfigError(f"not a trials table: missing column(s) {missing}; needs {list(REQUIRED_COLUMNS)}",
                          file=folder.trials_path)
    return table


def write_report(run_dir: str | Path) -> dict[str, Any]:
    """Build report.md, report.json, the PNG and report.html in the run folder; return the summary."""
    folder = RunFolder(run_dir)
    if not folder.directory.is_dir():
        raise ConfigError("run folder not found", file=folder.directory)
    if not folder.trials_path.exists():
        raise ConfigError(f"no {folder.trials_path.name} in the run folder", file=folder.directory)
    summary = summarise(_read_trials(folder))
    try:
        experiment = folder.read_experiment() or {}
    except (ValueError, ConfigError):  # a damaged experiment.json: the report needs only its name
        experiment = {}
    if experiment.get("pairing"):
        summary["pairing"] = experiment["pairing"]
    _add_recordings(summary, folder)
    document = sections(summary, title=f"handover_sim: {experiment.get('name', folder.directory.name)}",
                        run_dir=str(run_dir))
    bar_chart(summary, folder.directory / REPORT_PNG)
    (folder.directory / REPORT_MD).write_text(to_markdown(document))
    (folder.directory / REPORT_JSON).write_text(json.dumps(summary, indent=2, default=str) + "\n")
    write_html(document, folder.directory)
    return summary


def _add_recordings(summary: dict[str, Any], folder: RunFolder) -> None:
    """Each failure's recording in the run folder (relative path), where one was kept."""
    from handover_sim.viz.rrd import recording_path

    for failure in summary["failures"]:
        path = recording_path(folder.recordings, failure["trial_id"])
        if path.is_file():
            failure["recording"] = path.relative_to(folder.directory).as_posix()
