"""``handover-sim bench scale``: what a 10^5-trial sweep costs the driver, without
simulating it — planning time per trial, the driver's peak memory, the number of part
files and the report's time, at 10^3, 10^4 and 10^5 trials, with their growth.

Each size runs in a fresh process (so its peak memory is its own): a sweep of the paper
protocol (`limit` = 250 trials per point, one `trial.max_duration_s` value per point:
every trial distinct, nothing shared) goes through `run_sweep` — the real planning,
content resolution, sharing check, store and table — with an executor that answers
each job with a synthetic row (`synthetic = True`: the job's identity columns and a
result drawn from its seed, no physics), then `write_sweep_report` builds the report
and plots. Everything is written to a temporary folder that is removed.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from handover_sim.experiment.plan import stable_id
from handover_sim.versions import package_versions
from handover_sim.trial.job import TrialJob
from handover_sim.trial.result import TrialResult

SIZES = (1_000, 10_000, 100_000)
#: Trials per point: the paper protocol (360 trials) cut with the sweep's `limit`, so
#: every size is a whole number of points (4, 40, 400) of the same plan.
PER_POINT = 250
_VERSIONS = json.dumps(package_versions(), sort_keys=True)
#: Success probability of the synthetic rows per method (plausible report figures; any
#: value would do, the bench times the driver).
_SUCCESS = {"active_sensing": 0.9, "force_thr": 0.6, "weight_thr": 0.5}


def synthetic_row(job: TrialJob) -> dict[str, Any]:
    """The job's row without simulation: its identity columns, a result drawn from its
    seed and method, `synthetic = True`."""
    spec = job.spec
    rng = np.random.default_rng([spec.seed, stable_id(spec.method)])
    t = rng.uniform(0.5, 10.0, size=6)
    ok = bool(rng.random() < _SUCCESS.get(spec.method, 0.5))
    result = TrialResult(
        outcome="success" if ok else "premature_release", reason="" if ok else "synthetic", released=True,
        firm=ok, dropped=not ok, first_contact_time_s=t[0], release_time_s=t[0] + t[1] / 10,
        gripper_open_time_s=t[2], handover_time_s=t[1] / 10, end_time_s=t[4], load_n=t[5], peak_force_n=t[1],
        behaviours=["reach", "firm_grasp"], behaviour_events=[(0.0, "reach"), (float(t[0]), "firm_grasp")],
        start_tcp_m=(0.5, 0.0, 0.4), sim_time_s=t[4], wall_time_s=0.0)
    return spec.to_row() | result.to_row() | {
        "weight_class": job.object.weight_class, "object_mass_kg": job.object.mass_kg, "versions": _VERSIONS,
        "settings": "{}", "synthetic": True}


class SyntheticExecutor:
    """Answers every job with `synthetic_row`; notes when the driver starts handing
    jobs over (the end of planning)."""

    def __init__(self) -> None:
        self.started: float | None = None

    def map_unordered(self, fn: Callable, items: Iterable[tuple[TrialJob, Any, Any]], **_: Any) -> Iterator[dict[str, Any]]:
        self.started = time.perf_counter()
        for job, _, _ in items:
            yield synthetic_row(job)


def _sweep_file(directory: Path, trials: int, per_point: int) -> Path:
    points = trials // per_point
    # Distinct caps so no two points share a trial (the worst case for the sharing check).
    values = [round(20.0 + 0.01 * i, 2) for i in range(points)]
    path = directory / "scale.toml"
    path.write_text(f'name = "scale"\nexperiment = "paper"\ncombine = "grid"\nlimit = {per_point}\n'
                    f'[[axis]]\nkey = "trial.max_duration_s"\nvalues = {values}\n')
    return path


def measure(trials: int, directory: Path, *, per_point: int = PER_POINT) -> dict[str, Any]:
    """One size, in this process: plan, store and report `trials` synthetic rows
    (`per_point` trials at each point)."""
    from handover_sim.experiment.store import RunFolder
    from handover_sim.experiment.sweep_report import write_sweep_report
    from handover_sim.experiment.sweep_run import run_sweep

    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    executor = SyntheticExecutor()
    start = time.perf_counter()
    table = run_sweep(_sweep_file(directory, trials, per_point), directory / "sweep", executor=executor,
                      progress=False)
    stored = time.perf_counter()
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    summary = write_sweep_report(directory / "sweep")
    reported = time.perf_counter()
    if len(table) != trials or not table["synthetic"].all() or summary["trials"] != trials:
        raise RuntimeError(f"expected {trials} synthetic rows, the table has {len(table)}")
    planning = (executor.started or stored) - start
    return {"trials": trials, "points": trials // per_point, "planning_s": planning,
            "planning_us_per_trial": 1e6 * planning / trials, "store_s": stored - (executor.started or stored),
            "parts": len(RunFolder(directory / "sweep").part_files()), "report_s": reported - stored,
            "peak_rss_mb": peak_rss / 1024, "driver_mb": (peak_rss - base_rss) / 1024}


def _growth(rows: list[dict[str, Any]], key: str) -> str:
    return ", ".join(f"×{b[key] / a[key]:.2f}" if a[key] > 0 else "–" for a, b in zip(rows, rows[1:]))


def run(args: argparse.Namespace) -> int:
    rows = []
    for trials in SIZES:
        with tempfile.TemporaryDirectory(prefix="handover-scale-") as tmp:
            done = subprocess.run([sys.executable, "-m", "handover_sim.bench.scale", str(trials), tmp],
                                  capture_output=True, text=True)
            if done.returncode != 0:
                print(done.stderr, file=sys.stderr)
                return done.returncode
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
        r = rows[-1]
        print(f"{r['trials']:>7} trials ({r['points']} points): planning {r['planning_s']:.1f} s "
              f"({r['planning_us_per_trial']:.0f} µs per trial), store {r['store_s']:.1f} s, {r['parts']} part files, "
              f"driver peak memory {r['driver_mb']:.0f} MB over {r['peak_rss_mb'] - r['driver_mb']:.0f} MB at start, "
              f"report {r['report_s']:.1f} s", flush=True)
    print("growth per 10× trials (linear: ×10; per trial: ×1): planning per trial "
          f"{_growth(rows, 'planning_us_per_trial')}"
          f"; peak memory {_growth(rows, 'driver_mb')}; part files {_growth(rows, 'parts')}; "
          f"report time {_growth(rows, 'report_s')}")
    return 0


if __name__ == "__main__":
    print(json.dumps(measure(int(sys.argv[1]), Path(sys.argv[2]))))
