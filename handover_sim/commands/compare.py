"""``handover-sim compare``: two runs' trial tables, cell by cell (timing excluded), or a
run against a recorded reference table."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare two run folders' trial tables cell by cell (all columns but timing and versions)",
        description="Print IDENTICAL, or the trials and columns that differ and every changed outcome. "
                    "With --reference NAME, compare one run with the reference table recorded in the locked "
                    "environment (experiments/reference/NAME.csv; outcomes, labels, event times, forces). "
                    "Exit 0 when identical, 1 when not.",
    )
    parser.add_argument("first", help="a run folder (protocol or sweep)")
    parser.add_argument("second", nargs="?", help="another run folder (omit with --reference)")
    parser.add_argument("--reference", metavar="NAME",
                        help="compare FIRST with a recorded reference: an experiment name (paper, regression) "
                             "or a .csv path")
    parser.add_argument("--method", action="append", default=None, metavar="NAME",
                        help="compare only this method's trials (repeatable; default: every trial), e.g. the "
                             "compared methods of a run that added a diagnostic")
    parser.add_argument("--most", type=int, default=20, metavar="N", help="differing cells to list (default 20)")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.errors import ConfigError
    from handover_sim.experiment.compare import compare_runs

    if (args.second is None) == (args.reference is None):
        raise ConfigError("give either a second run folder or --reference NAME", field="compare")
    if args.reference:
        from handover_sim.experiment.reference import compare_to_reference
        from handover_sim.experiment.store import RunFolder

        result = compare_to_reference(RunFolder(args.first).load(), args.reference, methods=args.method)
    else:
        result = compare_runs(args.first, args.second, methods=args.method)
    return print_comparison(result, most=args.most)


def print_comparison(result, *, most: int = 20) -> int:
    """Print a `Comparison` (IDENTICAL, or what moved); 0 when identical, else 1."""
    if result.only_in_one:
        print(f"columns in one table only (not compared): {', '.join(result.only_in_one)}")
    if result.identical:
        print(f"IDENTICAL: {result.rows} trials, {len(result.columns)} columns compared")
        return 0
    if result.missing_trials:
        print(f"{len(result.missing_trials)} trials in one table only, e.g. {result.missing_trials[:5]}")
    moved = {t for t, *_ in result.cells}
    print(f"DIFFERENT: {len(moved)} of {result.rows} trials, {len(result.cells)} cells")
    for trial_id, column, a, b in result.cells[:most]:
        print(f"  {trial_id}  {column}: {a!r} → {b!r}")
    outcomes = result.outcome_changes()
    if outcomes:
        print(f"outcome changed in {len(outcomes)} trials:")
        for trial_id, a, b in outcomes:
            print(f"  {trial_id}: {a} → {b}")
    return 1
