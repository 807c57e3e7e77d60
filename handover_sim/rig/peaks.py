"""The peaks of the observer force a trial's observations show (the trial's peak_force
columns), folded in at each step's start by the rig's compiled step.

`force_peaks` needs the lateral part as Python's ``math.hypot`` gives it (the numbers the
outcome's columns had when Python folded them): `python_hypot` is CPython's algorithm for
normal numbers; for a subnormal lateral part CPython's own function gives it
(`fold_with_math_hypot`). Either way the fold is `fold_peaks`, once.
"""

from __future__ import annotations

import math

import numpy as np

from handover_sim.numba_ext import fma, kernel

__all__ = ["PEAKS_SIZE", "fold_peaks", "fold_with_math_hypot", "force_peaks", "python_hypot"]

#: Layout of the peaks vector: magnitude, up (+z), down (−z), lateral (N).
PEAKS_SIZE = 4
#: The smallest normal double: below it `python_hypot` leaves the answer to Python.
_DBL_MIN = 2.2250738585072014e-308


@kernel
def _norm2(ax: float, ay: float, max_e: int) -> float:
    """CPython's vector_norm (Modules/mathmodule.c) for two finite, non-negative numbers,
    the larger normal, with frexp exponent ``max_e``."""
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (ax * scale, ay * scale):  # lossless scaling
        hi = x * x
        lo = fma(x, x, -hi)  # the exact square is hi + lo
        total = csum + hi  # fast two-sum, lossless
        frac2 += (csum - total) + hi
        csum = total
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi = -h * h
    lo = fma(-h, h, -hi)
    total = csum + hi
    frac2 += (csum - total) + hi
    csum = total
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)  # differential correction
    return h / scale


@kernel
def python_hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` bit for bit when the larger of |x|, |y| is a normal number, 0,
    inf or NaN (CPython's own algorithm; libm's hypot can differ in the last bit). For a
    subnormal one it returns −1: CPython rounds those its own way; ask it."""
    ax, ay = abs(x), abs(y)
    found_nan = ax != ax or ay != ay
    largest = ax if ax > 0.0 else 0.0  # CPython's max loop from 0.0: NaN never the largest
    largest = ay if ay > largest else largest
    if math.isinf(largest):
        return largest
    if found_nan:
        return math.nan
    if largest == 0.0:
        return largest
    if largest < _DBL_MIN:
        return -1.0
    return _norm2(ax, ay, math.frexp(largest)[1])


@kernel
def fold_peaks(force: np.ndarray, lateral: float, peaks: np.ndarray) -> None:
    """Fold a force (world, N) with its lateral part ``lateral`` = hypot(f_x, f_y) into the
    peaks [magnitude, up (+z), down (−z), lateral] (max keeps the old value on ties and
    NaN, as Python's max)."""
    fz = force[2]
    magnitude = math.sqrt(fz * fz + lateral * lateral)
    if magnitude > peaks[0]:
        peaks[0] = magnitude
    if fz > peaks[1]:
        peaks[1] = fz
    if -fz > peaks[2]:
        peaks[2] = -fz
    if lateral > peaks[3]:
        peaks[3] = lateral


@kernel
def force_peaks(force: np.ndarray, peaks: np.ndarray) -> bool:
    """`fold_peaks` with `python_hypot`'s lateral part. False, having done nothing, for a
    subnormal one: `fold_with_math_hypot` then."""
    lateral = python_hypot(force[0], force[1])
    if lateral < 0.0:
        return False
    fold_peaks(force, lateral, peaks)
    return True


def fold_with_math_hypot(force: np.ndarray, peaks: np.ndarray) -> None:
    """`fold_peaks` with Python's own ``math.hypot`` (for what `force_peaks` leaves)."""
    fold_peaks(force, math.hypot(float(force[0]), float(force[1])), peaks)
