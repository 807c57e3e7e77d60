"""``handover-sim bench TARGET``: benchmarks that print their own figures.

Each target maps to ``module:function``; the function takes the parsed namespace and
returns an exit code. Ratios are measured side by side in one run (noisy machines).
"""

from __future__ import annotations

import argparse
import importlib

#: Benchmark name → (help, "module:function").
TARGETS: dict[str, tuple[str, str]] = {
    "loop": ("a whole trial loop vs bare mj_step on the same states", "handover_sim.bench.loop:run"),
    "env": ("the gymnasium environment vs the plain trial loop on the same trials; decisions per second",
            "handover_sim.bench.env:run"),
    "robot": ("bare mj_step vs controller + sensing + observer", "handover_sim.bench.robot:run"),
    "policies": ("contact model, firmness (closed form vs cvxpy), planner vs budgets", "handover_sim.bench.policies:run"),
    "protocol": ("a whole experiment's wall time and real-time factor per trial", "handover_sim.experiment.runner:bench"),
    "store": ("per-trial append cost of the trial table with 100 vs 20,000 trials stored",
              "handover_sim.bench.store:run"),
    "scale": ("a 10^3/10^4/10^5-trial sweep of synthetic rows: planning, peak memory, part files, report",
              "handover_sim.bench.scale:run"),
    "setup": ("one set-up per paired cell vs a set-up per trial (common pairing): wall, CPU, rows identical",
              "handover_sim.bench.setup:run"),
    "recording": ("per-trial cost of a rerun recording: recording off vs on", "handover_sim.bench.recording:run"),
}


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("bench", help="run a benchmark and print its figures")
    parser.add_argument("target", choices=sorted(TARGETS), help="what to benchmark")
    parser.add_argument("--seconds", type=float, default=None, help="simulated seconds per measurement")
    parser.add_argument("--experiment", default=None,
                        help="protocol/setup targets: experiment to run (default paper / smoke)")
    parser.add_argument("--workers", type=int, default=2, help="protocol/setup targets: worker processes (default 2)")
    parser.add_argument("--rounds", type=int, default=1, help="setup target: runs each way, interleaved (default 1)")
    parser.add_argument("--out", default=None, help="protocol target: run folder (default: a temporary folder)")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    module, function = TARGETS[args.target][1].split(":")
    return getattr(importlib.import_module(module), function)(args)
