"""The 1 kHz arithmetic of the controller and the sensing, compiled with numba.

Each function is the per-step body of one class (`CartesianController.apply`,
`ForceTorqueSensor.force_world`, `MomentumObserver.update`), written as plain loops
over preallocated arrays so one call replaces a few dozen small numpy calls (the
Python overhead of those dominated the loop). The classes keep the state and the
slow-rate work; `tests/test_kernels.py` checks every kernel against a numpy/MuJoCo
reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _mat2quat(m: np.ndarray, q: np.ndarray) -> None:
    """Unit quaternion (w, x, y, z) of a 3×3 rotation matrix (MuJoCo's mju_mat2Quat)."""
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        q[0] = 0.5 * math.sqrt(1.0 + trace)
        q[1] = 0.25 * (m[2, 1] - m[1, 2]) / q[0]
        q[2] = 0.25 * (m[0, 2] - m[2, 0]) / q[0]
        q[3] = 0.25 * (m[1, 0] - m[0, 1]) / q[0]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        q[1] = 0.5 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q[0] = 0.25 * (m[2, 1] - m[1, 2]) / q[1]
        q[2] = 0.25 * (m[0, 1] + m[1, 0]) / q[1]
        q[3] = 0.25 * (m[0, 2] + m[2, 0]) / q[1]
    elif m[1, 1] > m[2, 2]:
        q[2] = 0.5 * math.sqrt(1.0 - m[0, 0] + m[1, 1] - m[2, 2])
        q[0] = 0.25 * (m[0, 2] - m[2, 0]) / q[2]
        q[1] = 0.25 * (m[0, 1] + m[1, 0]) / q[2]
        q[3] = 0.25 * (m[1, 2] + m[2, 1]) / q[2]
    else:
        q[3] = 0.5 * math.sqrt(1.0 - m[0, 0] - m[1, 1] + m[2, 2])
        q[0] = 0.25 * (m[1, 0] - m[0, 1]) / q[3]
        q[1] = 0.25 * (m[0, 2] + m[2, 0]) / q[3]
        q[2] = 0.25 * (m[1, 2] + m[2, 1]) / q[3]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= norm


@njit(cache=True)
def rotation_error(target: np.ndarray, current: np.ndarray, out: np.ndarray) -> None:
    """Rotation vector (world) of R_d Rᵀ: the rotation taking `current` to `target`
    (as MuJoCo's mju_mulMatMatT → mju_mat2Quat → mju_quat2Vel with dt = 1)."""
    rel = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            rel[i, j] = target[i, 0] * current[j, 0] + target[i, 1] * current[j, 1] + target[i, 2] * current[j, 2]
    q = np.empty(4)
    _mat2quat(rel, q)
    sin_half = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if sin_half < 1e-15:
        out[0] = out[1] = out[2] = 0.0
        return
    angle = 2.0 * math.atan2(sin_half, q[0])
    if angle > math.pi:
        angle -= 2.0 * math.pi
    for i in range(3):
        out[i] = q[i + 1] / sin_half * angle


@njit(cache=True)
def control_step(
    target: np.ndarray, reference: np.ndarray, desired: np.ndarray, position: np.ndarray,
    orientation: np.ndarray, rotation: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
    w: np.ndarray, c: np.ndarray, bias: np.ndarray, z: np.ndarray, ctrl: np.ndarray,
    filter_gain: float, k: float, v_max: float, damping: float, kp_rot: float,
) -> None:
    """One controller step (see `handover_sim.robot.controller`): reference filter, clipped
    desired velocity, orientation error, τ = W z + c + b written into `ctrl`."""
    norm2 = 0.0
    for i in range(3):
        reference[i] += filter_gain * (target[i] - reference[i])  # eq. (reference-dynamics)
        desired[i] = k * (reference[i] - position[i])
        norm2 += desired[i] * desired[i]
    if norm2 > v_max * v_max:  # eq. (velocity-dynamics)
        scale = v_max / math.sqrt(norm2)
        for i in range(3):
            desired[i] *= scale
    error = np.empty(3)
    rotation_error(orientation, rotation, error)
    for i in range(3):
        z[i] = damping * desired[i]
        z[3 + i] = kp_rot * error[i]
    for i in range(7):
        z[6 + i] = qpos[i]
        z[13 + i] = qvel[i]
    for i in range(7):
        total = c[i] + bias[i]
        for j in range(20):
            total += w[i, j] * z[j]
        ctrl[i] = total


@njit(cache=True)
def force_world(raw: np.ndarray, noise: np.ndarray, bias: np.ndarray, site_rotation: np.ndarray,
                wrench: np.ndarray, out: np.ndarray) -> None:
    """F/T reading + noise (+ force bias) into `wrench` (site frame); the force part
    rotated into the world frame into `out`."""
    for i in range(6):
        wrench[i] = raw[i] + noise[i]
    for i in range(3):
        wrench[i] += bias[i]
    for i in range(3):
        out[i] = site_rotation[i, 0] * wrench[0] + site_rotation[i, 1] * wrench[1] + site_rotation[i, 2] * wrench[2]


@njit(cache=True)
def observer_step(force_world: np.ndarray, force: np.ndarray, reference: np.ndarray, weight_dt: np.ndarray,
                  momentum_map: np.ndarray, qvel: np.ndarray, dt: float, gain: float) -> None:
    """Momentum observer step: reference += dt (F_FT + r) + m g dt; r = K (P q̇ − reference)."""
    for i in range(3):
        reference[i] += dt * (force_world[i] + force[i]) + weight_dt[i]
    for i in range(3):
        momentum = 0.0
        for j in range(7):
            momentum += momentum_map[i, j] * qvel[j]
        force[i] = gain * (momentum - reference[i])
