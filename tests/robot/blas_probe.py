"""Whether numpy's BLAS on this machine sums small products in the order the robot's
compiled arithmetic models (OpenBLAS on x86-64: `handover_sim.robot.dynamics`), judged
by an independent pure-Python reference (exact fused multiply-adds via fractions). Where
it does not, the bit-for-bit tests against numpy skip: the compiled numbers are then
deterministic but not that machine's numpy bits."""

from fractions import Fraction
from functools import cache

import numpy as np


def _fma(a: float, b: float, c: float) -> float:
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _dgemm(a, b):
    out = np.empty((a.shape[0], b.shape[1]))
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            s = a[i, 0] * b[0, j]
            for k in range(1, a.shape[1]):
                s = _fma(a[i, k], b[k, j], s)
            out[i, j] = s
    return out


def _dgemv7(a, x):
    out = np.empty(a.shape[0])
    for r in range(a.shape[0]):
        p = [a[r, k] * x[k] for k in range(4)]
        tail = _fma(a[r, 6], x[6], _fma(a[r, 4], x[4], a[r, 5] * x[5]))
        out[r] = (0.0 + ((p[0] + p[2]) + (p[1] + p[3]))) + tail
    return out


@cache
def numpy_sums_like_openblas() -> bool:
    rng = np.random.default_rng(12)
    for _ in range(20):
        jac = rng.normal(size=(6, 10))[:, 1:8]
        other = rng.normal(size=(6, 10))[:, 1:8].T
        x = rng.normal(size=7)
        if not (np.array_equal(jac @ other, _dgemm(np.array(jac), np.array(other)))
                and np.array_equal(jac @ x, _dgemv7(np.array(jac), x))):
            return False
    return True


def skip_unless_openblas_order():
    import pytest

    if not numpy_sums_like_openblas():
        pytest.skip("numpy's BLAS here sums small products in another order than OpenBLAS on x86-64")
