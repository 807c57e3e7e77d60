"""Diagnostics in the report and the headroom split (handover_sim/experiment/headroom.py):
the oracle is shown apart, never ranked or paired with the methods, and each method's
failures are split by what the oracle did under the same draw (participant, object, seed)."""

import pandas as pd

from handover_sim.experiment.headroom import diagnostic_methods, headroom
from handover_sim.experiment.report import markdown, summarise

#: (participant, object, weight class, method, seed, outcome): independent pairing, so
#: each method trial has its own seed and its own oracle trial under that seed.
TRIALS = [
    ("P1", "mug", "medium", "active_sensing", 11, "success"),
    ("P1", "mug", "medium", "force_thr", 12, "premature_release"),  # oracle 12 succeeded: own
    ("P1", "ball", "light", "active_sensing", 13, "no_release"),     # oracle 13 failed: nobody could
    ("P1", "ball", "light", "force_thr", 14, "premature_release"),  # oracle 14 failed: nobody could
    ("P2", "mug", "medium", "active_sensing", 21, "success"),
    ("P2", "mug", "medium", "force_thr", 22, "success"),
    ("P2", "ball", "light", "active_sensing", 23, "premature_release"),  # oracle 23 succeeded: own
    ("P2", "ball", "light", "force_thr", 24, "no_release"),             # no oracle trial: unpaired
]
ORACLE = {11: "success", 12: "success", 13: "no_release", 14: "premature_release", 21: "success",
          22: "success", 23: "success"}


def _table() -> pd.DataFrame:
    rows = []
    for p, o, w, m, seed, outcome in TRIALS:
        rows.append({"trial_id": f"{p}/{o}/{m}", "participant": p, "object": o, "weight_class": w, "method": m,
                     "seed": seed, "outcome": outcome, "first_behaviour": "firm_grasp", "diagnostic": False})
    for p, o, w, m, seed, _ in TRIALS:
        if seed in ORACLE:
            rows.append({"trial_id": f"{p}/{o}/oracle@{m}", "participant": p, "object": o, "weight_class": w,
                         "method": "oracle", "seed": seed, "outcome": ORACLE[seed], "first_behaviour": "firm_grasp",
                         "diagnostic": True})
    table = pd.DataFrame(rows)
    table["plan_index"] = range(len(table))
    return table.assign(reason="", behaviours="reach>firm_grasp", handover_time_s=1.0, release_time_s=2.0,
                        first_contact_time_s=1.0, peak_lateral_force_n=0.0, peak_force_n=1.0)


def test_the_oracle_is_a_diagnostic_by_its_flag_and_by_its_class():
    table = _table()
    assert diagnostic_methods(table) == ["oracle"]
    # a table from before the flag: the registered oracle reads the ground truth
    assert diagnostic_methods(table.drop(columns="diagnostic")) == ["oracle"]


def test_failures_split_into_own_nobody_could_and_unpaired():
    room = headroom(_table(), ["active_sensing", "force_thr"], "oracle")
    assert room["methods"]["active_sensing"] == {"failures": 2, "own": 1, "nobody_could": 1, "unpaired": 0,
                                                 "trials": 4}
    assert room["methods"]["force_thr"] == {"failures": 3, "own": 1, "nobody_could": 1, "unpaired": 1,
                                            "trials": 4}
    light = room["by"]["weight_class"]["light"]
    assert light["active_sensing"]["own"] == 1 and light["active_sensing"]["nobody_could"] == 1
    assert light["force_thr"] == {"failures": 2, "own": 0, "nobody_could": 1, "unpaired": 1}
    assert room["by"]["object"]["mug"]["force_thr"]["own"] == 1
    cells = {(c["participant"], c["object"]): (c["oracle_success"], c["draws"]) for c in room["cells"]}
    assert cells == {("P1", "mug"): (2, 2), ("P1", "ball"): (0, 2), ("P2", "mug"): (2, 2), ("P2", "ball"): (1, 1)}
    assert room["cells_passed"] == 3 and room["cells_failed_once"] == 1


def test_report_shows_the_oracle_apart_and_never_pairs_it():
    summary = summarise(_table())
    assert list(summary["methods"]) == ["active_sensing", "force_thr"]
    assert summary["diagnostics"]["oracle"]["success_rate"] == 5 / 7
    assert all("oracle" not in c["methods"] for c in summary["paired"])
    assert [c["methods"] for c in summary["paired"]] == [["active_sensing", "force_thr"]]
    text = markdown(summary)
    assert "## Diagnostics (not compared methods)" in text
    assert "| oracle | 71.4 % |" in text
    assert "| force_thr | 4 | 3 | 1 | 1 | 1 |" in text  # trials, failures, own, nobody could, unpaired
    assert "| P1 | ball | 0 / 2 |" in text and "| P1 | mug |" not in text
    ranking = text.split("## Diagnostics")[0]
    assert "| oracle |" not in ranking  # the compared methods' table has no oracle row
