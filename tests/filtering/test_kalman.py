"""The random-walk Kalman filter and RTS smoother against theory on synthetic signals.

Theory (scalar random walk, per-step process variance q, measurement variance r): the
steady-state gain solves the Riccati equation K² r = q (1 - K), the filtered variance is
P = K r (e.g. Simon, *Optimal State Estimation*, 2006, §5.5 / Anderson & Moore 1979
§4.4); the smoother's error is never larger than the filter's (Rauch, Tung & Striebel 1965).
"""

import numpy as np
import pytest

from palpate.filtering import kalman_filter, process_noise_for_lag, rts_smoother, smooth, steady_state_gain


def _random_walk(n, q, r, d=1, seed=0):
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.normal(0.0, np.sqrt(q), (n, d)), axis=0)
    z = x + rng.normal(0.0, np.sqrt(r), (n, d))
    return np.arange(n, dtype=float), x, z


@pytest.mark.parametrize(("q", "r"), [(0.01, 1.0), (0.1, 0.5)])
def test_filter_reaches_the_riccati_variance_and_its_error_matches(q, r):
    # 8 independent channels at once: 8x the statistics for the same loop
    t, x, z = _random_walk(6000, q, r, d=8)
    filt, _, _ = kalman_filter(t, z, r * np.eye(8), q)
    K = steady_state_gain(q, r)
    assert K * K * r == pytest.approx(q * (1 - K), rel=1e-12)
    np.testing.assert_allclose(np.diag(filt.P[-1]), K * r, rtol=1e-9)
    err = filt.x[500:] - x[500:]
    assert np.mean(err**2) == pytest.approx(K * r, rel=0.1)
    raw = np.mean((z[500:] - x[500:]) ** 2)
    assert np.mean(err**2) < raw  # smaller than the raw noise r


def test_rts_error_is_below_the_filter_error_and_matches_its_covariance():
    q, r = 0.01, 1.0
    t, x, z = _random_walk(6000, q, r, d=8, seed=1)
    filt, xp, Pp = kalman_filter(t, z, r * np.eye(8), q)
    sm = rts_smoother(filt, xp, Pp)
    ef = np.mean((filt.x[500:-500] - x[500:-500]) ** 2)
    es = np.mean((sm.x[500:-500] - x[500:-500]) ** 2)
    assert es < ef
    assert es == pytest.approx(np.mean(np.einsum("nii->ni", sm.P[500:-500])), rel=0.1)
    assert np.all(np.einsum("nii->ni", sm.P) <= np.einsum("nii->ni", filt.P) + 1e-15)


def test_lag_behind_a_ramp_is_the_requested_one():
    """Noise-free ramp of slope 1 per sample: the steady-state filter is lag samples behind."""
    lag, r = 12.0, 0.04
    q = process_noise_for_lag(lag, r)
    n = 3000
    t = np.arange(n, dtype=float)
    z = t[:, None].copy()
    filt, _, _ = kalman_filter(t, z, np.full((n, 1, 1), r), q)
    assert z[-1, 0] - filt.x[-1, 0] == pytest.approx(lag, rel=1e-6)


def test_multivariate_with_full_covariance_is_consistent():
    """Correlated measurement noise: the normalised error squared averages the dimension."""
    rng = np.random.default_rng(2)
    n, d = 4000, 3
    A = rng.normal(size=(d, d))
    R = A @ A.T * 0.1 + 0.05 * np.eye(d)
    q = np.array([1e-3, 5e-3, 2e-3])
    x = np.cumsum(rng.normal(size=(n, d)) * np.sqrt(q), axis=0)
    z = x + rng.multivariate_normal(np.zeros(d), R, n)
    t = np.arange(n) * 0.02
    res = smooth("kalman", t, z, R, q / 0.02)
    e = res.x[200:] - x[200:]
    nees = np.einsum("ni,nij,nj->n", e, np.linalg.inv(res.P[200:]), e)
    assert np.mean(nees) == pytest.approx(d, rel=0.1)


def test_missing_samples_are_predicted_not_updated():
    t, x, z = _random_walk(200, 0.01, 1.0, seed=3)
    z[50:60] = np.nan
    z[:5] = np.nan
    filt, _, _ = kalman_filter(t, z, np.full((200, 1, 1), 1.0), 0.01)
    assert np.isnan(filt.x[:5]).all() and np.isfinite(filt.x[5:]).all()
    np.testing.assert_array_equal(filt.x[50:60, 0], filt.x[49, 0])  # held during the gap
    assert np.all(np.diff(filt.P[50:60, 0, 0]) > 0)  # and less certain
    sm = smooth("rts", t, z, np.full((200, 1, 1), 1.0), 0.01)
    assert np.isfinite(sm.x[5:]).all()


def test_bad_arguments_are_clear():
    with pytest.raises(ValueError, match="strictly"):
        kalman_filter([0.0, 0.0], np.zeros((2, 1)), np.ones((1, 1)), 1.0)
    with pytest.raises(ValueError, match="method"):
        smooth("median", [0.0, 1.0], np.zeros((2, 1)), np.ones((1, 1)), 1.0)
    with pytest.raises(ValueError, match="lag"):
        process_noise_for_lag(0.0, 1.0)
