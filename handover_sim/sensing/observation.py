"""What a release policy sees each control step, and what it answers.

Frames: world frame, z up. Units: m, m/s, N, s. Everything here comes from the
simulated sensors (F/T sensor → momentum observer, proprioception, camera), never
from simulator ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, slots=True)
class Observation:
    """One 1 kHz sample of the robot's own knowledge."""

    #: Simulated time since the trial start (s).
    time_s: float
    #: Gripper (TCP) position q (m).
    position_m: np.ndarray
    #: Gripper (TCP) linear velocity v (m/s).
    velocity_mps: np.ndarray
    #: Filtered reference position r of the controller (m).
    reference_m: np.ndarray
    #: Desired velocity u the controller tracks, after clipping to v_max (m/s).
    desired_velocity_mps: np.ndarray
    #: Human-object interaction force f from the momentum observer (N).
    force_n: np.ndarray
    #: Object load L measured by the F/T sensor at the trial start (N, > 0).
    load_n: float
    #: Latest camera estimate p of the human hand position (m).
    hand_position_m: np.ndarray
    #: Translational operational-space inertia Λ at the TCP (kg, 3×3).
    operational_mass_kg: np.ndarray
    #: The TCP's offset from the centre of the part the person takes (world, m): the
    #: giver knows which object it holds and where on it people take it (the object
    #: catalogue), so the vision reach brings that part, not its own fingers, to the
    #: hand (r_d = p + offset). Zero: the TCP itself goes to the hand.
    handover_offset_m: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True, slots=True)
class Action:
    """A policy's answer: where the reference should go, and whether to let go."""

    #: Desired reference position r_d (m).
    reference_m: np.ndarray
    #: Open the gripper now (latched by the trial once true).
    release: bool = False
