"""Plots of a sweep: per axis, each method's success rate with its 95 % CI band and
its median handover time (with the interquartile band) against the axis value."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

#: One colour per method, the same as the run report's bar chart.
COLOURS = {"active_sensing": "#1f77b4", "force_thr": "#ff7f0e", "weight_thr": "#2ca02c"}
_OTHER = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


def _nan(x: Any) -> float:
    return np.nan if x is None else float(x)


def axis_plot(key: str, entries: list[dict[str, Any]], path: Path) -> None:
    """`entries`: `[{"value", "methods": {name: {"success_rate", "ci95", "handover_time_s"}}}]`.

    A numeric axis is drawn on a numeric x axis with bands; anything else (lists,
    names, cohort seeds — which have no order) as categories with error bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    values = [e["value"] for e in entries]
    numeric = key != "cohort_seed" and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    x = np.array(values, dtype=float) if numeric else np.arange(len(values), dtype=float)
    methods = list(dict.fromkeys(m for e in entries for m in e["methods"]))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(5.5, 6.0), dpi=150, sharex=True)
    for i, name in enumerate(methods):
        colour = COLOURS.get(name, _OTHER[i % len(_OTHER)])
        stats = [e["methods"].get(name) for e in entries]
        rate = np.array([np.nan if s is None else _nan(s["success_rate"]) for s in stats]) * 100
        lo = np.array([np.nan if s is None else _nan(s["ci95"][0]) for s in stats]) * 100
        hi = np.array([np.nan if s is None else _nan(s["ci95"][1]) for s in stats]) * 100
        if numeric:
            top.plot(x, rate, "o-", color=colour, label=name)
            top.fill_between(x, lo, hi, color=colour, alpha=0.15, linewidth=0)
        else:
            shift = (i - (len(methods) - 1) / 2) * 0.12
            top.errorbar(x + shift, rate, yerr=np.vstack([rate - lo, hi - rate]), fmt="o", color=colour,
                         capsize=3, label=name)
        med = np.array([np.nan if s is None else _nan(s["handover_time_s"]["median"]) for s in stats])
        q1 = np.array([np.nan if s is None else _nan(s["handover_time_s"]["iqr"][0]) for s in stats])
        q3 = np.array([np.nan if s is None else _nan(s["handover_time_s"]["iqr"][1]) for s in stats])
        if numeric:
            bottom.plot(x, med, "o-", color=colour, label=name)
            bottom.fill_between(x, q1, q3, color=colour, alpha=0.15, linewidth=0)
        else:
            bottom.errorbar(x + shift, med, yerr=np.vstack([med - q1, q3 - med]), fmt="o", color=colour, capsize=3)
    top.set_ylim(0, 105)
    top.set_ylabel("success rate (%)")
    top.set_title(f"Success rate (95 % CI across participants) against {key}", fontsize=8)
    top.legend(fontsize=7, loc="best")
    bottom.set_ylabel("handover time (s)")
    bottom.set_title("Handover time: median and interquartile range", fontsize=8)
    bottom.set_xlabel(key, fontsize=8)
    if not numeric:
        bottom.set_xticks(x, [str(v) for v in values], fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def ranking_plot(points: list[dict[str, Any]], *, lead: float, subject: str, path: Path) -> None:
    """At each point, the subject's lead over the better baseline (percentage points),
    with the line it must reach for the ranking to hold."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [p for p in points if p.get("lead") is not None]
    labels = [p["id"] for p in shown]
    leads = np.array([p["lead"] for p in shown], dtype=float) * 100
    fig, ax = plt.subplots(figsize=(max(4.0, 0.18 * len(shown) + 1.5), 3.2), dpi=150)
    ax.bar(np.arange(len(shown)), leads, color=["#1f77b4" if v >= lead * 100 - 1e-9 else "#d62728" for v in leads])
    ax.axhline(lead * 100, color="k", linestyle="--", linewidth=0.8)
    ax.axhline(0, color="k", linewidth=0.5)
    ax.set_xticks(np.arange(len(shown)), labels, rotation=90, fontsize=5 if len(shown) > 30 else 7)
    ax.set_ylabel("lead over the better baseline (points)", fontsize=7)
    ax.set_title(f"{subject}: lead at each point (dashed: {lead * 100:.0f} points)", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
