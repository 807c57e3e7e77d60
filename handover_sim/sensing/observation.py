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
    """One 1 kHz sample of the robot's own knowledge.

    A policy may keep an observation: nothing in it changes later. From the rig
    (`RobotRig.observe`) the vectors that change every step are fresh copies; Λ
    (refreshed every few steps) and the camera estimate (a new array per frame) are
    shared, read-only, by the observations until they change."""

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


_new = object.__new__
(_set_time, _set_position, _set_velocity, _set_reference, _set_desired, _set_force, _set_load, _set_hand, _set_mass,
 _set_offset) = (Observation.__dict__[name].__set__ for name in Observation.__dataclass_fields__)


def observation_of(time_s: float, position_m: np.ndarray, velocity_mps: np.ndarray, reference_m: np.ndarray,
                   desired_velocity_mps: np.ndarray, force_n: np.ndarray, load_n: float, hand_position_m: np.ndarray,
                   operational_mass_kg: np.ndarray, handover_offset_m: np.ndarray) -> Observation:
    """``Observation(...)`` with these fields in this order, for the rig's 1 kHz step: the
    slots set directly, without the frozen dataclass's ``__init__`` (ten
    ``object.__setattr__`` calls). The instance is as frozen as any other."""
    obs = _new(Observation)
    _set_time(obs, time_s)
    _set_position(obs, position_m)
    _set_velocity(obs, velocity_mps)
    _set_reference(obs, reference_m)
    _set_desired(obs, desired_velocity_mps)
    _set_force(obs, force_n)
    _set_load(obs, load_n)
    _set_hand(obs, hand_position_m)
    _set_mass(obs, operational_mass_kg)
    _set_offset(obs, handover_offset_m)
    return obs
