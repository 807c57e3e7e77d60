"""Robot hold check of catalogue objects: the agreed hook for the robot model.

For each object the FR3 + Franka Hand grasps it at ``obj.grasp`` with its real grasp
force, holds it still, then moves ±2 cm vertically at the controller's v_max, and the
check reports how far the object moved relative to the hand and what the wrist F/T
sensor read against the object's weight.

The measurement needs the robot model (``handover_sim.robot``), which is being written
separately; until it lands, ``run_hold_checks`` raises ``NotImplementedError`` and
``handover-sim objects --check`` reports that. The result type is fixed here so the CLI
and any report can rely on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

#: Message of the placeholder; the CLI prints it instead of a traceback.
UNAVAILABLE = "robot hold check needs handover_sim.robot"


@dataclass(frozen=True, kw_only=True)
class HoldCheckResult:
    """How well the robot holds one object (object pose relative to the hand)."""

    #: Object name (catalogue name or the name inside a user's file).
    name: str
    #: Largest object position error relative to the grasp pose while held at rest (mm).
    rest_position_error_mm: float
    #: Largest object rotation relative to the grasp pose while held at rest (deg).
    rest_angle_error_deg: float
    #: Largest position error while moving ±2 cm vertically at v_max (mm).
    moving_position_error_mm: float
    #: Largest rotation while moving ±2 cm vertically at v_max (deg).
    moving_angle_error_deg: float
    #: Vertical load measured by the wrist F/T sensor at rest, as % of the object's weight.
    load_vs_weight_pct: float


def run_hold_checks(names: Sequence[str]) -> list[HoldCheckResult]:
    """Grasp, hold and move each object (names or paths, see ``get_object``) with the robot.

    Not implemented yet: this is the hook for the robot engineer (see module docstring).
    """
    raise NotImplementedError(UNAVAILABLE)
