"""Parameters of the compliant Cartesian controller (docs/robot.md §2, paper eqs.
(reference-dynamics), (velocity-dynamics), (robot-dynamics)).

Shared by the robot controller, which executes them, and the active-sensing planner,
which predicts them, so both always use the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

from handover_sim.config import build_config
from handover_sim.errors import ConfigError


@dataclass(frozen=True, kw_only=True)
class ControllerConfig:
    """Gains of ṙ = α(r_d − r), u = k(r − q) clipped to v_max, F = Λ D (u − v)."""

    #: Cutoff of the reference low-pass filter (Hz); paper: 10 Hz, α = 2π·f_c.
    reference_cutoff_hz: float = 10.0
    #: Gain k of the raw desired velocity u_raw = k (r − q) (1/s); paper silent,
    #: start value 8 1/s: a 2 cm probe saturates at v_max = 0.1 m/s after ~1 cm.
    position_gain_per_s: float = 8.0
    #: Velocity bound v_max (m/s); paper silent, start value 0.1 m/s.
    max_velocity_mps: float = 0.1
    #: Diagonal velocity damping D of the translational loop (1/s); paper silent,
    #: start value 30 1/s: velocity tracking time constant 33 ms, well inside the
    #: 0.25 s planning horizon.
    velocity_damping_per_s: float = 30.0
    #: Orientation stiffness of the PD that holds the initial gripper orientation,
    #: as an angular natural frequency (rad/s) applied through the rotational
    #: operational-space inertia; 30 rad/s ≈ 5 Hz, stiff against probing torques.
    orientation_frequency_rad_s: float = 30.0
    #: Orientation damping ratio (1 = critical).
    orientation_damping_ratio: float = 1.0
    #: Nullspace posture stiffness (N·m/rad) pulling toward the start posture.
    nullspace_stiffness_nm_per_rad: float = 10.0
    #: Nullspace posture damping (N·m·s/rad).
    nullspace_damping_nms_per_rad: float = 2.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"must be a positive finite number, got {value!r}", field=f.name)

    @property
    def alpha_per_s(self) -> float:
        """Reference filter rate α = 2π f_c (1/s)."""
        return 2.0 * math.pi * self.reference_cutoff_hz

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, file: str | None = None) -> "ControllerConfig":
        """Build from a TOML table (fields not given: the start values above),
        naming the file and field on bad input. A policy file's ``[controller]`` table
        is merged onto the policy's own default controller instead (``build_config``)."""
        return build_config(cls, data, file=file, entry="controller")


def pilot_tuned() -> ControllerConfig:
    """The controller of the shipped policies (policies/*.toml), the one place its gains
    are set: the start values of docs/robot.md §2 with D and k tuned on the pilot population.

    Tuning (pilot population only, trials with one forced behaviour, 4 pilot participants
    × toothbrush, drink can, mustard bottle, bleach cleanser; the same robot controller
    for all three methods): the start values D = 30 1/s, k = 8 1/s let ActiveSensing
    release only the toothbrush in firm grasps (4/16): a grasp by a 200–800 N/m arm
    resists a probe with ≈ Λ D u once the probe is held, ≈ 3 N at v_max with D = 30,
    short of 0.5 L for the heavier objects. D = 100, k = 4 (Cartesian stiffness Λ D k
    ≈ 1.4 kN/m, velocity time constant 10 ms) released 11/16 firm grasps and held 15/16
    touches from below (as D = 30); D = 150 or k = 8 did no better. Lateral pushes on the toothbrush
    were released with every D ≥ 100 (4/16 pushes, all on it; D = 30: 1/16), the paper's
    "strong lateral push" failure mode. These figures were taken with the human model of
    commit 2b37f76 (palm slide before closing, relaxed arm while holding). D and k were not
    re-tuned for the human model of session 3 (issue 6); with it, the full pilot gives
    active_sensing 95.8 %, force_thr 66.7 %, weight_thr 47.9 % (48 trials each).
    """
    return ControllerConfig(position_gain_per_s=4.0, velocity_damping_per_s=100.0)
