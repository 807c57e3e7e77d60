"""``handover-sim compare``: two runs' trial tables, cell by cell (timing excluded)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare two run folders' trial tables cell by cell (all columns but timing and versions)",
        description="Print IDENTICAL, or the trials and columns that differ and every changed outcome. "
                    "Exit 0 when identical, 1 when not.",
    )
    parser.add_argument("first", help="a run folder (protocol or sweep)")
    parser.add_argument("second", help="another run folder")
    parser.add_argument("--method", action="append", default=None, metavar="NAME",
                        help="compare only this method's trials (repeatable; default: every trial), e.g. the "
                             "compared methods of a run that added a diagnostic")
    parser.add_argument("--most", type=int, default=20, metavar="N", help="differing cells to list (default 20)")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.experiment.compare import compare_runs

    result = compare_runs(args.first, args.second, methods=args.method)
    if result.only_in_one:
        print(f"columns in one table only (not compared): {', '.join(result.only_in_one)}")
    if result.identical:
        print(f"IDENTICAL: {result.rows} trials, {len(result.columns)} columns compared")
        return 0
    if result.missing_trials:
        print(f"{len(result.missing_trials)} trials in one table only, e.g. {result.missing_trials[:5]}")
    moved = {t for t, *_ in result.cells}
    print(f"DIFFERENT: {len(moved)} of {result.rows} trials, {len(result.cells)} cells")
    for trial_id, column, a, b in result.cells[: args.most]:
        print(f"  {trial_id}  {column}: {a!r} → {b!r}")
    outcomes = result.outcome_changes()
    if outcomes:
        print(f"outcome changed in {len(outcomes)} trials:")
        for trial_id, a, b in outcomes:
            print(f"  {trial_id}: {a} → {b}")
    return 1
