"""The arm's dynamics refresh (every `ArmState.dynamics_period` steps) compiled: the
operational-space inertia and nullspace (`ArmState`), the controller's folded gains
(`CartesianController`) and the observer's momentum map (`MomentumObserver`).

These replace numpy expressions bit for bit. numpy's small matrix products go to
OpenBLAS, whose kernels on x86-64 (the small-matrix dgemm, the dgemv_t of 3 or 7
columns) sum in a fixed order with fused multiply-adds; `_mm`, `_mv3` and `_mv7` sum in
that order, so they give numpy's bits where numpy's OpenBLAS picks those kernels (the
machines this benchmark runs on; `tests/robot/test_dynamics.py` checks it against numpy
on the machine it runs on). The inverses stay numpy's (LAPACK), and mj_solveM MuJoCo's.
"""

from __future__ import annotations

import numpy as np

from handover_sim.numba_ext import fma, kernel

__all__ = ["arm_inertia", "arm_nullspace", "fold_gains", "momentum_map"]


@kernel
def _mm(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a @ b as OpenBLAS's small dgemm: for each entry, the products in order, each
    added with one rounding (a fused multiply-add) to the running sum."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            s = a[i, 0] * b[0, j]
            for k in range(1, a.shape[1]):
                s = fma(a[i, k], b[k, j], s)
            out[i, j] = s


@kernel
def _mv7(a: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = a @ x for 7 columns, as OpenBLAS's dgemv_t (see `robot.model.arm_kinematics`)."""
    for r in range(a.shape[0]):
        p0, p1, p2, p3 = a[r, 0] * x[0], a[r, 1] * x[1], a[r, 2] * x[2], a[r, 3] * x[3]
        tail = fma(a[r, 6], x[6], fma(a[r, 4], x[4], a[r, 5] * x[5]))
        out[r] = (0.0 + ((p0 + p2) + (p1 + p3))) + tail


@kernel
def _mv3(a: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = a @ x for 3 columns, as OpenBLAS's dgemv_t (its 3-column tail alone)."""
    for r in range(a.shape[0]):
        out[r] = 0.0 + fma(a[r, 2], x[2], fma(a[r, 0], x[0], a[r, 1] * x[1]))


@kernel
def arm_inertia(jac: np.ndarray, minv_rows: np.ndarray, a: np.ndarray) -> None:
    """a = J M⁻¹ Jᵀ (6×6), ``minv_rows`` = (M⁻¹ Jᵀ)ᵀ over the arm dofs (6×7, what
    mj_solveM wrote)."""
    _mm(jac, minv_rows.T, a)


@kernel
def arm_nullspace(jac: np.ndarray, minv_rows: np.ndarray, lambda6: np.ndarray, lambda_t: np.ndarray,
                  payload: float, nullspace: np.ndarray) -> None:
    """nullspace = I − Jᵀ (Λ₆ (M⁻¹ Jᵀ)ᵀ) with Λ₆ as inverted, then the payload added to
    the translational diagonals of Λ₆ and Λ_t (`ArmState._update_dynamics`)."""
    x, y = np.empty((6, 7)), np.empty((7, 7))
    _mm(lambda6, minv_rows, x)
    _mm(jac.T, x, y)
    for i in range(7):
        for j in range(7):
            nullspace[i, j] = (1.0 if i == j else 0.0) - y[i, j]
    for i in range(3):
        lambda6[i, i] += payload
        lambda_t[i, i] += payload


@kernel
def fold_gains(jac: np.ndarray, lambda6: np.ndarray, null: np.ndarray, posture: np.ndarray, gain_diag: np.ndarray,
               kn: float, dn: float, load: float, w: np.ndarray, c: np.ndarray) -> None:
    """`CartesianController.fold_gains`: task = Jᵀ Λ₆, W = [task | −K_n N | −(task G) J −
    D_n N], c = K_n N q₀ + L J_z."""
    task, scaled, coupled, npost = np.empty((7, 6)), np.empty((7, 6)), np.empty((7, 7)), np.empty(7)
    _mm(jac.T, lambda6, task)
    for i in range(7):
        for j in range(6):
            scaled[i, j] = -(task[i, j] * gain_diag[j])
    _mm(scaled, jac, coupled)
    _mv7(null, posture, npost)
    for i in range(7):
        for j in range(6):
            w[i, j] = task[i, j]
        for j in range(7):
            w[i, 6 + j] = -kn * null[i, j]
            w[i, 13 + j] = coupled[i, j] - dn * null[i, j]
        c[i] = kn * npost[i] + load * jac[2, i]


@kernel
def momentum_map(rotation: np.ndarray, com_offset: np.ndarray, jac: np.ndarray, mass: float, gripper_mass: float,
                 skew: np.ndarray, out: np.ndarray) -> None:
    """`MomentumObserver.refresh_map`: P = m J_p − m_g [R c]× J_r."""
    rc = np.empty(3)
    _mv3(rotation, com_offset, rc)
    cx, cy, cz = rc[0], rc[1], rc[2]
    skew[0, 0], skew[0, 1], skew[0, 2] = 0.0, -cz, cy
    skew[1, 0], skew[1, 1], skew[1, 2] = cz, 0.0, -cx
    skew[2, 0], skew[2, 1], skew[2, 2] = -cy, cx, 0.0
    coupled = np.empty((3, 7))
    _mm(skew, jac[3:], coupled)
    for i in range(3):
        for j in range(7):
            out[i, j] = mass * jac[i, j] - gripper_mass * coupled[i, j]
