"""``handover-sim figure NAME``: reproduce a figure of the paper."""

from __future__ import annotations

import argparse
import logging

import numpy as np

from handover_sim import paths

log = logging.getLogger(__name__)

FIGURES = ("blr",)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "figure",
        help="reproduce a paper figure",
        description=(
            "blr: the contact-model example (passive vs active sensing × light touch vs firm "
            "grasp; data, posterior mean, 95 %% predictive band), from four simulated trials "
            "(default) or from synthetic probing data."
        ),
    )
    parser.add_argument("name", choices=FIGURES, help="which figure")
    parser.add_argument(
        "--out", default=None, help="output PNG (default: runs/figures/<name>_example.png under the project root)"
    )
    parser.add_argument("--source", choices=("simulated", "synthetic"), default="simulated",
                        help="simulated trials (a touch from below and a firm grasp, with passive and active "
                             "sensing) or synthetic pairs (default: simulated)")
    parser.add_argument("--object", default="potted_meat_can", help="object of the simulated trials")
    parser.add_argument("--participant", default="X03", help="pilot participant of the simulated trials")
    parser.add_argument("--seed", type=int, default=0, help="seed of the trials or of the synthetic data (default 0)")
    parser.add_argument("--samples", type=int, default=200, help="synthetic (u, f) pairs per panel; paper window: 200")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.viz.blr_figure import plot_model_example, simulated_panels, synthetic_panels

    out = args.out or paths.ROOT / "runs" / "figures" / f"{args.name}_example.png"
    if args.source == "simulated":
        panels = simulated_panels(participant=args.participant, object_name=args.object, seed=args.seed)
    else:
        panels = synthetic_panels(np.random.default_rng(args.seed), samples=args.samples)
    written = plot_model_example(panels, out)
    print(f"wrote {written}")
    return 0
