"""The report of a run, built from its trial table (`trials/`) alone (a separate step from
running): per-method success rates with 95 % confidence intervals across participants
(t interval over per-participant rates, as the paper's figure), outcome counts,
handover times, breakdowns by object, weight class and behaviour, and the failures.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from handover_sim.errors import ConfigError, HandoverSimError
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


def _method_order(table: pd.DataFrame) -> list[str]:
    preferred = ["active_sensing", "force_thr", "weight_thr"]
    present = list(dict.fromkeys(table["method"]))
    return [m for m in preferred if m in present] + [m for m in present if m not in preferred]


def summarise(table: pd.DataFrame) -> dict[str, Any]:
    """Everything the report shows, as plain data (the `--json` output)."""
    if not len(table):
        raise ConfigError("no trials in the results table yet")
    valid = table[table["outcome"] != "sim_error"]
    methods: dict[str, Any] = {}
    for method in _method_order(table):
        rows = table[table["method"] == method]
        ok = valid[valid["method"] == method]
        per_participant = ok.groupby("participant")["outcome"].apply(lambda s: float((s == "success").mean()))
        lo, hi = t_interval(per_participant.to_numpy())
        # Handover time: first human contact → release decision, for releases after a contact.
        times = ok["handover_time_s"].dropna().to_numpy(dtype=float)
        methods[method] = {
            "n": int(len(ok)),
            "success_rate": float((ok["outcome"] == "success").mean()) if len(ok) else math.nan,
            "ci95": [lo, hi],
            "participants": int(per_participant.size),
            "per_participant": {k: v for k, v in per_participant.items()},
            "outcomes": {o: int((rows["outcome"] == o).sum()) for o in OUTCOMES},
            "handover_time_s": {
                "median": float(np.median(times)) if len(times) else math.nan,
                "iqr": [float(np.percentile(times, 25)), float(np.percentile(times, 75))] if len(times) else [math.nan] * 2,
                "n": int(len(times)),
            },
        }
    breakdown = {}
    for key in ("weight_class", "first_behaviour", "object"):
        if key in valid:
            grouped = valid.groupby([key, "method"])["outcome"].apply(lambda s: float((s == "success").mean()))
            breakdown[key] = {str(k): {m: grouped[(k, m)] for m in methods if (k, m) in grouped}
                              for k in sorted(valid[key].astype(str).unique())}
    return {"trials": int(len(table)), "sim_errors": int((table["outcome"] == "sim_error").sum()),
            "methods": methods, "breakdown": breakdown, "failures": _failures(table)}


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
        if "firm_grasp" not in behaviours:
            return "never grasped; the participant gave up"
        return "grasped, but no release before the participant's patience ran out"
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


def markdown(summary: dict[str, Any], *, title: str = "handover_sim report") -> str:
    methods = summary["methods"]
    lines = [f"# {title}", "", f"{summary['trials']} trials"
             + (f", {summary['sim_errors']} simulation errors (excluded from rates)" if summary["sim_errors"] else ""),
             "", "| method | success | 95 % CI (participants) | n | premature | no release | sim error | "
             "handover time median (IQR) |", "|---|---|---|---|---|---|---|---|"]
    for name, m in methods.items():
        o, ht = m["outcomes"], m["handover_time_s"]
        lines.append(
            f"| {name} | {_fmt_pct(m['success_rate'])} | {_fmt_pct(m['ci95'][0])} – {_fmt_pct(m['ci95'][1])} | "
            f"{m['n']} | {o['premature_release']} | {o['no_release']} | {o['sim_error']} | "
            f"{ht['median']:.2f} s ({ht['iqr'][0]:.2f}–{ht['iqr'][1]:.2f}) |")
    for key, label in (("weight_class", "weight class"), ("first_behaviour", "first behaviour"), ("object", "object")):
        table = summary["breakdown"].get(key)
        if not table:
            continue
        lines += ["", f"## Success by {label}", "", "| " + label + " | " + " | ".join(methods) + " |",
                  "|---" * (len(methods) + 1) + "|"]
        for group, rates in table.items():
            lines.append(f"| {group} | " + " | ".join(_fmt_pct(rates.get(m, math.nan)) for m in methods) + " |")
    failures = summary["failures"]
    if failures:
        lines += ["", "## Failed trials", "", "| trial | outcome | behaviours | first contact s | release s | "
                  "peak lateral N | explanation |", "|---|---|---|---|---|---|---|"]
        for f in failures:
            lines.append(
                f"| {f['trial_id']} | {f['outcome']} | {f.get('behaviours', '')} | "
                f"{_num(f.get('first_contact_time_s'))} | {_num(f.get('release_time_s'))} | "
                f"{_num(f.get('peak_lateral_force_n'))} | {f['explanation']} |")
    return "\n".join(lines) + "\n"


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
    """Build report.md, report.json and the PNG in the run folder; return the summary."""
    folder = RunFolder(run_dir)
    if not folder.directory.is_dir():
        raise ConfigError("run folder not found", file=folder.directory)
    if not folder.trials_path.exists():
        raise ConfigError(f"no {folder.trials_path.name} in the run folder", file=folder.directory)
    summary = summarise(_read_trials(folder))
    try:
        experiment = folder.read_experiment() or {}
    except ValueError:  # a damaged experiment.json: the report needs only its name
        experiment = {}
    (folder.directory / REPORT_MD).write_text(markdown(summary, title=f"handover_sim: {experiment.get('name', folder.directory.name)}"))
    (folder.directory / REPORT_JSON).write_text(json.dumps(summary, indent=2, default=str) + "\n")
    bar_chart(summary, folder.directory / REPORT_PNG)
    return summary
