"""Success-rate regression: the paper's result and failure modes, from the physics.

The reduced protocol (experiments/regression.toml, 90 study trials, a few minutes on
2 cores) checks the ranking with bounds widened for its smaller sample; the full
360-trial protocol checks the issue's bounds.

The reduced one is in the default run (about 2 minutes on 2 cores); the full one is
marked slow (about 7 minutes; also `handover-sim bench protocol`).

In the reference environment (the locked packages of requirements/lock.txt, and the
Python, BLAS kernel and numba target recorded in experiments/reference/environment.toml)
both must also reproduce their reference tables cell for cell; in another environment
the test says what differs and checks the ranking ranges only.
"""

import warnings

import pandas as pd
import pytest

from handover_sim.experiment.reference import compare_to_reference, reference_differences
from handover_sim.experiment.report import summarise
from handover_sim.experiment.runner import run_protocol


def check_reference(table: pd.DataFrame, name: str) -> None:
    """Cell for cell against the reference in the locked environment; elsewhere a warning
    naming the packages that differ (the ranges of `check_result` still hold)."""
    differences = reference_differences(name)
    if differences:
        warnings.warn(f"not the reference environment ({'; '.join(differences)}): the {name} table is checked "
                      f"against ranges only, not cell for cell against experiments/reference/{name}.csv")
        return
    comparison = compare_to_reference(table, name)
    moved = sorted({t for t, *_ in comparison.cells})
    assert comparison.identical, (f"{len(moved)} trials differ from experiments/reference/{name}.csv, e.g. "
                                  f"{comparison.cells[:5]}; missing: {comparison.missing_trials[:5]}")


def _failure_modes(table: pd.DataFrame) -> dict[str, pd.DataFrame]:
    return {m: g for m, g in table.groupby("method")}


def check_result(table: pd.DataFrame, *, active_min: float, baseline_range: tuple[float, float],
                 margin: float, slower_than: tuple[str, ...] = ("force_thr", "weight_thr")) -> None:
    summary = summarise(table)
    rates = {m: v["success_rate"] for m, v in summary["methods"].items()}
    assert summary["sim_errors"] == 0, summary["failures"]
    assert rates["active_sensing"] >= active_min, rates
    for baseline in ("force_thr", "weight_thr"):
        lo, hi = baseline_range
        assert lo <= rates[baseline] <= hi, rates
        assert rates["active_sensing"] >= rates[baseline] + margin, rates
    by_method = _failure_modes(table)
    # ForceThr: mostly premature releases, soon after the first contact.
    force = by_method["force_thr"]
    premature = force[force["outcome"] == "premature_release"]
    assert len(premature) > (force["outcome"] == "no_release").sum()
    assert premature["handover_time_s"].median() < 0.5
    # WeightThr: premature releases of light objects and no releases of heavy ones.
    weight = by_method["weight_thr"]
    assert ((weight["outcome"] == "premature_release") & (weight["weight_class"] == "light")).any()
    assert ((weight["outcome"] == "no_release") & (weight["weight_class"] == "heavy")).any()
    # ActiveSensing probes before it lets go: longer handovers than the baselines.
    times = {m: v["handover_time_s"]["median"] for m, v in summary["methods"].items()}
    for baseline in slower_than:
        assert times["active_sensing"] > times[baseline], times


def test_reduced_protocol_ranking_and_failure_modes(tmp_path):
    table = run_protocol("regression", tmp_path / "run", workers=2, record="none", progress=False)
    assert len(table) == 90
    check_reference(table, "regression")
    # Handover time against force_thr only: weight_thr's median over ~60 released trials
    # mixes instant premature releases with pull-triggered ones 1–3 s after the touch and
    # lands either side of active_sensing's (0.90 vs 0.76 s here; 0.43 vs 0.79 s on the
    # full protocol, which checks both).
    check_result(table, active_min=0.9, baseline_range=(0.45, 0.85), margin=0.15, slower_than=("force_thr",))


@pytest.mark.slow
def test_full_paper_protocol(tmp_path):
    table = run_protocol("paper", tmp_path / "run", workers=2, record="none", progress=False)
    # the paper's 360 and the learned baselines' 240, and beside each the oracle under the same draw
    assert len(table) == 1200 and (table["method"] == "oracle").sum() == 600
    check_reference(table, "paper")
    check_result(table, active_min=0.95, baseline_range=(0.55, 0.80), margin=0.20)
