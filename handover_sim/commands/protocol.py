"""``handover-sim protocol``: run an experiment (default: the paper's 360 trials)."""

from __future__ import annotations

import argparse
import os

from handover_sim.objects.ycb_root import add_ycb_root_option, use_ycb_root


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "protocol",
        help="run an experiment's trials into a run folder, then print the report",
        description="Run every trial of EXPERIMENT (a name in experiments/ or a TOML path) with a process "
                    "pool and a progress bar. Each finished trial is appended atomically to "
                    "OUT/trials.parquet, so an interrupted run continues with --resume.",
    )
    parser.add_argument("experiment", nargs="?", default="paper",
                        help="experiment name (paper, pilot, smoke) or path (default: paper)")
    parser.add_argument("--out", required=True, help="run folder (created; must not hold results unless --resume)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                        help="parallel trial processes (default: 2 or the CPU count if lower)")
    parser.add_argument("--resume", action="store_true", help="continue a run folder, skipping finished trials")
    parser.add_argument("--record", choices=("failed", "all", "none"), default="failed",
                        help="write rerun recordings of failed trials (default), all trials, or none")
    parser.add_argument("--limit", type=int, default=None, metavar="N", help="run only the first N trials of the plan")
    parser.add_argument("--no-report", action="store_true", help="do not print the report at the end")
    add_ycb_root_option(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.experiment.report import markdown, write_report
    from handover_sim.experiment.runner import run_protocol

    use_ycb_root(args.ycb_root)  # exported to the environment: worker processes inherit it
    table = run_protocol(args.experiment, args.out, workers=args.workers, resume=args.resume, record=args.record,
                         limit=args.limit)
    if not len(table):
        print(f"no trials run into {args.out}")
        return 0
    summary = write_report(args.out)
    if not args.no_report:
        print(markdown(summary, title=f"{args.experiment}: {args.out}"), end="")
    return 0
