"""A MuJoCo-free synthetic world for policy tests: the controller's own closed loop
(``handover_sim.robot.closed_loop``) plus a scripted human force, observed with fixed-seed noise."""

from __future__ import annotations

from typing import Callable

import numpy as np

from handover_sim.robot.closed_loop import LoopGains, closed_loop_step
from handover_sim.sensing.observation import Action, Observation
from handover_sim.policy.interface import Policy

LAMBDA = np.diag([3.0, 3.0, 3.0])  # operational mass (kg)
Q0 = np.array([0.5, 0.0, 0.30])


def observation(t: float, force: np.ndarray, *, q=Q0, v=np.zeros(3), r=None, u=np.zeros(3), load=5.0, p=None,
                offset=np.zeros(3)):
    return Observation(
        time_s=t,
        position_m=np.asarray(q, float),
        velocity_mps=np.asarray(v, float),
        reference_m=np.asarray(q if r is None else r, float),
        desired_velocity_mps=np.asarray(u, float),
        force_n=np.asarray(force, float),
        load_n=load,
        hand_position_m=np.asarray(q if p is None else p, float),
        operational_mass_kg=LAMBDA,
        handover_offset_m=np.asarray(offset, float),
    )


def run(
    policy: Policy,
    human: Callable[[np.ndarray, np.ndarray], np.ndarray],
    *,
    hand_m: np.ndarray,
    seconds: float,
    load_n: float = 5.0,
    seed: int = 0,
    force_noise_n: float = 0.05,
) -> tuple[float | None, list[Action]]:
    """Step policy → controller → dynamics at 1 kHz; ``human(q, v)`` is the force (N) on
    the object. Returns (release time or None, actions)."""
    rng = np.random.default_rng(seed)
    gains = LoopGains.from_controller(policy.controller_config)
    inv_mass = np.linalg.inv(LAMBDA)
    q, v = Q0.copy(), np.zeros(3)
    r, u = q.copy(), np.zeros(3)
    force = np.zeros(3)
    actions = []
    policy.reset(load_n, observation(0.0, force, q=q, load=load_n, p=hand_m))
    for k in range(int(round(seconds * 1000))):
        t = k * gains.dt_s
        obs = observation(t, force + rng.normal(0.0, force_noise_n, 3), q=q, v=v, r=r, u=u, load=load_n, p=hand_m)
        action = policy.step(obs)
        actions.append(action)
        if action.release:
            return t, actions
        f_now = human(q, v)
        r, q, v, u = closed_loop_step(r, q, v, action.reference_m, lambda _u: f_now, inv_mass, gains)
        force = human(q, v)
    return None, actions


def firm_grasp(z_hand: float, stiffness=100.0, damping=100.0):
    """Holds the object at z_hand: a spring-damper resisting motion both ways.

    Damping-dominated on purpose: the paper's model maps u to f without dynamics, and a
    damper's force follows u within ~20 ms. (A spring-dominated hand, e.g. 300 N/m with
    20 N·s/m, lags u by the probe's quarter period; the fitted impedances then stay near
    −6 N·s/m and the method does not release within 6 s.)"""

    def force(q, v):
        return np.array([0.0, 0.0, stiffness * (z_hand - q[2]) - damping * v[2]])

    return force


def touch_from_below(z_hand: float, stiffness=100.0, damping=100.0):
    """A palm under the object at z_hand: pushes up only while the object presses on it."""

    def force(q, v):
        fz = stiffness * (z_hand - q[2]) - damping * v[2]
        return np.array([0.0, 0.0, max(fz, 0.0) if q[2] < z_hand else 0.0])

    return force
