"""Discrete-time translational closed loop of the compliant controller: the one place
that defines how r, u, v and q advance over one controller step.

Continuous model (paper eqs. (reference-dynamics), (velocity-dynamics),
(robot-dynamics); docs/robot.md §2):

    ṙ = α (r_d − r),   u = clip(k (r − q), v_max),   v̇ = D (u − v) + Λ⁻¹ f,   q̇ = v.

Discretisation at the controller step dt (1 ms), in this order:

    r ← r + dt α (r_d − r)                  explicit Euler on the reference filter
    u ← clip(k (r − q), v_max)              from the *updated* r and the current q
    v ← v + dt (D (u − v) + Λ⁻¹ f)          semi-implicit Euler: v first …
    q ← q + dt v                            … then q with the new v

The robot controller runs the first two lines (r, u) and leaves v, q to the physics
(MuJoCo's semi-implicit Euler integrator, same order); the active-sensing planner runs
all four with f from the contact model's mean, so its prediction is the controller's
own loop. Every function broadcasts over leading axes, (…, 3), so the planner can roll
out many candidates at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.physics import TIMESTEP_S

__all__ = [
    "LoopGains",
    "closed_loop_step",
    "desired_velocity",
    "reference_step",
    "velocity_step",
]



@dataclass(frozen=True, kw_only=True)
class LoopGains:
    """The numbers of one discrete closed-loop step."""

    #: Reference filter rate α (1/s).
    alpha_per_s: float
    #: Position gain k of u_raw = k (r − q) (1/s).
    position_gain_per_s: float
    #: Velocity bound v_max on ‖u‖ (m/s).
    max_velocity_mps: float
    #: Velocity damping D (1/s), the same on every axis.
    velocity_damping_per_s: float
    #: Step length dt (s).
    dt_s: float = TIMESTEP_S

    def __post_init__(self) -> None:
        for name in ("alpha_per_s", "position_gain_per_s", "max_velocity_mps", "velocity_damping_per_s", "dt_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive and finite, got {value!r}")

    @classmethod
    def from_controller(cls, config: ControllerConfig, dt_s: float = TIMESTEP_S) -> "LoopGains":
        return cls(
            alpha_per_s=config.alpha_per_s,
            position_gain_per_s=config.position_gain_per_s,
            max_velocity_mps=config.max_velocity_mps,
            velocity_damping_per_s=config.velocity_damping_per_s,
            dt_s=dt_s,
        )


def reference_step(reference: np.ndarray, reference_target: np.ndarray, gains: LoopGains) -> np.ndarray:
    """r + dt α (r_d − r): one explicit-Euler step of paper eq. (reference-dynamics)."""
    return reference + (gains.dt_s * gains.alpha_per_s) * (reference_target - reference)


def desired_velocity(reference: np.ndarray, position: np.ndarray, gains: LoopGains) -> np.ndarray:
    """u = k (r − q), scaled to norm v_max when longer (paper eq. (velocity-dynamics))."""
    raw = gains.position_gain_per_s * (reference - position)
    norm = np.sqrt(np.einsum("...i,...i->...", raw, raw))
    scale = np.minimum(1.0, gains.max_velocity_mps / np.maximum(norm, 1e-300))
    return raw * scale[..., None]


def velocity_step(
    position: np.ndarray,
    velocity: np.ndarray,
    desired: np.ndarray,
    force: np.ndarray,
    inv_mass: np.ndarray,
    gains: LoopGains,
) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) after one semi-implicit Euler step of v̇ = D(u − v) + Λ⁻¹ f, q̇ = v
    (paper eq. (robot-dynamics)); ``inv_mass`` is Λ⁻¹ (1/kg, 3×3), ``force`` f (N)."""
    accel = gains.velocity_damping_per_s * (desired - velocity) + force @ inv_mass.T
    velocity = velocity + gains.dt_s * accel
    return position + gains.dt_s * velocity, velocity


def closed_loop_step(
    reference: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    reference_target: np.ndarray,
    force_of: Callable[[np.ndarray], np.ndarray],
    inv_mass: np.ndarray,
    gains: LoopGains,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One full controller step; ``force_of(u)`` gives the interaction force f (N) that
    acts during the step (the planner: [0, 0, mᵀφ(u_z)]). Returns (r, q, v, u)."""
    reference = reference_step(reference, reference_target, gains)
    desired = desired_velocity(reference, position, gains)
    position, velocity = velocity_step(position, velocity, desired, force_of(desired), inv_mass, gains)
    return reference, position, velocity, desired
