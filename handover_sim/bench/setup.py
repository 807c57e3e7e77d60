"""``handover-sim bench setup``: one set-up per paired cell against a set-up per trial.

Runs one common-pairing experiment twice in this process, back to back, into temporary
folders: every trial simulating its own set-up (`run_protocol(share_setups=False)`),
then one set-up per paired cell, the other methods restored from its snapshot
(`handover_sim.trial.setup_share`). Prints the wall and CPU time of each (this process
and its workers), the set-ups simulated, the share of simulated time the set-ups take,
and whether the two tables are identical in every column but the wall-time ones.
`--experiment` (default: smoke as common pairing, 2 participants × 2 objects × 3
methods; an experiment with independent pairing is run with ``--set pairing=common``
too), `--workers` (default 2), `--rounds` (runs each way, interleaved: default 1). Also
the CPU of one set-up simulated and restored in this process, which the machine's load
moves less than a whole run's.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["run"]


def _setup_costs(cell, repeats: int = 5) -> tuple[float, float, float]:
    """One physical set-up of `cell`'s first trial: its simulated seconds (MuJoCo's
    clock after it), the CPU seconds of simulating it and of restoring it into the cell's
    next trial (median of `repeats`, in this process)."""
    from handover_sim.trial.loop import Trial
    from handover_sim.trial.setup_share import SetupShare

    simulate, restore, simulated_s = [], [], 0.0
    for _ in range(repeats):
        share, trial = SetupShare(), Trial(cell[0])
        start = time.process_time()
        trial.setup(share)
        simulate.append(time.process_time() - start)
        simulated_s = float(trial.data.time)
        other = Trial(cell[1 % len(cell)])
        start = time.process_time()
        other.setup(share)
        restore.append(time.process_time() - start)
    return simulated_s, float(np.median(simulate)), float(np.median(restore))


def run(args: Any) -> int:
    import pandas as pd

    from handover_sim.experiment.plan import plan_jobs
    from handover_sim.experiment.protocol import load_experiment, resolve_names
    from handover_sim.experiment.runner import paired_cells, run_protocol
    from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS

    experiment = args.experiment or "smoke"
    overrides = {"pairing": "common"}
    config = load_experiment(experiment, overrides)
    jobs = plan_jobs(config, resolve_names(config))
    cells = paired_cells(jobs)
    setup_s, simulate_cpu, restore_cpu = _setup_costs(cells[0])
    rounds = max(1, getattr(args, "rounds", 1) or 1)
    figures, tables = {False: [0.0, 0.0], True: [0.0, 0.0]}, {}
    with tempfile.TemporaryDirectory(prefix="handover-bench-setup-") as tmp:
        # Rounds in the order separate, shared, shared, separate, … (load drifts cancel).
        order = [share for r in range(rounds) for share in ((False, True) if r % 2 == 0 else (True, False))]
        for i, share in enumerate(order):
            start, cpu_start = time.perf_counter(), os.times()
            table = run_protocol(experiment, Path(tmp) / f"run-{i}", workers=args.workers, record="none",
                                 progress=False, overrides=overrides, share_setups=share)
            wall, cpu_end = time.perf_counter() - start, os.times()
            cpu = sum(getattr(cpu_end, k) - getattr(cpu_start, k)
                      for k in ("user", "system", "children_user", "children_system"))
            figures[share][0] += wall / rounds
            figures[share][1] += cpu / rounds
            tables.setdefault(share, table)
    sim = float(tables[False]["sim_time_s"].astype(float).sum())
    n = len(jobs)
    print(f"experiment {experiment} (pairing common): {n} trials in {len(cells)} paired cells, "
          f"{args.workers} workers, {rounds} round(s) each way (means); a set-up is {setup_s:.3f} simulated s, "
          f"the trials' loops {sim:.0f} s in all")
    print(f"one set-up in this process: simulated {1e3 * simulate_cpu:.1f} ms CPU, restored {1e3 * restore_cpu:.2f} ms "
          f"(median of 5): {n - len(cells)} restores save ≈ {(n - len(cells)) * (simulate_cpu - restore_cpu):.1f} s CPU")
    for share, label in ((False, "a set-up per trial"), (True, "a set-up per cell")):
        setups = len(cells) if share else n
        share_of = setups * setup_s / (setups * setup_s + sim)
        wall, cpu = figures[share]
        print(f"{label:>18}: wall {wall:6.1f} s, CPU {cpu:6.1f} s; {setups} set-ups simulated, "
              f"{100 * share_of:.1f} % of simulated time in set-up")
    (wall0, cpu0), (wall1, cpu1) = figures[False], figures[True]
    print(f"saving: wall {100 * (1 - wall1 / wall0):.1f} %, CPU {100 * (1 - cpu1 / cpu0):.1f} %")
    drop = [c for c in NONDETERMINISTIC_COLUMNS if c in tables[False]]
    a, b = (tables[k].drop(columns=drop).reset_index(drop=True) for k in (False, True))
    try:
        pd.testing.assert_frame_equal(a, b, check_exact=True)
        same = True
    except AssertionError as err:
        same, why = False, str(err).splitlines()[:3]
    print("rows identical (every column but " + ", ".join(drop) + ")" if same else f"rows DIFFER: {why}")
    return 0 if same else 1
