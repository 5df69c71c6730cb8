"""The nodule's footprint disc (docs/control.md §10): its Jacobian against central
differences, the fit recovering a known disc, the Gauss–Newton centre σ against the
spread of refits under noise, and where one more press helps most."""

from __future__ import annotations

import math

import numpy as np

from palpate.control.footprint import _jac, centre_gain, fit_footprint, footprint_model

TH = np.array([5.8, 0.5, 0.0012, -0.0021, 0.006, 0.001])  # b, A, c_x, c_y, R, w


def _ring_points(c, radii=(0.0, 0.0045, 0.0075, 0.0105), n=8):
    pts = [c]
    for r in radii[1:]:
        for a in np.linspace(0, 2 * np.pi, n, endpoint=False):
            pts.append((c[0] + r * np.cos(a), c[1] + r * np.sin(a)))
    return np.array(pts)


def test_jacobian_matches_central_differences():
    X = np.random.default_rng(0).uniform(-0.01, 0.01, (12, 2))
    J = _jac(TH, X)
    h = np.array([1e-6, 1e-6, 1e-8, 1e-8, 1e-8, 1e-8])
    for i in range(6):
        e = np.zeros(6)
        e[i] = h[i]
        fd = (footprint_model(TH + e, X) - footprint_model(TH - e, X)) / (2 * h[i])
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_fit_recovers_a_noiseless_disc():
    X = _ring_points((0.0, 0.0))
    y = footprint_model(TH, X)
    fit = fit_footprint(X, y, (0.0, 0.0), 5.6, 0.05)
    np.testing.assert_allclose(fit.theta, TH, rtol=1e-4, atol=1e-7)
    assert fit.rms < 1e-6
    assert fit.centre_sigma < 1e-3


def test_centre_sigma_matches_the_spread_of_refits():
    X = _ring_points((0.0, 0.0))
    rng = np.random.default_rng(3)
    sig = 0.05
    cs, preds = [], []
    for _ in range(150):
        y = footprint_model(TH, X) + rng.normal(0, sig, len(X))
        fit = fit_footprint(X, y, (0.0, 0.0), 5.6, sig)
        cs.append(fit.centre)
        preds.append(fit.centre_sigma)
    spread = math.sqrt(np.linalg.eigvalsh(np.cov(np.array(cs).T)).max())
    # the Gauss-Newton σ (with s² >= σ_n²) is that of the refits within 30 %
    assert 0.7 * spread < np.median(preds) < 1.3 * spread


def test_too_few_presses_give_no_fit():
    X = _ring_points((0.0, 0.0))[:7]
    assert fit_footprint(X, footprint_model(TH, X), (0.0, 0.0), 5.6, 0.05) is None


def test_a_press_on_the_edge_helps_more_than_far_away_or_in_the_middle():
    # the block is known (a ring far outside), the edge is not (nothing pressed near it);
    # with no press far outside, pinning the baseline would help the centre too
    X = _ring_points(TH[2:4], radii=(0.0, 0.003, 0.013), n=4)
    fit = fit_footprint(X, footprint_model(TH, X) + 0.01 * np.sin(np.arange(len(X))), TH[2:4], 5.6, 0.05)
    cx, cy, R = TH[2], TH[3], TH[4]
    g = centre_gain(fit, np.array([[cx + R, cy + 0.0005], [cx + 0.0004, cy], [cx + 0.03, cy]]), 0.05)
    assert g[0] > 10 * g[1] and g[0] > 10 * g[2]
