"""Recursive sliding-window BLR against the batch posterior, paper eq. (blr-weight-posterior)."""

from __future__ import annotations

import numpy as np
import pytest

from handover_sim.policy.active_sensing.contact_model import BayesianContactModel, features

PRIOR_MEAN = np.array([1.5, -2.0])
PRIOR_COV = np.array([[2500.0, 300.0], [300.0, 1600.0]])
BETA = 0.05


def batch_posterior(u: np.ndarray, f: np.ndarray, prior_mean=PRIOR_MEAN, prior_cov=PRIOR_COV, beta=BETA):
    """Paper eq. (blr-weight-posterior) over one dataset, straight from the formula."""
    phi = features(u)
    prior_precision = np.linalg.inv(prior_cov)
    precision = prior_precision + phi.T @ phi / beta
    cov = np.linalg.inv(precision)
    mean = cov @ (prior_precision @ prior_mean + phi.T @ f / beta)
    return mean, cov


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_features_are_relu_pair():
    np.testing.assert_array_equal(features([-0.2, 0.0, 0.3]), [[0.0, -0.2], [0.0, 0.0], [0.3, 0.0]])


def test_recursive_window_equals_batch_over_1e5_updates():
    """10⁵ adds (99 800 removals) with phases of very different scale, so plain running
    sums would leave a cancellation residue: checked at checkpoints within 1e-9 relative."""
    rng = np.random.default_rng(20240601)
    n, window = 100_000, 200
    scale = np.ones(n)
    scale[20_000:30_000] = 30.0  # large probes …
    scale[30_000:40_000] = 1e-3  # … then tiny ones: the window sums shrink by 10⁹
    scale[60_000:61_000] = 100.0
    u = rng.uniform(-0.1, 0.1, n) * scale
    u[rng.random(n) < 0.05] = 0.0  # zero input: occupies a slot, adds no information
    f = np.where(u > 0, -35.0 * u, -12.0 * u) + rng.normal(0.0, np.sqrt(BETA), n) + 0.3
    model = BayesianContactModel(window=window, noise_var=BETA, prior_mean=PRIOR_MEAN, prior_cov=PRIOR_COV)
    checkpoints = {150, 200, 201, 29_999, 30_350, 39_999, 40_123, 60_999, 61_150, 77_777, n}
    worst_mean = worst_cov = 0.0
    for i, (ui, fi) in enumerate(zip(u.tolist(), f.tolist()), start=1):
        model.add(ui, fi)
        if i in checkpoints:
            lo = max(0, i - window)
            mean, cov = batch_posterior(u[lo:i], f[lo:i])
            worst_mean = max(worst_mean, rel(model.mean, mean))
            worst_cov = max(worst_cov, rel(model.cov, cov))
            # Per entry too: the tiny-probe phase makes the diagonal differ by orders of magnitude.
            np.testing.assert_allclose(np.diag(model.cov), np.diag(cov), rtol=1e-9)
            np.testing.assert_allclose(model.precision, np.linalg.inv(cov), rtol=1e-9)
            assert len(model) == min(i, window)
            np.testing.assert_array_equal(model.data()[0], u[lo:i])
    assert worst_mean < 1e-9, worst_mean
    assert worst_cov < 1e-9, worst_cov


def test_empty_model_is_prior_and_reset_returns_to_it():
    model = BayesianContactModel(prior_mean=PRIOR_MEAN, prior_cov=PRIOR_COV, noise_var=BETA)
    np.testing.assert_allclose(model.mean, PRIOR_MEAN, rtol=1e-12)
    np.testing.assert_allclose(model.cov, PRIOR_COV, rtol=1e-12)
    model.add(-0.05, 1.0)
    assert not np.allclose(model.cov, PRIOR_COV)
    model.reset()
    assert len(model) == 0
    np.testing.assert_allclose(model.cov, PRIOR_COV, rtol=1e-12)


def test_predictive_distribution_matches_formula():
    rng = np.random.default_rng(3)
    model = BayesianContactModel(prior_mean=PRIOR_MEAN, prior_cov=PRIOR_COV, noise_var=BETA)
    for ui in rng.uniform(-0.1, 0.05, 120):
        model.add(ui, -20.0 * ui)
    u = np.array([-0.1, -0.01, 0.0, 0.02, 0.1])
    mean, var = model.predict(u)
    phi = features(u)
    np.testing.assert_allclose(mean, phi @ model.mean, rtol=1e-12)
    np.testing.assert_allclose(var, [p @ model.cov @ p for p in phi], rtol=1e-12)
    assert var[2] == 0.0  # φ(0) = 0: the line passes through the origin with certainty


def test_predicted_precision_is_exact_sliding_window():
    """Folding K future inputs into the window (dropping the oldest) equals really adding them."""
    rng = np.random.default_rng(4)
    for n_before in (30, 170, 200):  # no overflow, partial overflow, full window
        model = BayesianContactModel(window=200, prior_mean=PRIOR_MEAN, prior_cov=PRIOR_COV, noise_var=BETA)
        for ui in rng.uniform(-0.1, 0.1, n_before):
            model.add(ui, 0.0)
        future = rng.uniform(-0.1, 0.1, (3, 50))
        predicted = model.predicted_precision(future)
        for row, pred in zip(future, predicted):
            real = model.copy()
            for ui in row:
                real.add(ui, 1.0)
            np.testing.assert_allclose(pred, real.precision, rtol=1e-12)
        assert len(model) == n_before  # prediction does not touch the model


def test_copy_is_independent():
    model = BayesianContactModel()
    model.add(-0.05, 1.0)
    twin = model.copy()
    twin.add(0.05, -1.0)
    assert len(model) == 1 and len(twin) == 2
    assert model.cov[0, 0] == pytest.approx(2500.0)
    assert twin.cov[0, 0] == pytest.approx(1.0 / (1.0 / 2500.0 + 0.05**2 / 0.05))


@pytest.mark.parametrize(
    "kwargs",
    [{"window": 0}, {"window": 2.5}, {"noise_var": 0.0}, {"prior_cov": [[1.0, 2.0], [2.0, 1.0]]}, {"prior_mean": [0.0]}],
)
def test_bad_arguments_raise(kwargs):
    with pytest.raises(ValueError):
        BayesianContactModel(**kwargs)


def test_non_finite_sample_raises():
    with pytest.raises(ValueError):
        BayesianContactModel().add(float("nan"), 0.0)
