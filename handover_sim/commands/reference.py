"""``handover-sim reference``: the reference tables recorded in the locked environment
(experiments/reference/), and the drift report against them."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reference",
        help="reference results: the environment check, recording a reference, the drift report",
        description="Reference trial tables are recorded in the locked environment "
                    "(requirements/lock.txt) and compared cell for cell (experiments/reference/).",
    )
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    env = sub.add_parser("env", help="this environment (versions, CPU, BLAS kernel) and how it differs from the lock")
    env.set_defaults(func=_env)
    record = sub.add_parser("record", help="record RUN's trial table as the reference of its experiment "
                                           "(after a deliberate lock refresh; refused outside the locked environment)")
    record.add_argument("run_dir", help="a protocol run folder made in the locked environment")
    record.add_argument("--name", help="reference name (default: the run's experiment name)")
    record.set_defaults(func=_record)
    drift = sub.add_parser(
        "drift", help="run an experiment here and print what moved against its reference (informs; exit 0)",
        description="The drift report: run (or resume) EXPERIMENT into --out in this environment, list the "
                    "packages that differ from the lock, and compare the trial table with the reference "
                    "recorded in the locked environment: which trials moved, and to what. `make drift` runs it "
                    "in a separate environment with the newest versions pyproject.toml allows.")
    drift.add_argument("--experiment", default="regression", help="an experiment with a reference (default regression)")
    drift.add_argument("--out", default="runs/drift", help="run folder (default runs/drift; resumed if present)")
    drift.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    drift.add_argument("--most", type=int, default=40, metavar="N", help="differing cells to list (default 40)")
    drift.set_defaults(func=_drift)


def _env(args: argparse.Namespace) -> int:
    from handover_sim.experiment.reference import environment, lock_differences

    from handover_sim import blas

    for key, value in environment().items():
        print(f"{key:18s} {value}")
    print(f"{'blas kernel asked':18s} " + (f"{blas.REQUESTED} (OPENBLAS_CORETYPE; handover_sim/blas.py)" if blas.REQUESTED
                                          else "none: OpenBLAS's own choice (see handover_sim/blas.py)"))
    differences = lock_differences()
    print("lock: the locked environment" if not differences else
          "differs from the lock:\n  " + "\n  ".join(differences))
    return 0


def _record(args: argparse.Namespace) -> int:
    from handover_sim.errors import ConfigError
    from handover_sim.experiment.reference import lock_differences, record_reference
    from handover_sim.experiment.store import RunFolder

    differences = lock_differences()
    if differences:
        raise ConfigError("a reference is recorded in the locked environment only; this one differs: "
                          + "; ".join(differences), field="reference record")
    table = RunFolder(args.run_dir).load()
    name = args.name or str(table["experiment"].iloc[0])
    print(f"recorded {len(table)} trials as {record_reference(table, name)}")
    return 0


def _drift(args: argparse.Namespace) -> int:
    from handover_sim.commands.compare import print_comparison
    from handover_sim.experiment.reference import compare_to_reference, environment, lock_differences, load_reference
    from handover_sim.experiment.runner import run_protocol

    load_reference(args.experiment)  # a missing reference is refused before any trial runs
    differences = lock_differences()
    print("environment: " + ", ".join(f"{k} {v}" for k, v in environment().items()))
    absent = [d for d in differences if "installed not installed" in d]
    moved = [d for d in differences if d not in absent]
    print("this is the locked environment" if not differences else
          f"{len(moved)} package(s) at another version than the lock:\n  " + "\n  ".join(moved)
          + (f"\n({len(absent)} locked package(s) not installed here, e.g. extras: "
             f"{', '.join(d.split(':')[0] for d in absent)})" if absent else ""))
    table = run_protocol(args.experiment, args.out, workers=args.workers, resume=True, record="none")
    print(f"\n{args.experiment}: {len(table)} trials against the reference")
    print_comparison(compare_to_reference(table, args.experiment), most=args.most)
    return 0
