"""What one trial gives: its outcome, labels, times and forces, as a results-table row."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Literal

__all__ = ["NONDETERMINISTIC_COLUMNS", "Outcome", "TrialResult"]

Outcome = Literal["success", "premature_release", "no_release", "sim_error"]
#: Columns that depend on the machine, not on the simulation.
NONDETERMINISTIC_COLUMNS = ("wall_time_s", "real_time_factor")


@dataclass(kw_only=True)
class TrialResult:
    """What one trial gives: outcome, labels, times, forces."""

    outcome: Outcome
    reason: str = ""
    released: bool = False
    firm: bool | None = None
    dropped: bool | None = None
    intervention: bool = False
    first_contact_time_s: float = math.nan
    #: When the policy decided to release (s).
    release_time_s: float = math.nan
    #: When the fingers left the object, after the gripper's command latency (s).
    gripper_open_time_s: float = math.nan
    #: First contact → release decision (s).
    handover_time_s: float = math.nan
    end_time_s: float = math.nan
    behaviours: list[str] = field(default_factory=list)
    behaviour_events: list[tuple[float, str]] = field(default_factory=list)
    load_n: float = math.nan
    #: Peaks of the observer's force estimate f during the trial (N).
    peak_force_n: float = 0.0
    peak_force_up_n: float = 0.0
    peak_force_down_n: float = 0.0
    peak_lateral_force_n: float = 0.0
    #: The ground-truth squeeze and friction capacity at release (N), for reports.
    squeeze_at_release_n: float = math.nan
    capacity_at_release_n: float = math.nan
    start_tcp_m: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0

    def to_row(self) -> dict[str, Any]:
        row = {k: v for k, v in self.__dict__.items() if k not in ("behaviours", "behaviour_events", "start_tcp_m")}
        row["behaviours"] = ">".join(self.behaviours)
        row["first_behaviour"] = next((b for b in self.behaviours if b != "reach"), "")
        row["behaviour_events"] = json.dumps([[round(t, 4), n] for t, n in self.behaviour_events])
        row["start_tcp_x_m"], row["start_tcp_y_m"], row["start_tcp_z_m"] = self.start_tcp_m
        row["real_time_factor"] = self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.nan
        return row
