"""``handover-sim robot``: the robot's self-checks and its benchmark."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "robot",
        help="check or benchmark the FR3 + wrist F/T + Franka Hand model",
        description=(
            "--check runs the robot self-checks and prints their figures: forward kinematics "
            "vs the DH table, F/T at rest vs the subtree weight, hold drift, observer "
            "convergence and noise band, closed loop vs the paper's planning model, and "
            "every scene in assets/ compiling and stepping without MuJoCo warnings. "
            "--bench prints the cost per simulated second of bare mj_step and of the "
            "full control + sensing loop."
        ),
    )
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="run the self-checks; exit 1 if any fails")
    mode.add_argument("--bench", action="store_true", help="benchmark control + sensing against bare mj_step")
    parser.add_argument("--seconds", type=float, default=None,
                        help="simulated seconds per benchmark measurement (default 5)")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    if args.bench:
        from handover_sim.bench import robot as robot_bench

        return robot_bench.run(args)
    from handover_sim.rig import checks as robot_check

    results = robot_check.run_all()
    for result in results:
        print(result.format())
    failed = [r for r in results if not r.passed]
    print(f"{len(results) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0
