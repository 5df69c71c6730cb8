"""The GP over ln k* (docs/control.md §10): the Cholesky posterior against the textbook
formulas solved directly (Rasmussen & Williams 2006, eqs. 2.23-2.24 with a constant
added to the kernel, §2.7), interpolation, the prior far away."""

from __future__ import annotations

import numpy as np
import pytest

from palpate.control.gp import GPPrior, fit_gp, se_kernel

PRIOR = GPPrior(length_scale=0.004, signal_std=0.3, noise_std=0.05, baseline_mean=6.0, baseline_std=0.5)


def _data(n=7, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-0.008, 0.008, (n, 2))
    y = 6.0 + 0.4 * np.exp(-np.sum(X ** 2, axis=1) / (2 * 0.004 ** 2)) + rng.normal(0, 0.05, n)
    return X, y


def test_posterior_equals_the_direct_formulas():
    X, y = _data()
    Xs = np.array([[0.0, 0.0], [0.003, -0.002], [0.02, 0.02]])
    post = fit_gp(X, y, PRIOR)
    kf = lambda a, b: se_kernel(a, b, 0.004, 0.3) + 0.5 ** 2  # noqa: E731
    K = kf(X, X) + 0.05 ** 2 * np.eye(len(y))
    mean = 6.0 + kf(Xs, X) @ np.linalg.solve(K, y - 6.0)
    cov = kf(Xs, Xs) - kf(Xs, X) @ np.linalg.solve(K, kf(X, Xs))
    mu, sd = post.predict(Xs)
    np.testing.assert_allclose(mu, mean, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sd, np.sqrt(np.diag(cov)), rtol=1e-9)
    np.testing.assert_allclose(post.cov(Xs, Xs), cov, rtol=0, atol=1e-12)


def test_posterior_mean_interpolates_nearly_noiseless_data():
    X, y = _data(5, seed=3)
    post = fit_gp(X, y, GPPrior(noise_std=1e-4))
    mu, sd = post.predict(X)
    np.testing.assert_allclose(mu, y, atol=1e-5)
    assert np.all(sd < 2e-4)


def test_far_from_the_data_the_prior_returns():
    X, y = _data()
    mu, sd = fit_gp(X, y, PRIOR).predict(np.array([[1.0, 1.0]]))
    b, sb = fit_gp(X, y, PRIOR).baseline()
    # only the baseline is learnt: far away the mean is b's posterior mean, σ² = σ_f² + σ_b,post²
    np.testing.assert_allclose(mu, b, atol=1e-12)
    np.testing.assert_allclose(sd, np.sqrt(0.3 ** 2 + sb ** 2), rtol=1e-9)


def test_no_data_is_the_prior():
    post = fit_gp(np.zeros((0, 2)), np.zeros(0), PRIOR)
    mu, sd = post.predict(np.array([[0.0, 0.0], [0.01, 0.0]]))
    np.testing.assert_allclose(mu, 6.0)
    np.testing.assert_allclose(sd, np.hypot(0.3, 0.5))


@pytest.mark.parametrize("bad", [dict(length_scale=0.0), dict(noise_std=-1.0), dict(baseline_mean=np.nan)])
def test_bad_hyperparameters_are_refused(bad):
    with pytest.raises(ValueError, match="GPPrior"):
        GPPrior(**bad)


def test_nan_data_is_refused():
    with pytest.raises(ValueError, match="non-finite"):
        fit_gp(np.zeros((1, 2)), np.array([np.nan]), PRIOR)
