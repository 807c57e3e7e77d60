"""Firm-grasp check: closed form against cvxpy + Clarabel, and worked cases."""

from __future__ import annotations

import numpy as np
import pytest

from handover_sim.policy.active_sensing.firmness import (
    c_feasible,
    chi2_quantile,
    confidence_ellipsoid_matrix,
    is_firm_grasp,
    robust_lp_margins,
    robust_lp_margins_cvxpy,
    target_forces,
)

V_MAX = 0.1
C = 0.99
#: Cases with |decision margin| below this (N) are left out of the agreement checks: the
#: solver's own tolerance (1e-10 gap, feasibility) cannot resolve them.
MARGIN_EXCLUDED_N = 1e-6


def random_models(n: int, rng: np.random.Generator):
    """Means, covariances and loads spanning touch, grasp and no-contact models; about
    half are then moved onto the decision boundary of one target and partition, and
    pushed off it by a signed gap of 1e-5 … 1e-2 N, so both sides of every boundary
    (u = v_max end, either partition, either sense) are exercised."""
    means = rng.normal(0.0, 30.0, (n, 2))
    means[rng.random(n) < 0.3] *= 0.05
    a = rng.normal(size=(n, 2, 2)) * np.exp(rng.uniform(-4, 3, (n, 1, 1)))
    covs = a @ np.transpose(a, (0, 2, 1)) + 1e-6 * np.eye(2)
    loads = rng.uniform(0.3, 15.0, n)
    target_index = rng.integers(0, 3, n)
    chi2 = chi2_quantile(C)
    near = rng.random(n) < 0.5
    for i in np.flatnonzero(near):
        f = target_forces(loads[i])[target_index[i]]
        part = rng.integers(0, 2)  # 0: U⁺ (w0), 1: U⁻ (w1)
        sigma = np.sqrt(chi2 * covs[i, part, part])
        gap = rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-5, -2)
        # Put the deciding |u| = v_max end of the non-trivial LP at f + gap.
        if part == 0:
            means[i, 0] = (f + gap) / V_MAX + sigma if f > 0 else (f - gap) / V_MAX - sigma
        else:
            means[i, 1] = -(f + gap) / V_MAX - sigma if f > 0 else sigma - (f - gap) / V_MAX
    return means, covs, loads, target_index, near


def lp_instances(means, covs, targets):
    """The four robust LPs (less/greater × U⁺/U⁻) of each (model, target) as rows for
    ``robust_lp_margins_cvxpy``, in the order of ``robust_lp_margins``."""
    mu, p, f, lo, hi, sense = [], [], [], [], [], []
    for m, s, t in zip(means, covs, targets):
        P = confidence_ellipsoid_matrix(s, C)
        for j, (a, b) in ((0, (0.0, V_MAX)), (1, (-V_MAX, 0.0))):
            for sg in (1.0, -1.0):
                mu.append(m[j])
                p.append(P.T[:, j])
                f.append(t)
                lo.append(a)
                hi.append(b)
                sense.append(sg)
    return [np.array(x) for x in (mu, p, f, lo, hi, sense)]


def test_closed_form_agrees_with_cvxpy_clarabel_on_1e4_models():
    rng = np.random.default_rng(7)
    n = 10_000
    means, covs, loads, target_index, _ = random_models(n, rng)
    targets = np.array([target_forces(L) for L in loads])  # (n, 3)
    flat_m = np.repeat(means, 3, axis=0)
    flat_s = np.repeat(covs, 3, axis=0)
    flat_t = targets.reshape(-1)
    closed = np.array([robust_lp_margins(m, s, t, V_MAX, C) for m, s, t in zip(flat_m, flat_s, flat_t)])
    decision = np.array([c_feasible(m, s, t, V_MAX, C) for m, s, t in zip(flat_m, flat_s, flat_t)])
    feasible = np.array([d.feasible for d in decision])
    margin = np.array([d.margin_n for d in decision])
    # Reference: every robust LP solved by Clarabel through cvxpy, in batches.
    ref = np.empty(closed.size)
    inst = lp_instances(flat_m, flat_s, flat_t)
    batch = 24_000
    for lo in range(0, ref.size, batch):
        ref[lo : lo + batch] = robust_lp_margins_cvxpy(*(x[lo : lo + batch] for x in inst))
    ref = ref.reshape(-1, 4)
    # 1) Each LP: the closed-form margin equals Clarabel's optimum (relative to the data scale).
    scale = np.maximum(np.abs(flat_t), (np.abs(flat_m).max(axis=1) + np.sqrt(flat_s.trace(axis1=1, axis2=2) * 10)) * V_MAX)
    assert np.max(np.abs(ref - closed) / scale[:, None]) < 1e-7
    # 2) Each target's c-feasibility decision.
    lp_ok = ref >= 0.0
    ref_feasible = (lp_ok[:, 0] & lp_ok[:, 1]) | (lp_ok[:, 2] & lp_ok[:, 3])
    resolvable = np.abs(margin) >= MARGIN_EXCLUDED_N
    near = resolvable & (np.abs(margin) < 1e-2)
    assert resolvable.sum() >= 29_000  # almost nothing excluded
    assert near.sum() >= 3_000  # and many decisions within 1 cN of the boundary
    assert feasible[resolvable].sum() > 5_000 and (~feasible[resolvable]).sum() > 5_000
    mismatch = np.flatnonzero(resolvable & (feasible != ref_feasible))
    assert mismatch.size == 0, [(flat_m[i], flat_s[i], flat_t[i], margin[i]) for i in mismatch[:5]]


def test_closed_form_agrees_with_per_call_cvxpy_feasibility_socps():
    """The paper's route itself (feasibility SOCPs, Clarabel status) on a smaller sample."""
    rng = np.random.default_rng(11)
    means, covs, loads, _, _ = random_models(150, rng)
    checked = 0
    for m, s, L in zip(means, covs, loads):
        fast = is_firm_grasp(m, s, L, V_MAX, C, solver="closed_form")
        ref = is_firm_grasp(m, s, L, V_MAX, C, solver="cvxpy")
        for a, b in zip(fast.targets, ref.targets):
            assert b.margin_n == pytest.approx(a.margin_n, rel=1e-6, abs=1e-7), (m, s, a, b)
            if abs(a.margin_n) < MARGIN_EXCLUDED_N:
                continue
            assert a.feasible == b.feasible, (m, s, a, b)
            assert a.partition == b.partition, (m, s, a, b)
            checked += 1
    assert checked >= 400


def firm(mean, cov, load=5.0):
    return is_firm_grasp(np.asarray(mean, float), np.asarray(cov, float), load, V_MAX, C)


def test_touch_from_below_is_not_firm():
    """Resists only downward robot motion (w1 < 0, w0 ≈ 0): cannot pull down (−0.5 N)."""
    result = firm([0.0, -40.0], np.diag([1.0, 1.0]))
    assert not result.firm
    assert [t.feasible for t in result.targets] == [True, True, False]
    assert result.targets[0].partition == "-" and result.targets[1].partition == "-"


def test_bidirectional_resistance_is_firm():
    """Resists both directions well beyond 0.5 L and 0.5 N at v_max: firm."""
    result = firm([-40.0, -40.0], np.diag([1.0, 1.0]))
    assert result.firm
    assert [t.partition for t in result.targets] == ["-", "-", "+"]
    assert result.targets[0].margin_n == pytest.approx(4.0 - np.sqrt(chi2_quantile(C)) * 0.1 - 2.5)


@pytest.mark.parametrize("cov, failing", [(np.diag([400.0, 1.0]), [2]), (np.diag([1.0, 400.0]), [0, 1])])
def test_high_variance_in_either_segment_is_not_firm(cov, failing):
    result = firm([-40.0, -40.0], cov)
    assert not result.firm
    assert [i for i, t in enumerate(result.targets) if not t.feasible] == failing


def test_no_contact_model_is_not_firm():
    result = firm([0.0, 0.0], np.diag([1e-3, 1e-3]))
    assert [t.feasible for t in result.targets] == [False, False, False]


def test_boundary_is_decided_at_u_equal_v_max_and_zero():
    """Zero variance: −0.5 N needs w0·v_max ≤ −0.5; w0 = −5 is exactly on it (feasible,
    margin 0), w0 = −4.999 just misses it."""
    zero = np.zeros((2, 2))
    on = c_feasible([-5.0, 0.0], zero, -0.5, V_MAX, C)
    assert on.feasible and on.partition == "+" and on.margin_n == 0.0
    off = c_feasible([-4.999, 0.0], zero, -0.5, V_MAX, C)
    assert not off.feasible and off.margin_n == pytest.approx(-1e-4)
    # f = 0 is produced by u = 0 in either partition, whatever the model.
    assert c_feasible([3.0, 7.0], np.diag([50.0, 50.0]), 0.0, V_MAX, C).feasible


def test_ellipsoid_matrix_and_quantile():
    assert chi2_quantile(0.99) == pytest.approx(-2.0 * np.log(0.01))  # χ²₂ is exponential
    S = np.array([[4.0, 1.0], [1.0, 2.0]])
    P = confidence_ellipsoid_matrix(S, 0.99)
    np.testing.assert_allclose(P @ P.T, chi2_quantile(0.99) * S, rtol=1e-12)
    np.testing.assert_allclose(P, P.T)


@pytest.mark.parametrize(
    "kwargs", [{"confidence": 1.0}, {"confidence": 0.0}, {"v_max": 0.0}, {"v_max": -1.0}, {"solver": "simplex"}]
)
def test_bad_arguments_raise(kwargs):
    args = {"mean": [0.0, 0.0], "cov": np.eye(2), "target_force": 0.5, "v_max": V_MAX} | kwargs
    with pytest.raises(ValueError):
        c_feasible(**args)
