"""Bayesian linear model of the hand-object contact state (paper section "A Bayesian
Linear Model of Contact").

The vertical interaction force f_z (N) is regressed on the vertical desired velocity
u_z (m/s) through the features φ(u) = [ReLU(u), −ReLU(−u)] (paper eq.
(blr-feature-mapping)), so the weights w (N·s/m) are two linear impedances: w[0] for
upward motion (u > 0), w[1] for downward motion (u < 0).

The posterior over w is kept in information form, Λ = S⁻¹ and η = S⁻¹ m, on a sliding
window of the most recent ``window`` pairs (paper appendix eq.
(blr-weight-posterior-recursive), add and remove). Because φ(u) has at most one non-zero
entry, the data part of Λ is diagonal: the model only needs the four window sums
Σ u₊², Σ u₋², Σ f u₊, Σ f u₋ (u₊ = max(u, 0), u₋ = min(u, 0)). They are kept as
compensated (TwoSum / Neumaier) sums on plain Python floats, and re-summed exactly
(``math.fsum``) from the buffer once per window length, so the result equals the batch
posterior (paper eq. (blr-weight-posterior)) to rounding, however many updates ran.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Sequence

import numpy as np

__all__ = ["BayesianContactModel", "features"]


def features(u: np.ndarray | float) -> np.ndarray:
    """φ(u) = [ReLU(u), −ReLU(−u)], stacked on a new last axis (paper eq. (blr-feature-mapping))."""
    u = np.asarray(u, dtype=float)
    return np.stack([np.maximum(u, 0.0), np.minimum(u, 0.0)], axis=-1)


class BayesianContactModel:
    """Sliding-window Bayesian linear regression f_z = wᵀφ(u_z) + noise.

    Args:
        window: number of most recent (u, f) pairs the posterior is conditioned on
            (paper: 200 at 200 Hz).
        noise_var: measurement noise variance β (N²).
        prior_mean: prior mean m₀ of w (N·s/m), 2 entries.
        prior_cov: prior covariance S₀ of w ((N·s/m)²), 2×2 symmetric positive definite.
    """

    __slots__ = (
        "_window",
        "_beta",
        "_inv_beta",
        "_prior_mean",
        "_prior_cov",
        "_p00",
        "_p01",
        "_p11",
        "_h0",
        "_h1",
        "_buf",
        "_since_refresh",
        "_uu",
        "_fu",
        "_cache",
    )

    def __init__(
        self,
        *,
        window: int = 200,
        noise_var: float = 0.05,
        prior_mean: Sequence[float] = (0.0, 0.0),
        prior_cov: Sequence[Sequence[float]] | np.ndarray = ((2500.0, 0.0), (0.0, 2500.0)),
    ) -> None:
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
            raise ValueError(f"window must be a positive integer, got {window!r}")
        if not (math.isfinite(noise_var) and noise_var > 0):
            raise ValueError(f"noise_var must be positive and finite (N²), got {noise_var!r}")
        m0 = np.asarray(prior_mean, dtype=float)
        s0 = np.asarray(prior_cov, dtype=float)
        if m0.shape != (2,) or not np.all(np.isfinite(m0)):
            raise ValueError(f"prior_mean must be 2 finite numbers, got {prior_mean!r}")
        if s0.shape != (2, 2) or not np.all(np.isfinite(s0)) or not np.allclose(s0, s0.T, rtol=0, atol=0):
            raise ValueError(f"prior_cov must be a symmetric 2×2 matrix, got {prior_cov!r}")
        if np.linalg.eigvalsh(s0).min() <= 0:
            raise ValueError(f"prior_cov must be positive definite, got {prior_cov!r}")
        self._window = int(window)
        self._beta = float(noise_var)
        self._inv_beta = 1.0 / self._beta
        self._prior_mean = m0
        self._prior_cov = s0
        prior_precision = np.linalg.inv(s0)
        prior_info = prior_precision @ m0
        # Prior information matrix S₀⁻¹ and vector S₀⁻¹m₀ as plain floats (hot path).
        self._p00 = float(prior_precision[0, 0])
        self._p01 = float(0.5 * (prior_precision[0, 1] + prior_precision[1, 0]))
        self._p11 = float(prior_precision[1, 1])
        self._h0 = float(prior_info[0])
        self._h1 = float(prior_info[1])
        self.reset()

    # ------------------------------------------------------------------ data

    def reset(self) -> None:
        """Forget all data: back to the prior."""
        self._buf: deque[tuple[int, float, float, float, float]] = deque()
        self._since_refresh = 0
        # Window sums per segment: [sum, compensation] for u², and for f·u.
        self._uu = [[0.0, 0.0], [0.0, 0.0]]
        self._fu = [[0.0, 0.0], [0.0, 0.0]]
        self._cache = None

    def add(self, u: float, f: float) -> None:
        """Append the pair (u_z (m/s), f_z (N)); drop the oldest once the window is full.

        Paper eq. (blr-weight-posterior-recursive): Λ' = Λ ± β⁻¹φφᵀ, η' = η ± β⁻¹ f φ.
        """
        u = float(u)
        f = float(f)
        if not (math.isfinite(u) and math.isfinite(f)):
            raise ValueError(f"non-finite contact sample u={u!r}, f={f!r}")
        seg = 0 if u > 0.0 else (1 if u < 0.0 else -1)
        uu = u * u
        fu = f * u
        buf = self._buf
        buf.append((seg, uu, fu, u, f))
        if seg >= 0:
            _twosum_add(self._uu[seg], uu)
            _twosum_add(self._fu[seg], fu)
        if len(buf) > self._window:
            old_seg, old_uu, old_fu, _, _ = buf.popleft()
            if old_seg >= 0:
                _twosum_add(self._uu[old_seg], -old_uu)
                _twosum_add(self._fu[old_seg], -old_fu)
            self._since_refresh += 1
            if self._since_refresh >= self._window:
                self._refresh()
        self._cache = None

    def _refresh(self) -> None:
        """Re-sum the window exactly from the buffer (removes any accumulated rounding)."""
        for seg in (0, 1):
            self._uu[seg] = [math.fsum(s[1] for s in self._buf if s[0] == seg), 0.0]
            self._fu[seg] = [math.fsum(s[2] for s in self._buf if s[0] == seg), 0.0]
        self._since_refresh = 0

    # ------------------------------------------------------------ posterior

    def _posterior(self) -> tuple[float, float, float, float, float, float, float]:
        """(m0, m1, S00, S01, S11, Λ00, Λ11) from the information form, cached until the next add."""
        cache = self._cache
        if cache is None:
            ib = self._inv_beta
            a = self._p00 + ib * (self._uu[0][0] + self._uu[0][1])
            d = self._p11 + ib * (self._uu[1][0] + self._uu[1][1])
            b = self._p01
            h0 = self._h0 + ib * (self._fu[0][0] + self._fu[0][1])
            h1 = self._h1 + ib * (self._fu[1][0] + self._fu[1][1])
            det = a * d - b * b
            s00 = d / det
            s11 = a / det
            s01 = -b / det
            cache = (s00 * h0 + s01 * h1, s01 * h0 + s11 * h1, s00, s01, s11, a, d)
            self._cache = cache
        return cache

    @property
    def mean(self) -> np.ndarray:
        """Posterior mean m of w (N·s/m), paper eq. (blr-weight-posterior)."""
        c = self._posterior()
        return _frozen(np.array([c[0], c[1]]))

    @property
    def cov(self) -> np.ndarray:
        """Posterior covariance S of w ((N·s/m)²), paper eq. (blr-weight-posterior)."""
        c = self._posterior()
        return _frozen(np.array([[c[2], c[3]], [c[3], c[4]]]))

    @property
    def precision(self) -> np.ndarray:
        """Posterior information matrix Λ = S⁻¹."""
        c = self._posterior()
        return _frozen(np.array([[c[5], self._p01], [self._p01, c[6]]]))

    def mean_cov_floats(self) -> tuple[float, float, float, float, float]:
        """(m0, m1, S00, S01, S11) as floats, for callers on a hot path."""
        return self._posterior()[:5]

    def predict(self, u: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean mᵀφ(u) (N) and variance φᵀSφ (N²) of f at inputs u (m/s).

        Paper eq. (blr-predictive-distribution); like the paper, the variance is that of
        the regression line, without the measurement noise β.
        """
        phi = features(u)
        mean = phi @ self.mean
        var = np.einsum("...i,ij,...j->...", phi, self.cov, phi)
        return mean, var

    # --------------------------------------------------------------- planning

    def predicted_precision(self, new_inputs: np.ndarray) -> np.ndarray:
        """Information matrices after appending ``new_inputs`` (…, K) to the window.

        Exact sliding window: of the current samples, only the newest
        ``window − K`` survive (all of them if the window does not overflow); the covariance
        depends on inputs only (paper eq. (blr-weight-posterior)), so forces are not needed.
        Returns (…, 2, 2).
        """
        new_inputs = np.asarray(new_inputs, dtype=float)
        k = new_inputs.shape[-1]
        if k > self._window:
            new_inputs = new_inputs[..., k - self._window :]
            k = self._window
        keep0, keep1 = self.retained_input_sums(k)
        ib = self._inv_beta
        add0 = np.sum(np.square(np.maximum(new_inputs, 0.0)), axis=-1)
        add1 = np.sum(np.square(np.minimum(new_inputs, 0.0)), axis=-1)
        out = np.empty(new_inputs.shape[:-1] + (2, 2))
        out[..., 0, 0] = self._p00 + ib * (keep0 + add0)
        out[..., 1, 1] = self._p11 + ib * (keep1 + add1)
        out[..., 0, 1] = self._p01
        out[..., 1, 0] = self._p01
        return out

    def retained_input_sums(self, n_new: int) -> tuple[float, float]:
        """(Σ u₊², Σ u₋²) over the current samples still in the window after ``n_new`` more."""
        n = len(self._buf)
        drop = max(0, n + n_new - self._window)
        if drop == 0:
            return (self._uu[0][0] + self._uu[0][1], self._uu[1][0] + self._uu[1][1])
        kept = list(self._buf)[drop:]
        return (
            math.fsum(s[1] for s in kept if s[0] == 0),
            math.fsum(s[1] for s in kept if s[0] == 1),
        )

    def log_det_precision(self) -> float:
        """log |Λ| = −log |S| of the current posterior."""
        c = self._posterior()
        return math.log(c[5] * c[6] - self._p01 * self._p01)

    # ---------------------------------------------------------------- misc

    @property
    def window(self) -> int:
        """Capacity of the sliding window (pairs)."""
        return self._window

    @property
    def noise_var(self) -> float:
        """Measurement noise variance β (N²)."""
        return self._beta

    @property
    def prior_mean(self) -> np.ndarray:
        return _frozen(self._prior_mean.copy())

    @property
    def prior_cov(self) -> np.ndarray:
        return _frozen(self._prior_cov.copy())

    def data(self) -> tuple[np.ndarray, np.ndarray]:
        """The pairs in the window, oldest first: (u (m/s), f (N))."""
        u = np.fromiter((s[3] for s in self._buf), dtype=float, count=len(self._buf))
        f = np.fromiter((s[4] for s in self._buf), dtype=float, count=len(self._buf))
        return u, f

    def __len__(self) -> int:
        return len(self._buf)

    def copy(self) -> "BayesianContactModel":
        """An independent copy (same prior, window and data)."""
        new = BayesianContactModel.__new__(BayesianContactModel)
        for name in self.__slots__:
            setattr(new, name, getattr(self, name))
        new._buf = deque(self._buf)
        new._uu = [list(x) for x in self._uu]
        new._fu = [list(x) for x in self._fu]
        return new


def _twosum_add(acc: list[float], x: float) -> None:
    """acc = [s, c] ← s + c + x with Neumaier compensation (TwoSum error kept in c)."""
    s = acc[0]
    t = s + x
    if abs(s) >= abs(x):
        acc[1] += (s - t) + x
    else:
        acc[1] += (x - t) + s
    acc[0] = t


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a
