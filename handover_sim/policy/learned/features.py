"""What the learned release classifiers see: a window of the robot's recent force and
motion samples, turned into a fixed feature vector (numpy only).

Samples are taken at 200 Hz (``SAMPLE_RATE_HZ``, the contact model's rate and the
dataset's default row rate) from the observation: the observer force f (world, N),
the commanded vertical velocity u_z (m/s) and the time. The same `ForceWindow` is fed
from a policy's observations at run time and from a dataset's step rows in training
(`handover_sim.training.examples`), so the two compute the same numbers.

Feature sets (forces relative to the load L, the object's weight as measured at rest):

- ``force``: mean, min, max, last, standard deviation and slope (1/s) of f_z / L over
  the window; mean and max of the lateral force ‖f_xy‖ / L; mean ‖f‖ (N); L (N); the
  time since the robot first sensed contact (‖f‖ ≥ 0.5 N; s, capped at 5 s);
- ``force_motion``: ``force`` and the motion it was sensed under: the standard
  deviation of u_z (m/s), the correlation of u_z and f_z, and the least-squares
  weights (N·s/m, divided by L) of f_z on [max(u_z, 0), min(u_z, 0)] — the quantities
  the paper's Bayesian contact model estimates, here without its prior or confidence set.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["FEATURE_NAMES", "FEATURE_SETS", "SAMPLE_RATE_HZ", "ForceWindow", "feature_names", "window_features"]

#: Samples per second in the window (Hz).
SAMPLE_RATE_HZ = 200.0
#: Cap of the time-since-contact feature (s): past it a grasp's timing says no more.
_MAX_CONTACT_AGE_S = 5.0
#: Ridge term of the u_z → f_z fit ((m/s)²·samples): keeps the weights finite while the
#: robot holds still (u_z ≈ 0), where they carry no information.
_RIDGE = 1e-4

_FORCE = ("fz_mean", "fz_min", "fz_max", "fz_last", "fz_std", "fz_slope_per_s", "lateral_mean", "lateral_max",
          "force_norm_mean_n", "load_n", "contact_age_s")
_MOTION = ("uz_std_mps", "uz_fz_corr", "weight_up", "weight_down")
#: Feature names of each set, in vector order.
FEATURE_SETS: dict[str, tuple[str, ...]] = {"force": _FORCE, "force_motion": _FORCE + _MOTION}
FEATURE_NAMES = FEATURE_SETS["force_motion"]


def feature_names(feature_set: str) -> tuple[str, ...]:
    return FEATURE_SETS[feature_set]


class ForceWindow:
    """The last `n` samples (t, f_x, f_y, f_z, u_z) in a ring buffer, and the contact onset."""

    def __init__(self, window_s: float, contact_threshold_n: float = 0.5) -> None:
        self.n = max(2, int(round(window_s * SAMPLE_RATE_HZ)))
        self.contact_threshold_n = float(contact_threshold_n)
        self._buffer = np.zeros((self.n, 5))
        self.reset()

    def reset(self) -> None:
        self._count = 0
        self.contact_time_s: float | None = None

    def add(self, time_s: float, force_n, uz_mps: float) -> None:
        fx, fy, fz = float(force_n[0]), float(force_n[1]), float(force_n[2])
        row = self._buffer[self._count % self.n]
        row[0], row[1], row[2], row[3], row[4] = time_s, fx, fy, fz, uz_mps
        self._count += 1
        if self.contact_time_s is None and math.sqrt(fx * fx + fy * fy + fz * fz) >= self.contact_threshold_n:
            self.contact_time_s = time_s

    @property
    def in_contact(self) -> bool:
        """The robot has sensed contact (latched from the first sample with ‖f‖ ≥ threshold)."""
        return self.contact_time_s is not None

    def samples(self) -> np.ndarray:
        """The window's samples, oldest first (fewer than n until it has filled)."""
        if self._count <= self.n:
            return self._buffer[:self._count]
        start = self._count % self.n
        return np.concatenate((self._buffer[start:], self._buffer[:start]))

    def features(self, load_n: float, feature_set: str) -> np.ndarray:
        """The feature vector of `feature_set` (see the module docstring)."""
        contact = math.nan if self.contact_time_s is None else self.contact_time_s
        return window_features(self.samples()[None], load_n, np.array([contact]), feature_set)[0]


def window_features(samples: np.ndarray, load_n: float, contact_time_s: np.ndarray, feature_set: str) -> np.ndarray:
    """Features of m windows at once: `samples` (m × n × 5: t, f_x, f_y, f_z, u_z, oldest
    first), the contact onset of each (s, NaN: none yet) → m × k. A policy computes one
    window, training all decision steps of a trial: the same arithmetic."""
    if feature_set not in FEATURE_SETS:
        raise ValueError(f"unknown feature set {feature_set!r}; allowed: {', '.join(FEATURE_SETS)}")
    t, fx, fy, fz, uz = (samples[:, :, i] for i in range(5))
    z = fz / load_n
    lateral = np.hypot(fx, fy) / load_n
    z_mean = z.mean(axis=1)
    dt = t - t.mean(axis=1, keepdims=True)
    denom = (dt * dt).sum(axis=1)
    slope = np.divide((dt * (z - z_mean[:, None])).sum(axis=1), denom, out=np.zeros_like(denom), where=denom > 0)
    age = np.minimum(t[:, -1] - contact_time_s, _MAX_CONTACT_AGE_S)
    age = np.where(np.isnan(age), 0.0, age)
    columns = [z_mean, z.min(axis=1), z.max(axis=1), z[:, -1], z.std(axis=1), slope, lateral.mean(axis=1),
               lateral.max(axis=1), np.sqrt(fx * fx + fy * fy + fz * fz).mean(axis=1), np.full(len(t), load_n), age]
    if feature_set == "force_motion":
        su, sf = uz.std(axis=1), fz.std(axis=1)
        cov = ((uz - uz.mean(axis=1, keepdims=True)) * (fz - fz.mean(axis=1, keepdims=True))).mean(axis=1)
        scale = su * sf
        corr = np.divide(cov, scale, out=np.zeros_like(cov), where=scale > 0)
        up, down = np.maximum(uz, 0.0), np.minimum(uz, 0.0)
        a00, a01, a11 = (up * up).sum(axis=1) + _RIDGE, (up * down).sum(axis=1), (down * down).sum(axis=1) + _RIDGE
        b0, b1 = (up * fz).sum(axis=1), (down * fz).sum(axis=1)
        det = a00 * a11 - a01 * a01  # > 0: the ridge keeps the 2 × 2 system regular
        columns += [su, corr, (a11 * b0 - a01 * b1) / det / load_n, (a00 * b1 - a01 * b0) / det / load_n]
    return np.stack(columns, axis=1)
