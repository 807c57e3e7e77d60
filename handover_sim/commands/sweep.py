"""``handover-sim sweep``: run a base experiment at every point of a sensitivity sweep."""

from __future__ import annotations

import argparse
import os
import sys

from handover_sim.config import cli_int


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="run an experiment at every point of a sweep (grid or zip of axes) into one store",
        description="Run the base experiment of SWEEP.toml at every point of its axes (any --set key of the "
                    "experiment, 'cohort_seed' or 'population.<key into the population model>'; see "
                    "handover_sim/experiment/sweep.py for the file format). Every point is validated before "
                    "the first trial; all trials go into one store OUT/trials/ with the columns 'point' and "
                    "'axis.<key>'. An interrupted sweep continues with --resume. Then writes the sweep report "
                    "(OUT/report.md, report.json, one plot per axis and report.html, to open in a browser) and "
                    "prints it.",
    )
    parser.add_argument("sweep", help="sweep file (TOML), e.g. experiments/demo_sweep.toml")
    parser.add_argument("--out", required=True, help="sweep folder (created; must not hold results unless --resume)")
    parser.add_argument("--workers", type=cli_int(1), default=min(2, os.cpu_count() or 1),
                        help="parallel trial processes (default: 2 or the CPU count if lower)")
    parser.add_argument("--executor", choices=("local", "ray"), default="local",
                        help="local process pool (default) or Ray")
    parser.add_argument("--address", default=None, help="Ray cluster to join with --executor ray: HOST:PORT of its "
                                                        "head or auto (default: start a local Ray instance)")
    parser.add_argument("--resume", action="store_true", help="continue a sweep folder, skipping finished trials")
    parser.add_argument("--record", choices=("failed", "all", "none"), default="none",
                        help="write rerun recordings of failed trials, all trials, or none (default: none)")
    parser.add_argument("--max-points", type=cli_int(1), default=None, metavar="N",
                        help="run a sweep of more than 1,000 points (refused by default: points are prepared at "
                             "about 64 a second before the first trial)")
    parser.add_argument("--no-report", action="store_true", help="do not print the sweep report at the end")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.experiment.sweep_report import markdown, write_sweep_report
    from handover_sim.experiment.runner import error_summary
    from handover_sim.experiment.sweep_run import run_sweep

    from handover_sim.experiment.sweep_run import MAX_POINTS

    table = run_sweep(args.sweep, args.out, workers=args.workers, executor=args.executor, address=args.address,
                      resume=args.resume, record=args.record, max_points=args.max_points or MAX_POINTS)
    if not len(table):
        print(f"no trials run into {args.out}")
        return 0
    summary = write_sweep_report(args.out)
    if not args.no_report:
        print(markdown(summary), end="")
    errors = error_summary(table)
    if errors:
        print(f"handover-sim sweep: {errors}", file=sys.stderr)
    return 1 if errors else 0
