"""Firm-grasp check: c-feasibility of target forces (paper section "Evaluating Grasp
Firmness").

A target force f (N) is c-feasible under the model ⟨m, S⟩ when, for every weight w in
the c-confidence ellipsoid W_c = {m + P z : ‖z‖ ≤ 1}, P Pᵀ = χ²₂(c) S, some input
u ∈ [−v_max, v_max] gives wᵀφ(u) = f (paper eqs. (full-c-feasibility),
(blr-weight-set-confidence)). The paper's sufficient condition: in one partition
U' ∈ {U⁻ = [−v_max, 0], U⁺ = [0, v_max]} both robust LPs are feasible (paper eqs.
(robust-lp-less-than-target), (robust-lp-greater-than-target)):

    ∃u ∈ U':  (E'(m + P z)) u ≤ f  ∀‖z‖ ≤ 1        (less)
    ∃u ∈ U':  (E'(m + P z)) u ≥ f  ∀‖z‖ ≤ 1        (greater)

with E⁺ = [1 0], E⁻ = [0 1].

Closed form (``solver="closed_form"``). Write μ = E'm and σ = ‖Pᵀ E'ᵀ‖ = √(χ²₂(c) S_jj)
(j the partition's weight index). Over ‖z‖ ≤ 1, (E'Pz) ranges over exactly [−σ, σ], so

    less:     max_z (μ + (E'P)z) u = μu + σ|u| ≤ f
    greater:  min_z (μ + (E'P)z) u = μu − σ|u| ≥ f .

On U' the sign of u is fixed, so both left sides are linear in u and their extremes lie
at the interval ends u = 0 and |u| = v_max:

    U⁺ (u = s ≥ 0):   less ⇔ min(0, (μ₊ + σ₊) v_max) ≤ f,   greater ⇔ max(0, (μ₊ − σ₊) v_max) ≥ f
    U⁻ (u = −s ≤ 0):  less ⇔ min(0, (σ₋ − μ₋) v_max) ≤ f,   greater ⇔ max(0, −(μ₋ + σ₋) v_max) ≥ f

The u = 0 end makes "less" trivially feasible for f ≥ 0 and "greater" for f ≤ 0 (the
boundary case 0 ≤ f at u = 0 counts as feasible, as in the LP); a non-zero target is
therefore decided by the |u| = v_max end alone. We report the signed margin (N) of the
decision: per LP the slack of its best u (≥ 0 ⇔ feasible), per partition the smaller of
its two, per target the larger over the partitions; the target is feasible iff its
margin ≥ 0.

Reference (``solver="cvxpy"``): the robust LPs written as the SOCPs they are,
μu + ‖Pᵀ E'ᵀ u‖ ≤ f and μu − ‖Pᵀ E'ᵀ u‖ ≥ f, in cvxpy with DPP parameters and solved by
Clarabel, with a common slack τ that is maximised: τ* is the same margin, feasible iff
τ* ≥ 0 (see ``_socp_problems`` for why not a bare feasibility problem).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

__all__ = [
    "CONFIDENCE",
    "LOAD_FRACTION",
    "OPPOSING_FORCE_N",
    "FirmnessResult",
    "Solver",
    "TargetFeasibility",
    "c_feasible",
    "chi2_quantile",
    "confidence_ellipsoid_matrix",
    "is_firm_grasp",
    "robust_lp_margins",
    "robust_lp_margins_cvxpy",
    "target_forces",
]

Solver = Literal["closed_form", "cvxpy"]
SOLVERS: tuple[str, ...] = ("closed_form", "cvxpy")

#: Opposing-force magnitude of the target set (N), paper: 0.5 N.
OPPOSING_FORCE_N = 0.5
#: Fraction of the load L the human must be able to support, paper: 0.5.
LOAD_FRACTION = 0.5
#: Confidence level c of the weight ellipsoid, paper: 0.99.
CONFIDENCE = 0.99


@dataclass(frozen=True, kw_only=True)
class TargetFeasibility:
    """Outcome of the c-feasibility check of one target force."""

    #: Target force f (N).
    target_n: float
    #: Whether f is c-feasible (both robust LPs feasible in at least one partition).
    feasible: bool
    #: The partition that proves feasibility ("+" for U⁺, "-" for U⁻), or None.
    partition: Literal["+", "-"] | None
    #: Signed decision margin (N): ≥ 0 iff feasible.
    margin_n: float


@dataclass(frozen=True, kw_only=True)
class FirmnessResult:
    """Firm-grasp decision with one entry per target force."""

    #: All targets c-feasible.
    firm: bool
    #: Per-target outcome, in the order {0.5 L, 0.5, −0.5} N.
    targets: tuple[TargetFeasibility, ...]


@functools.lru_cache(maxsize=32)
def chi2_quantile(confidence: float) -> float:
    """χ²₂(c): radius² of the c-confidence ellipse of a 2-D Gaussian (cached)."""
    _check_confidence(confidence)
    from scipy.stats import chi2

    return float(chi2.ppf(confidence, df=2))


def confidence_ellipsoid_matrix(cov: np.ndarray, confidence: float) -> np.ndarray:
    """Symmetric positive (semi)definite P with P Pᵀ = χ²₂(c) S (paper eq. (blr-weight-set-confidence))."""
    cov = np.asarray(cov, dtype=float)
    vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    return (vecs * np.sqrt(np.maximum(vals, 0.0) * chi2_quantile(confidence))) @ vecs.T


def target_forces(
    load_n: float, load_fraction: float = LOAD_FRACTION, opposing_force_n: float = OPPOSING_FORCE_N
) -> tuple[float, float, float]:
    """The paper's minimal target set {0.5 L, 0.5, −0.5} (N)."""
    return (load_fraction * load_n, opposing_force_n, -opposing_force_n)


def c_feasible(
    mean: Sequence[float] | np.ndarray,
    cov: Sequence[Sequence[float]] | np.ndarray,
    target_force: float,
    v_max: float,
    confidence: float = CONFIDENCE,
    solver: Solver = "closed_form",
) -> TargetFeasibility:
    """Is ``target_force`` (N) c-feasible under ⟨mean, cov⟩ for |u| ≤ ``v_max`` (m/s)?"""
    if solver == "closed_form":
        m0, m1 = float(mean[0]), float(mean[1])
        s00, s11 = float(cov[0][0]), float(cov[1][1])
        return _closed_form(m0, m1, s00, s11, float(target_force), float(v_max), chi2_quantile(confidence))
    if solver == "cvxpy":
        _check_inputs(v_max)
        return _cvxpy_feasible(
            np.asarray(mean, dtype=float), np.asarray(cov, dtype=float), float(target_force), float(v_max), confidence
        )
    raise ValueError(f"unknown firmness solver {solver!r}; allowed: {list(SOLVERS)}")


def is_firm_grasp(
    mean: Sequence[float] | np.ndarray,
    cov: Sequence[Sequence[float]] | np.ndarray,
    load: float,
    v_max: float,
    confidence: float = CONFIDENCE,
    solver: Solver = "closed_form",
    *,
    load_fraction: float = LOAD_FRACTION,
    opposing_force_n: float = OPPOSING_FORCE_N,
) -> FirmnessResult:
    """Firm grasp: every target in {0.5 L, 0.5, −0.5} N is c-feasible (paper section
    "Firm Grasp as Feasibility of Desired Outputs"); ``load`` is L (N)."""
    targets = target_forces(float(load), load_fraction, opposing_force_n)
    results = tuple(c_feasible(mean, cov, t, v_max, confidence, solver) for t in targets)
    return FirmnessResult(firm=all(r.feasible for r in results), targets=results)


# ---------------------------------------------------------------- closed form


def robust_lp_margins(
    mean: Sequence[float] | np.ndarray,
    cov: Sequence[Sequence[float]] | np.ndarray,
    target_force: float,
    v_max: float,
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float, float]:
    """Closed-form slack (N) of the best u of each robust LP: (less U⁺, greater U⁺,
    less U⁻, greater U⁻); each LP is feasible iff its slack ≥ 0 (see module docstring)."""
    return _lp_margins(
        float(mean[0]), float(mean[1]), float(cov[0][0]), float(cov[1][1]),
        float(target_force), float(v_max), chi2_quantile(confidence),
    )


def _lp_margins(
    m0: float, m1: float, s00: float, s11: float, f: float, v_max: float, chi2: float
) -> tuple[float, float, float, float]:
    if not (v_max > 0.0 and math.isfinite(v_max)):
        _check_inputs(v_max)
    if not (s00 >= 0.0 and s11 >= 0.0):
        raise ValueError(f"covariance diagonal must be non-negative, got {s00!r}, {s11!r}")
    sig_p = math.sqrt(chi2 * s00)  # σ₊ = ‖Pᵀ E⁺ᵀ‖
    sig_m = math.sqrt(chi2 * s11)  # σ₋ = ‖Pᵀ E⁻ᵀ‖
    return (
        # U⁺ = [0, v_max], weight w₀ ∈ [m0 − σ₊, m0 + σ₊]: ends u = 0 and u = v_max.
        f - min(0.0, (m0 + sig_p) * v_max),
        max(0.0, (m0 - sig_p) * v_max) - f,
        # U⁻ = [−v_max, 0], weight w₁ ∈ [m1 − σ₋, m1 + σ₋]: ends u = 0 and u = −v_max.
        f - min(0.0, (sig_m - m1) * v_max),
        max(0.0, -(m1 + sig_m) * v_max) - f,
    )


def _closed_form(
    m0: float, m1: float, s00: float, s11: float, f: float, v_max: float, chi2: float
) -> TargetFeasibility:
    less_p, greater_p, less_m, greater_m = _lp_margins(m0, m1, s00, s11, f, v_max, chi2)
    margin_p = min(less_p, greater_p)
    margin_m = min(less_m, greater_m)
    part = "+" if margin_p >= 0.0 else ("-" if margin_m >= 0.0 else None)
    return TargetFeasibility(
        target_n=f, feasible=part is not None, partition=part, margin_n=max(margin_p, margin_m)
    )


def _check_confidence(confidence: float) -> None:
    if not (isinstance(confidence, (int, float)) and 0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")


def _check_inputs(v_max: float) -> None:
    if not (isinstance(v_max, (int, float)) and math.isfinite(v_max) and v_max > 0.0):
        raise ValueError(f"v_max must be positive and finite (m/s), got {v_max!r}")


# --------------------------------------------------------------------- cvxpy


@functools.lru_cache(maxsize=1)
def _socp_problems():
    """Per partition, its two robust LPs as one DPP-parametrised cvxpy SOCP, built once.

    Each robust constraint gets the common slack τ, which is maximised:

        max τ  s.t.  u_l, u_g ∈ U',  μ u_l + ‖p u_l‖ + τ ≤ f,  μ u_g − ‖p u_g‖ − τ ≥ f

    (p = Pᵀ E'ᵀ). The problem is always feasible and bounded; its optimum τ* is the
    partition's margin, and both robust LPs are feasible iff τ* ≥ 0. (Posed as bare
    feasibility problems, min 0, Clarabel failed or misreported on a few % of random
    models, clearly infeasible ones included; the slack form has no such failure.)
    The data are divided by a per-call scale so the SOCP is well conditioned.
    """
    import cvxpy as cp

    problems = {}
    for part in ("+", "-"):
        u_less, u_greater, tau = cp.Variable(), cp.Variable(), cp.Variable()
        mu = cp.Parameter()
        p = cp.Parameter(2)
        f = cp.Parameter()
        v_max = cp.Parameter(nonneg=True)
        constraints = []
        for u in (u_less, u_greater):
            constraints += [u >= 0, u <= v_max] if part == "+" else [u >= -v_max, u <= 0]
        constraints += [
            mu * u_less + cp.norm(p * u_less, 2) + tau <= f,  # paper eq. (robust-lp-less-than-target)
            mu * u_greater - cp.norm(p * u_greater, 2) - tau >= f,  # paper eq. (robust-lp-greater-than-target)
        ]
        problem = cp.Problem(cp.Maximize(tau), constraints)
        if not problem.is_dpp():
            raise RuntimeError("robust LP is not DPP; cvxpy would re-canonicalise every solve")
        problems[part] = (problem, tau, mu, p, f, v_max)
    return problems


def _cvxpy_feasible(mean: np.ndarray, cov: np.ndarray, f: float, v_max: float, confidence: float) -> TargetFeasibility:
    import cvxpy as cp

    P = confidence_ellipsoid_matrix(cov, confidence)
    problems = _socp_problems()
    margins = {}
    for part, j in (("+", 0), ("-", 1)):
        problem, tau, mu, p, fp, vp = problems[part]
        column = P.T[:, j]  # Pᵀ E'ᵀ
        scale = max(abs(f), (abs(float(mean[j])) + float(np.linalg.norm(column))) * v_max, 1e-12)
        mu.value = float(mean[j]) / scale
        p.value = column / scale
        fp.value = f / scale
        vp.value = v_max
        problem.solve(solver=cp.CLARABEL)
        if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise RuntimeError(f"Clarabel returned status {problem.status!r} on the robust LPs of U{part}")
        margins[part] = float(tau.value) * scale
    found = "+" if margins["+"] >= 0.0 else ("-" if margins["-"] >= 0.0 else None)
    return TargetFeasibility(target_n=f, feasible=found is not None, partition=found, margin_n=max(margins.values()))


def robust_lp_margins_cvxpy(
    mu: np.ndarray,
    p: np.ndarray,
    target_n: np.ndarray,
    u_low: np.ndarray,
    u_high: np.ndarray,
    sense: np.ndarray,
) -> np.ndarray:
    """Margins (N) of many independent robust LPs at once, by cvxpy + Clarabel.

    Instance i is "∃u ∈ [u_low, u_high]: s μ u + ‖p u‖ ≤ s f", the sign-normalised form
    of paper eqs. (robust-lp-less-than-target) (sense s = +1) and
    (robust-lp-greater-than-target) (s = −1, i.e. μu − ‖pu‖ ≥ f). One SOCP maximises
    Σ τ_i with s μ_i u_i + ‖p_i u_i‖ − s f_i + τ_i ≤ 0 (each row divided by its own
    scale); the instances are independent, so each τ_i* is that LP's margin, ≥ 0 iff it
    is feasible. The batched reference for the closed form, ``robust_lp_margins``.
    """
    import cvxpy as cp

    mu = np.asarray(mu, dtype=float)
    p = np.asarray(p, dtype=float)
    f = np.asarray(target_n, dtype=float)
    sg = np.asarray(sense, dtype=float)
    lo = np.asarray(u_low, dtype=float)
    hi = np.asarray(u_high, dtype=float)
    scale = np.maximum(
        np.maximum(np.abs(f), (np.abs(mu) + np.linalg.norm(p, axis=1)) * np.maximum(np.abs(lo), np.abs(hi))), 1e-12
    )
    n = mu.shape[0]
    u = cp.Variable(n)
    tau = cp.Variable(n)
    cone = cp.Variable(n)
    constraints = [
        u >= lo,
        u <= hi,
        cp.multiply(sg * mu / scale, u) + cone - sg * f / scale + tau <= 0,
        cp.SOC(cone, cp.multiply((p / scale[:, None]).T, cp.vstack([u, u])), axis=0),
    ]
    problem = cp.Problem(cp.Maximize(cp.sum(tau)), constraints)
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise RuntimeError(f"Clarabel returned status {problem.status!r} on the batched robust LPs")
    return tau.value * scale
