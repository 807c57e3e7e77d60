"""``handover-sim bench store``: the per-trial cost of appending to the trial table with
100 and with 20,000 trials already stored, measured side by side (interleaved rounds,
medians) in one run.

The rows are synthetic but shaped like real result rows: the columns of
`TrialSpec.to_row()` and `TrialResult.to_row()` plus the three columns `run_trial_row`
adds, with values of the same types. Two regimes are timed: one part per trial (a local
run, where trials finish seconds apart) and batched appends (a cluster, `FLUSH_ROWS`
trials per part). For context, the earlier store (rewrite the whole table per trial).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from handover_sim.trial.spec import TrialSpec
from handover_sim.experiment.store import FLUSH_ROWS, RunFolder
from handover_sim.versions import package_versions
from handover_sim.trial.result import TrialResult

SMALL, LARGE = 100, 20_000
#: Rows already stored are written in parts of this many rows (a realistic part size).
PREFILL_PART_ROWS = 100
ROUNDS = 7
SINGLE_PER_ROUND = 20


_VERSIONS = json.dumps(package_versions(), sort_keys=True)


def synthetic_row(i: int, rng: np.random.Generator) -> dict[str, Any]:
    """Row `i`: real column set, plausible values (a tenth of the trials fail)."""
    methods, objects = ("active_sensing", "force_thr", "weight_thr"), ("mug", "drink_can", "toothbrush")
    spec = TrialSpec(trial_id=f"P{i // 30:05d}/{objects[i % 3]}{i}/{methods[i % 3]}", experiment="bench",
                     participant=f"P{i // 30:05d}", population="study", object=objects[i % 3],
                     method=methods[i % 3], session_order=i % 30, plan_index=i, seed=int(rng.integers(2**62)))
    t = rng.uniform(0.5, 10.0, size=6)
    failed = i % 10 == 0
    result = TrialResult(
        outcome="no_release" if failed else "success", reason="timeout" if failed else "",
        released=not failed, firm=None if failed else bool(t[0] > 2), dropped=None if failed else False,
        first_contact_time_s=t[0], release_time_s=np.nan if failed else t[1], gripper_open_time_s=t[2],
        handover_time_s=t[3], end_time_s=t[4], load_n=t[5], peak_force_n=t[1], peak_force_up_n=t[2],
        peak_force_down_n=t[3], peak_lateral_force_n=t[4], squeeze_at_release_n=t[5], capacity_at_release_n=t[0],
        behaviours=["reach", "firm_grasp"], behaviour_events=[(0.0, "reach"), (float(t[0]), "firm_grasp")],
        start_tcp_m=tuple(rng.uniform(0.3, 0.7, size=3)), sim_time_s=t[4], wall_time_s=t[4] / 2,
    )
    return spec.to_row() | result.to_row() | {"weight_class": "light", "object_mass_kg": float(t[5] / 10),
                                                "versions": _VERSIONS}


class _Store:
    """A run folder with `stored` trials already in it, appended to in timed rounds."""

    def __init__(self, root: Path, stored: int, rng: np.random.Generator) -> None:
        self.path = root / f"stored-{stored}"
        self.rng = rng
        filler = RunFolder(self.path, flush_rows=PREFILL_PART_ROWS, flush_seconds=float("inf"))
        filler.prepare(resume=False)
        for first in range(0, stored, PREFILL_PART_ROWS):
            filler.append(synthetic_row(i, rng) for i in range(first, min(first + PREFILL_PART_ROWS, stored)))
        filler.close()
        self.next = stored
        start = time.perf_counter()
        self.folder = RunFolder(self.path, flush_seconds=float("inf"))
        self.folder.done_ids()
        self.open_s = time.perf_counter() - start

    def rows(self, n: int) -> list[dict[str, Any]]:
        rows = [synthetic_row(i, self.rng) for i in range(self.next, self.next + n)]
        self.next += n
        return rows

    def time_single(self) -> float:
        rows = self.rows(SINGLE_PER_ROUND)
        self.folder.flush_rows = 1
        start = time.perf_counter()
        for row in rows:
            self.folder.append([row])
            self.folder.flush()
        return (time.perf_counter() - start) / len(rows)

    def time_batched(self) -> float:
        rows = self.rows(FLUSH_ROWS)
        self.folder.flush_rows = FLUSH_ROWS
        start = time.perf_counter()
        for row in rows:
            self.folder.append([row])
        self.folder.flush()
        return (time.perf_counter() - start) / len(rows)


def _rewrite_cost(stored: int, root: Path, rng: np.random.Generator) -> float:
    """The earlier store: every append read the whole table and wrote it again."""
    path = root / f"whole-{stored}.parquet"
    pd.DataFrame([synthetic_row(i, rng) for i in range(stored)]).to_parquet(path, index=False)
    times = []
    for k in range(3):
        row = pd.DataFrame([synthetic_row(stored + k, rng)])
        start = time.perf_counter()
        table = pd.concat([pd.read_parquet(path), row], ignore_index=True)
        table.to_parquet(path, index=False)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def run(args: argparse.Namespace) -> int:
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory(prefix="handover-bench-store-") as tmp:
        root = Path(tmp)
        print(f"filling run folders with {SMALL} and {LARGE:,} synthetic trials "
              f"({len(synthetic_row(0, rng))} columns, parts of {PREFILL_PART_ROWS} rows) …")
        stores = {n: _Store(root, n, rng) for n in (SMALL, LARGE)}
        single = {n: [] for n in stores}
        batched = {n: [] for n in stores}
        for r in range(ROUNDS):  # interleaved, so machine noise hits both alike
            for n in (stores if r % 2 == 0 else reversed(list(stores))):
                single[n].append(stores[n].time_single())
            if r < 3:
                for n in stores:
                    batched[n].append(stores[n].time_batched())
        legacy = {n: _rewrite_cost(n, root, rng) for n in stores}
    cost_single = {n: statistics.median(v) for n, v in single.items()}
    cost_batched = {n: statistics.median(v) for n, v in batched.items()}
    for n, store in stores.items():
        print(f"{n:>6,} stored: one part per trial {cost_single[n] * 1e3:6.2f} ms/trial, "
              f"batched ({FLUSH_ROWS}/part) {cost_batched[n] * 1e3:6.3f} ms/trial, "
              f"opening the store (reading the stored ids) {store.open_s * 1e3:.0f} ms once")
    print(f"earlier store (rewrite the whole table per trial): {legacy[SMALL] * 1e3:.1f} ms/trial at {SMALL}, "
          f"{legacy[LARGE] * 1e3:.1f} ms/trial at {LARGE:,}")
    r_single = cost_single[LARGE] / cost_single[SMALL]
    r_batched = cost_batched[LARGE] / cost_batched[SMALL]
    print(f"append cost at {LARGE:,} over {SMALL} stored: one part per trial {r_single:.2f}, batched {r_batched:.2f} "
          f"(target ≤ 1.5) → ratio {max(r_single, r_batched):.2f}")
    return 0
