"""``handover-sim figure NAME``: reproduce a figure of the paper."""

from __future__ import annotations

import argparse
import logging
import math
from dataclasses import replace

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
    from handover_sim.viz.blr_figure import plot_model_example, synthetic_panels

    out = args.out or paths.ROOT / "runs" / "figures" / f"{args.name}_example.png"
    if args.source == "simulated":
        panels = simulated_panels(participant=args.participant, object_name=args.object, seed=args.seed)
    else:
        panels = synthetic_panels(np.random.default_rng(args.seed), samples=args.samples)
    written = plot_model_example(panels, out)
    print(f"wrote {written}")
    return 0


#: The human behaviour standing for each column (`viz.blr_figure.CONTACTS`) in simulated trials.
SIMULATED_BEHAVIOURS = {"light touch": "touch_from_below", "firm grasp": "firm_grasp"}


def simulated_panels(
    *, participant: str = "X03", population: str = "pilot", object_name: str = "potted_meat_can", seed: int = 0,
    duration_s: float = 8.0,
) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
    """(u, f) per panel from simulated trials: the pairs in the robot's contact-model
    window (the last 200 at 200 Hz) at the release or at the end of the trial, with
    ActiveSensing (active rows) or `PassiveSensing` (passive rows)."""
    from handover_sim.experiment.plan import resolve_job
    from handover_sim.trial.loop import Trial
    from handover_sim.trial.spec import TrialSettings, TrialSpec
    from handover_sim.viz.blr_figure import CONTACTS, SENSING, PassiveSensing, WindowedActiveSensing, WindowSnapshot

    methods = {"passive": f"{PassiveSensing.__module__}:PassiveSensing", "active": "active_sensing"}
    # Passive rows: the window 1 s after first contact (it holds the lowering move);
    # active rows: the window at release, or at the end of the trial.
    snapshot_after_contact_s = {"passive": 1.0, "active": math.inf}
    panels = {}
    for sensing in SENSING:
        for contact in CONTACTS:
            spec = TrialSpec(
                trial_id=f"figure/{sensing}/{contact}", experiment="figure", participant=participant,
                population=population, object=object_name, method=methods[sensing], session_order=0,
                plan_index=0, seed=seed, behaviour=SIMULATED_BEHAVIOURS[contact],
                settings=replace(TrialSettings(), max_duration_s=duration_s),
            )
            job = resolve_job(spec)
            if sensing == "active":  # the paper's policy and its parameters, with the window shown
                job = replace(job, policy_class=WindowedActiveSensing)
            window = WindowSnapshot(snapshot_after_contact_s[sensing])
            Trial(job).run(window)
            panels[sensing, contact] = window.data
    return panels
