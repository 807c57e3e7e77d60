"""``handover-sim`` console script: one argparse subcommand per module in
``handover_sim.commands``.

Each command module exposes ``register(subparsers)``, which adds its parser and sets
``func`` (called with the parsed namespace, returning an exit code).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Sequence

from handover_sim.errors import HandoverSimError

#: Command modules under ``handover_sim.commands``, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = (
    "protocol",
    "sweep",
    "dataset",
    "train",
    "report",
    "compare",
    "reference",
    "trial",
    "robot",
    "objects",
    "participants",
    "figure",
    "bench",
    "view",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="handover-sim",
        description=(
            "MuJoCo benchmark for the release decision in robot-to-human object handover: "
            "an FR3 with a wrist F/T sensor hands objects to simulated human receivers."
        ),
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"handover_sim.commands.{name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
    )
    # dm_control announces its OpenGL backend at import; rendering is not used here.
    logging.getLogger("absl").setLevel(logging.WARNING)
    try:
        return int(args.func(args) or 0)
    except HandoverSimError as err:
        print(f"handover-sim {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        from handover_sim.experiment.executors import interrupt_exit_code

        print(f"handover-sim {args.command}: interrupted", file=sys.stderr)
        return interrupt_exit_code()


if __name__ == "__main__":
    sys.exit(main())
