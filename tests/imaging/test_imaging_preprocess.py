"""Unit tests of the pre-processing: smoothing, resampling, contact detection, grid.

Source for the smoothing definition: the paper (§III) filters with Matlab's
``smooth(x, 100)``, a centred moving average whose span is made odd and which shrinks
symmetrically at the ends (MathWorks documentation of ``smooth``, method 'moving').
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.estimation.onset import detect_contact, moving_average
from palpate.imaging.preprocess import common_grid, resample, smooth
from palpate.notices import NoticeKind


def matlab_smooth(x, span):
    """Direct transcription of Matlab smooth(x, span, 'moving')."""
    if span % 2 == 0:
        span -= 1
    h = (span - 1) // 2
    n = len(x)
    out = np.empty(n)
    for i in range(n):
        k = min(h, i, n - 1 - i)
        out[i] = np.mean(x[i - k:i + k + 1])
    return out


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=60), st.integers(1, 30))
def test_moving_average_is_matlab_smooth(xs, span):
    x = np.array(xs)
    np.testing.assert_allclose(moving_average(x, span), matlab_smooth(x, span),
                               rtol=1e-9, atol=1e-9)


def test_moving_average_even_window_and_linear_signal():
    x = np.arange(50.0)
    # symmetric windows keep a straight line exactly, ends included
    np.testing.assert_allclose(moving_average(x, 100), x, atol=1e-12)
    np.testing.assert_allclose(moving_average(x, 10), moving_average(x, 9))


def test_moving_average_skips_nan_and_columns():
    x = np.array([1.0, 2.0, np.nan, 4.0, 5.0])
    m = moving_average(x, 3)
    assert m[2] == pytest.approx(3.0)       # (2 + 4) / 2: the NaN is left out
    assert m[1] == pytest.approx(1.5)       # (1 + 2) / 2
    allnan = moving_average(np.full(4, np.nan), 3)
    assert np.isnan(allnan).all()
    X = np.stack([x, 2 * x], axis=1)
    np.testing.assert_allclose(moving_average(X, 3)[:, 1], 2 * m)


def test_savgol_keeps_a_parabola_and_none_is_identity():
    t = np.linspace(0, 1, 101)
    x = 3 * t**2 - t + 1
    np.testing.assert_allclose(smooth(x, 21, "savgol", 2), x, atol=1e-10)
    np.testing.assert_array_equal(smooth(x, 21, "none"), x)


def test_resample_linear_exact_no_extrapolation_and_gaps():
    y = np.linspace(0.0, 0.1, 201)
    v = 2.0 * y + 1.0
    g = np.linspace(-0.01, 0.11, 50)
    r = resample(y, v, g)
    inside = (g >= 0) & (g <= 0.1)
    np.testing.assert_allclose(r[inside], 2 * g[inside] + 1, rtol=1e-12)
    assert np.isnan(r[~inside]).all()
    # unsorted input and a long gap of missing values
    perm = np.random.default_rng(0).permutation(len(y))
    w = v.copy()
    w[80:120] = np.nan
    r2 = resample(y[perm], w[perm], g, max_gap=2e-3)
    gap = (g > 0.0395 + 2e-3) & (g < 0.06 - 2e-3)  # farther than max_gap from data
    assert np.isnan(r2[gap]).all()
    ok = inside & ~gap & np.isfinite(r2)
    np.testing.assert_allclose(r2[ok], 2 * g[ok] + 1, rtol=1e-12)


def _run(t_on=2.0, tau=0.2, n=700, rate=50.0, noise=0.0, with_pressure=True, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    on = t >= t_on
    f = np.where(on, -0.5 * np.clip((t - t_on) / 0.2, 0, 1), 0.0)
    F = np.stack([0 * t, 0.3 * f, f], 1) + noise * rng.standard_normal((n, 3))
    p0, p1 = np.array([25e3, 42e3, 50e3]), np.array([10e3, 50e3, 70e3])
    P = np.where(on[:, None], p1 + (p0 - p1) * np.exp(-np.maximum(t - t_on, 0) / tau)[:, None], p0)
    P = P + 100 * noise / 0.005 * rng.standard_normal((n, 3)) if noise else P
    return t, F, (P if with_pressure else None)


@pytest.mark.parametrize("noise", [0.0, 0.005])
def test_detect_contact_onset_and_transient(noise):
    t, F, P = _run(noise=noise)
    w = detect_contact(t, F, P)
    assert w.method in ("pressure", "force")  # both jump at the onset
    assert abs(t[w.onset] - 2.0) <= 0.1
    # the transient ends once the pressure stopped changing (tau = 0.2 s: ~1 s)
    assert 2.5 <= t[w.start] <= 3.5
    # after the kept start the pressure is within the settle tolerance of its final value
    assert np.abs(P[w.start:] - P[-1]).max() < 500 + 6 * 100 * noise / 0.005
    assert w.stop == len(t)


def test_detect_contact_rigid_probe_uses_force():
    t, F, _ = _run(with_pressure=False, noise=0.002)
    w = detect_contact(t, F, None)
    assert w.method == "force" and abs(t[w.onset] - 2.0) <= 0.1


def test_no_contact_keeps_the_whole_run():
    t = np.arange(500) / 50.0
    rng = np.random.default_rng(1)
    w = detect_contact(t, 0.003 * rng.standard_normal((500, 3)),
                       25e3 + 100 * rng.standard_normal((500, 3)))
    assert w.onset is None and (w.start, w.stop) == (0, 500) and "no contact" in w.note


def test_contact_lost_before_the_end_is_trimmed():
    t, F, P = _run()
    F[500:] = 0.0
    w = detect_contact(t, F, P)
    assert 495 <= w.stop <= 505


def test_common_grid_intersection_union_and_exclusion():
    g = common_grid([(0.02, 0.10), (0.025, 0.11), (0.021, 0.09)], 1e-3)
    assert g.grid[0] == pytest.approx(0.025) and g.grid[-1] == pytest.approx(0.09)
    assert not g.excluded
    g = common_grid([(0.02, 0.10), (0.025, 0.11), (0.5, 0.6)], 1e-3, names=["a", "b", "c"])
    assert g.excluded == (2,) and "c:" in str(g.notes[0]) and "overlap" in str(g.notes[0])
    assert g.notes[0].kind is NoticeKind.RUN_SKIPPED and g.notes[0].run == "c"
    g = common_grid([(0.02, 0.10), (0.025, 0.11)], 1e-3, mode="union")
    assert g.grid[0] == pytest.approx(0.02) and g.grid[-1] == pytest.approx(0.11)
    g = common_grid([(0.0, 0.01), (0.02, 0.03)], 1e-3, min_overlap=0.005)
    assert "union" in " ".join(g.notes.texts())   # intersection empty: falls back, says so


def test_resample_with_no_samples_gives_nan_of_the_right_shape():
    # A run whose contact window is empty reached reshape(0, -1) and raised; it must give NaN.
    from palpate.imaging.preprocess import resample

    grid = np.linspace(0.0, 0.01, 5)
    assert np.isnan(resample(np.empty(0), np.empty(0), grid)).all()
    out = resample(np.empty(0), np.empty((0, 3)), grid)
    assert out.shape == (5, 3) and np.isnan(out).all()


# --- spatial_mean: a sweep's smoothing along y_t (docs/control.md §7)

def test_spatial_mean_weights_every_position_alike_whatever_the_sample_density():
    from palpate.imaging.preprocess import spatial_mean

    grid = np.arange(0.0, 0.020001, 0.25e-3)
    # a tip that sticks: 20x more samples in the first half than in the second
    y = np.concatenate([np.linspace(0.0, 0.010, 4000, endpoint=False), np.linspace(0.010, 0.020, 200)])
    v = 1.0 + 100.0 * y  # linear in y: a y-uniform running mean gives it back (interior)
    out = spatial_mean(y, v, grid, 3.5e-3)
    inner = (grid > 2e-3) & (grid < 18e-3)
    np.testing.assert_allclose(out[inner], 1.0 + 100.0 * grid[inner], atol=2e-3)
    # a sample-weighted window would lean to the dense side near y = 10 mm: not here
    k = np.argmin(np.abs(grid - 0.010))
    np.testing.assert_allclose(out[k], 2.0, atol=2e-3)


def test_spatial_mean_skips_nan_and_leaves_gaps_and_the_outside_nan():
    from palpate.imaging.preprocess import spatial_mean

    grid = np.arange(0.0, 0.010001, 0.25e-3)
    y = np.concatenate([np.linspace(0.002, 0.004, 300), np.linspace(0.0075, 0.009, 300)])
    v = np.stack([np.full(600, 3.0), np.where(np.arange(600) % 7 == 0, np.nan, 5.0)], 1)
    out = spatial_mean(y, v, grid, 1e-3, max_gap=1e-3)
    have = np.isfinite(out[:, 0])
    np.testing.assert_allclose(out[have, 0], 3.0)
    fin1 = np.isfinite(out[:, 1])
    np.testing.assert_allclose(out[fin1, 1], 5.0)  # its NaN samples left out, not averaged in
    assert fin1.sum() >= have.sum() - 1
    assert not have[grid < 0.002 - 1e-9].any() and not have[grid > 0.009 + 1e-9].any()
    gap = (grid > 0.0052) & (grid < 0.0063)  # farther than 1 mm from any sample
    assert not have[gap].any() and have[(grid > 0.0025) & (grid < 0.0035)].all()
