"""``handover-sim report``: tables and a chart from a run folder's trials."""

from __future__ import annotations

import argparse
import json


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "report",
        help="summarise a run folder: success rates with 95 %% CIs, outcomes, times, breakdowns",
        description="Build report.md, report.json, success_rates.png and report.html (one self-contained page: "
                    "charts, tables, the failed trials with the command that opens each in the web viewer) in "
                    "RUN_DIR from its trial table "
                    "and print the Markdown table (or the JSON with --json).",
    )
    parser.add_argument("run_dir", help="a folder written by `handover-sim protocol` or `handover-sim sweep`")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.experiment.report import markdown, write_report
    from handover_sim.experiment.sweep import is_sweep_folder

    if is_sweep_folder(args.run_dir):  # a folder written by `handover-sim sweep`
        from handover_sim.experiment.sweep_report import markdown as sweep_markdown, write_sweep_report

        summary = write_sweep_report(args.run_dir)
        print(json.dumps(summary, indent=2, default=str) if args.json else sweep_markdown(summary).rstrip("\n"))
        return 0
    summary = write_report(args.run_dir)
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
    else:
        print(markdown(summary, title=f"handover_sim: {args.run_dir}", run_dir=str(args.run_dir)), end="")
    return 0
