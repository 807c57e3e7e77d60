"""``handover-sim protocol``: run an experiment (default: the paper's 360 trials)."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from handover_sim.config import cli_int, cli_text

from handover_sim.objects.ycb_root import add_ycb_root_option, use_ycb_root


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "protocol",
        help="run an experiment's trials into a run folder, then print the report",
        description="Run every trial of EXPERIMENT (a name in experiments/ or a TOML path) with a process "
                    "pool and a progress bar. Finished trials are appended atomically to "
                    "OUT/trials/ (a Parquet dataset), so an interrupted run (Ctrl-C keeps every finished "
                    "trial) continues with --resume. Then writes the report (OUT/report.md, report.json, "
                    "success_rates.png and report.html, to open in a browser) and prints it.",
    )
    parser.add_argument("experiment", nargs="?", default="paper",
                        help="experiment name (paper, pilot, smoke) or path (default: paper)")
    parser.add_argument("--out", required=True, type=cli_text("a run folder"), help="run folder (created; must not hold results unless --resume)")
    parser.add_argument("--workers", type=cli_int(1), default=min(2, os.cpu_count() or 1),
                        help="parallel trial processes (default: 2 or the CPU count if lower)")
    parser.add_argument("--resume", action="store_true", help="continue a run folder, skipping finished trials")
    parser.add_argument("--record", choices=("failed", "all", "none"), default="failed",
                        help="write rerun recordings of failed trials (default), all trials, or none")
    parser.add_argument("--limit", type=cli_int(1), default=None, metavar="N", help="run only the first N trials of the plan")
    parser.add_argument("--executor", choices=("local", "ray"), default="local",
                        help="local: this process (1 worker) or a process pool (default); ray: Ray tasks on a local "
                             "Ray instance with --workers CPUs, or on the cluster at --address "
                             "(pip install -e '.[cluster]')")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="with --executor ray: join this Ray cluster: HOST:PORT of its head (e.g. 10.0.0.5:6379) "
                             "or auto; ray://HOST:10001 needs pip install 'ray[client]'")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="set",
                        help="override one value of the experiment file before it is validated (repeatable; "
                             "VALUE is TOML), e.g. --set robot.gripper_latency_s=0.3, "
                             "--set policy.force_thr.release_force_n=2.0, --set sensing.ft.bias_n=[0,0,0.5], "
                             "--set pairing=independent")
    parser.add_argument("--no-report", action="store_true", help="do not print the report at the end")
    add_ycb_root_option(parser)
    parser.set_defaults(func=_run)


def _exit_now_if_cli(code: int) -> None:
    """In the `handover-sim` process itself, end at once: the trials are stored, the
    workers gone, and tearing down the imported libraries (rerun, numba, pyarrow) takes
    1–2 s on a busy machine, which a user who pressed Ctrl-C should not wait for."""
    if Path(sys.argv[0]).stem in ("handover-sim", "cli"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.experiment.overrides import parse_set
    from handover_sim.experiment.report import markdown, write_report
    from handover_sim.experiment.executors import interrupt_exit_code
    from handover_sim.experiment.runner import error_summary, run_protocol

    use_ycb_root(args.ycb_root)  # exported to the environment: worker processes inherit it
    overrides = parse_set(args.set)
    try:
        table = run_protocol(args.experiment, args.out, workers=args.workers, resume=args.resume,
                             record=args.record, limit=args.limit, executor=args.executor, address=args.address,
                             overrides=overrides)
    except KeyboardInterrupt:
        again = ["handover-sim", "protocol", args.experiment, "--out", args.out, "--workers", str(args.workers),
                 "--record", args.record, *(["--limit", str(args.limit)] if args.limit is not None else []),
                 *(["--executor", "ray"] if args.executor == "ray" else []),
                 *(["--address", args.address] if args.address else []),
                 *(a for item in args.set for a in ("--set", item)), "--resume"]
        again = shlex.join(again)
        print(f"handover-sim protocol: interrupted; every finished trial is stored in {args.out}; "
              f"continue with: {again}", file=sys.stderr)
        code = interrupt_exit_code()
        _exit_now_if_cli(code)
        return code
    if not len(table):
        print(f"no trials run into {args.out}")
        return 0
    summary = write_report(args.out)
    if not args.no_report:
        print(markdown(summary, title=f"{args.experiment}: {args.out}", run_dir=str(args.out)), end="")
    errors = error_summary(table)
    if errors:
        print(f"handover-sim protocol: {errors}", file=sys.stderr)
    return 1 if errors else 0
