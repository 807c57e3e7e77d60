"""Diagnostic trials in a report, and the headroom they measure.

A diagnostic (the experiment's `diagnostics`, e.g. the oracle release, which lets go at
the first step the ground-truth firm-grasp label holds) is not a compared method: the
report shows it apart, never in rankings or paired comparisons. What it gives is the
headroom of each method trial: the oracle trial under the same draw (same participant,
object and seed: the same human plan and parameters, start pose and sensor noise) says
whether any release rule could have succeeded there. A method's failure is then

- **own**: the oracle succeeded under that draw — a better decision would have passed;
- **nobody could**: the oracle failed too — the person, the object or the gripper's
  latency after the decision, not the release rule;
- **unpaired**: no diagnostic trial met that draw (a run without diagnostics, or one
  still running).

Per participant × object cell the report gives the oracle's successes over its draws
(one draw with "common" pairing, one per method trial with "independent").
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from handover_sim.experiment.document import Section, Table

__all__ = ["diagnostic_methods", "headroom", "headroom_sections"]

#: Groupings of the failure split (row column, label in the report).
GROUPS = (("weight_class", "weight class"), ("first_behaviour", "first behaviour"), ("object", "object"))


def diagnostic_methods(table: pd.DataFrame) -> list[str]:
    """Methods of the table that are diagnostics: rows flagged `diagnostic` (the plan's
    diagnostic trials), or a registered policy that reads the ground truth (tables from
    before the flag, single trials)."""
    from handover_sim.errors import ConfigError
    from handover_sim.policy import registry

    flagged = set(table.loc[table["diagnostic"].fillna(False).astype(bool), "method"]) if "diagnostic" in table else set()
    out = []
    for method in dict.fromkeys(table["method"]):
        try:
            reads_truth = registry.get(str(method)).uses_ground_truth
        except ConfigError:  # a path or module:Class; only the row flag can tell
            reads_truth = False
        if method in flagged or reads_truth:
            out.append(method)
    return out


def headroom(valid: pd.DataFrame, methods: list[str], diagnostic: str) -> dict[str, Any] | None:
    """Each method's failures split by what `diagnostic` did under the same draw, by
    group, and the diagnostic's success per participant × object cell; None if the
    table has no seeds to pair on."""
    if "seed" not in valid or "object" not in valid:
        return None
    keys = ["participant", "object", "seed"]
    oracle = (valid[valid["method"] == diagnostic].assign(oracle_ok=lambda t: t["outcome"] == "success")
              .drop_duplicates(keys)[keys + ["oracle_ok"]])
    trials = valid[valid["method"].isin(methods)].merge(oracle, on=keys, how="left")
    failed = trials[trials["outcome"] != "success"]
    split = {m: _split(failed[failed["method"] == m]) | {"trials": int((trials["method"] == m).sum())}
             for m in methods}
    by_group = {}
    for column, _ in GROUPS:
        if column in failed:
            by_group[column] = {str(g): {m: _split(rows[rows["method"] == m]) for m in methods}
                                for g, rows in failed.groupby(failed[column].astype(str))}
    cells = valid[valid["method"] == diagnostic].groupby(["participant", "object"])["outcome"]
    per_cell = [{"participant": p, "object": o, "oracle_success": int((s == "success").sum()), "draws": int(len(s))}
                for (p, o), s in cells]
    return {"diagnostic": diagnostic, "methods": split, "by": by_group, "cells": per_cell,
            "cells_passed": sum(c["oracle_success"] == c["draws"] for c in per_cell),
            "cells_failed_once": sum(c["oracle_success"] < c["draws"] for c in per_cell)}


def _split(failed: pd.DataFrame) -> dict[str, int]:
    ok = failed["oracle_ok"]
    return {"failures": int(len(failed)), "own": int((ok == True).sum()),  # noqa: E712 (NaN = unpaired)
            "nobody_could": int((ok == False).sum()), "unpaired": int(ok.isna().sum())}  # noqa: E712


def headroom_sections(room: dict[str, Any]) -> list[Section]:
    """The headroom sections of the report (report.md and report.html)."""
    d = room["diagnostic"]
    methods = list(room["methods"])
    out = [Section(f"Headroom: each method's failures against the {d} under the same draw", (
        f"own = the {d} succeeded with the same participant, object and seed (a better release decision would "
        f"have passed); nobody could = the {d} failed too (the person, the object or the gripper, not the "
        "release rule); unpaired = no diagnostic trial met that draw.",
        Table(columns=("method", "trials", "failures", "own", "nobody could", "unpaired"),
              rows=tuple((m, str(s["trials"]), str(s["failures"]), str(s["own"]), str(s["nobody_could"]),
                          str(s["unpaired"])) for m, s in room["methods"].items()))))]
    for column, label in GROUPS:
        table = room["by"].get(column)
        if not table:
            continue
        rows = tuple((group, *(f"{per[m]['own']} / {per[m]['nobody_could']}"
                               + (f" (+{per[m]['unpaired']} unpaired)" if per[m]["unpaired"] else "")
                               if per[m]["failures"] else "–" for m in methods)) for group, per in table.items())
        out.append(Section(f"Failures by {label}: own / nobody could", (Table(columns=(label, *methods), rows=rows),),
                           level=3))
    cells = room["cells"]
    out.append(Section(f"Participant × object cells the {d} did not always pass", (
        f"{room['cells_passed']} of {len(cells)} cells: the {d} succeeded at every draw; the others:",
        Table(columns=("participant", "object", f"{d} successes / draws"),
              rows=tuple((c["participant"], c["object"], f"{c['oracle_success']} / {c['draws']}")
                         for c in cells if c["oracle_success"] < c["draws"]))), level=3))
    return out
