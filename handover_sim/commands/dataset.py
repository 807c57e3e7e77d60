"""``handover-sim dataset``: record a labelled dataset (docs/dataset.md)."""

from __future__ import annotations

import argparse
import math
import os
import sys

from handover_sim.config import cli_int, cli_text


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "dataset",
        help="record a labelled dataset: what the robot sees, with the ground truth, per step",
        description="Record SOURCE's trials with data-collection policies (which never release) into OUT: "
                    "per-step rows of what the robot sees with the ground truth (steps/part-*.parquet) and one "
                    "row per trial (trials.parquet); docs/dataset.md gives every column. SOURCE is an experiment "
                    "(its participants × objects design; its methods are replaced by --collect) or a "
                    "participants file / population name (every participant meets --objects-per-participant "
                    "objects of the catalogue). The study draw is the learned methods' test set: refused "
                    "without --allow-study.",
    )
    parser.add_argument("source", metavar="EXPERIMENT|POPULATION",
                        help="experiment name/path (e.g. smoke) or participants file (e.g. scenarios/train_3001.toml)")
    parser.add_argument("--out", required=True, type=cli_text("a dataset folder"), help="dataset folder (created)")
    parser.add_argument("--collect", default="hold,probe", type=cli_text("collection policies"),
                        help="comma-separated data-collection policies: hold (reach and hold still), probe "
                             "(active_sensing's probing motion); none releases (default: hold,probe)")
    parser.add_argument("--rate", type=_positive_float, default=200.0,
                        help="step rows per simulated second (Hz; divides 1000; default 200)")
    parser.add_argument("--objects-per-participant", type=cli_int(1), default=5,
                        help="for a POPULATION: objects each participant meets (default 5)")
    parser.add_argument("--seed", type=cli_int(0), default=0,
                        help="for a POPULATION: master seed of the design and the trials (default 0)")
    parser.add_argument("--max-duration", type=_positive_float, default=None, metavar="S",
                        help="cap of each trial (s; default: the experiment's, 45 s for a population)")
    parser.add_argument("--workers", type=cli_int(1), default=min(2, os.cpu_count() or 1),
                        help="parallel trial processes (default: 2)")
    parser.add_argument("--resume", action="store_true", help="continue a dataset folder, skipping recorded trials")
    parser.add_argument("--allow-study", action="store_true",
                        help="record the study draw anyway (the test set: never train on it)")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.dataset.collect import collect, dataset_plan

    plan = dataset_plan(args.source, collectors=[c.strip() for c in args.collect.split(",")], rate_hz=args.rate,
                        objects_per_participant=args.objects_per_participant, seed=args.seed,
                        max_duration_s=args.max_duration, allow_study=args.allow_study)
    try:
        folder = collect(plan, args.out, workers=args.workers, resume=args.resume, command=sys.argv)
    except KeyboardInterrupt:
        print(f"handover-sim dataset: interrupted; every finished trial is stored in {args.out}; continue with "
              "the same command and --resume", file=sys.stderr)
        raise
    print(f"{len(plan.jobs)} trials recorded into {folder.directory} (steps/, trials.parquet)")
    return 0
