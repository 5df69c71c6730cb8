"""The matched filter over a residual map (imaging/matched_filter.py): unit variance
under its noise model, a false-alarm rate on pure correlated-noise maps equal to the
budget it was calibrated for, and a disc rise found where it is."""

from __future__ import annotations

import numpy as np
import pytest

from palpate.imaging.matched_filter import (
    _V,
    correlated_noise,
    matched_detect,
    noise_threshold,
    residual_map,
    statistic_map,
    threshold_from_nulls,
)

DY = 0.25e-3
W = 3.5e-3
Y = np.arange(0.070, 0.110, DY)
X = np.array([-0.004, 0.0, 0.004])
RADII = {"M6": 0.01105 / 2, "M10": 0.01777 / 2}


def test_variance_of_a_correlated_sum():
    # V(n) by brute force over the triangular correlation of a moving average
    n = 30
    w = int(round(W / DY))
    rho = lambda k: max(0.0, 1 - abs(k) / w)  # noqa: E731
    brute = sum(rho(i - j) for i in range(n) for j in range(n))
    assert _V(n, DY, W)[n] == pytest.approx(brute, rel=1e-12)


def test_statistic_is_unit_normal_under_the_noise_model():
    rng = np.random.default_rng(3)
    mask = np.ones((len(X), len(Y)), bool)
    vals = []
    for _ in range(300):
        z = correlated_noise(mask, DY, W, rng)
        T, _, x0, y0, _ = statistic_map(z, X, Y, RADII, W)
        vals.append(T[1, len(x0) // 2, len(y0) // 2])
    assert np.mean(vals) == pytest.approx(0.0, abs=0.15)
    assert np.std(vals) == pytest.approx(1.0, abs=0.1)


def test_false_alarm_rate_on_correlated_noise_meets_the_budget():
    """Threshold from 1000 noise maps, false alarms counted on 500 others: within ±2
    points of the 5 % budget."""
    mask = np.ones((len(X), len(Y)), bool)
    mask[0, :20] = False  # a ragged map, as a tip-following one is
    win = int(round(0.04 / DY))
    thr = noise_threshold(mask, X, Y, RADII, W, 0.05, draws=1000, seed=11, window=win)
    rng = np.random.default_rng(12)
    hits = 0
    for _ in range(500):
        Z, _ = residual_map(correlated_noise(mask, DY, W, rng), np.ones(mask.shape), win)
        hits += matched_detect(Z, X, Y, RADII, W, thr, "test", 0.05).detected
    assert abs(hits / 500 - 0.05) <= 0.02, (hits, thr)


def test_a_disc_rise_is_found_where_it_is_and_every_maximum_is_tried():
    rng = np.random.default_rng(5)
    mask = np.ones((len(X), len(Y)), bool)
    z = correlated_noise(mask, DY, W, rng)
    xx, yy = np.meshgrid(X, Y, indexing="ij")
    z += 4.0 * (np.hypot(xx - 0.0, yy - 0.092) <= 0.006)
    z[2, -8:] = 40.0  # a spike at the end of the scan: passed over, not the phantom
    Z, _ = residual_map(z, np.ones_like(z))
    res = matched_detect(Z, X, Y, RADII, W, 5.0, "test", 0.05)
    assert res.detected
    assert not res.candidates[0].valid and "end of the scanned" in res.candidates[0].why
    assert abs(res.best.centre[1] - 0.092) < 1.5e-3 and abs(res.best.centre[0]) <= 2e-3


def test_threshold_from_nulls_keeps_the_rate_at_or_below_the_budget():
    t = np.arange(100.0)
    thr = threshold_from_nulls(t, 0.05)
    assert np.mean(t >= thr) <= 0.05 + 0.01
    with pytest.raises(ValueError, match="false_alarm_rate"):
        threshold_from_nulls(t, 1.5)
    with pytest.raises(ValueError, match="no null"):
        threshold_from_nulls([], 0.05)
