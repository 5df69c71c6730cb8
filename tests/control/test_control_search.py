"""The active search's decisions on synthetic stiffness fields (docs/control.md §10): the
acquisition on a flat prior, detection, localisation and the stop rules, and the press's
k* from a press's estimates (a hump cannot fake it)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from palpate.control.gp import fit_gp
from palpate.control.press import PressResult, press_stiffness
from palpate.control.search import Searcher, SearchSettings, assess, next_point

S = SearchSettings()


def _res(i, xy, k, t=0.0):
    return PressResult(i, xy, xy, k, 300, 0.094, t)


def test_acquisition_on_a_flat_prior_picks_the_max_variance_point():
    # data at the block's prior mean everywhere: the posterior mean stays flat, so UCB is
    # the variance: the grid point farthest from three corners pressed is the fourth corner
    s = SearchSettings(x_range=(-0.003, 0.003), y_range=(-0.003, 0.003))  # about ℓ across
    k0 = math.exp(s.prior.baseline_mean)
    (x0, x1), (y0, y1) = s.x_range, s.y_range
    res = [_res(0, (x0, y0), k0), _res(1, (x1, y0), k0), _res(2, (x0, y1), k0)]
    st = assess(res, s)
    assert not st.detected
    _, _, pts = s.grid()
    mu, sd = st.posterior.predict(pts)
    np.testing.assert_allclose(mu, s.prior.baseline_mean, atol=1e-12)
    p = next_point(st, s, here=(x0, y1))
    np.testing.assert_allclose(p, pts[int(np.argmax(sd))])
    np.testing.assert_allclose(p, (x1, y1), atol=1e-9)


def test_no_data_ties_go_to_the_nearest_point():
    st = assess([], S)
    np.testing.assert_allclose(next_point(st, S, here=(0.0021, -0.0032)), (0.002, -0.003), atol=1e-9)


def _field(c, r=0.005, amp=0.6, k0=340.0):
    def k(xy):
        return k0 * (1.0 + amp / (1.0 + math.exp((math.hypot(xy[0] - c[0], xy[1] - c[1]) - r) / 0.001)))
    return k


def _search(field, s=S, noise=0.03, seed=0):
    """Run the searcher on a field; each press costs 1.1 s plus the move at 10 mm/s."""
    rng = np.random.default_rng(seed)
    se = Searcher(s)
    res, t, p, here = [], 0.0, s.first, s.first
    for _ in range(200):
        t += 1.1 + math.hypot(p[0] - here[0], p[1] - here[1]) / 0.01
        res.append(_res(len(res), p, field(p) * math.exp(rng.normal(0.0, noise)), t))
        here, p = p, se(res, t)
        if p is None:
            break
    return se, t


def test_a_stiff_disc_is_detected_and_localised():
    c = (0.0015, -0.003)
    se, t = _search(_field(c), seed=1)
    st = se.states[-1]
    assert se.stop_reason == "localised" and st.detected
    assert st.centre_sigma <= S.centre_sigma
    assert math.hypot(st.centre[0] - c[0], st.centre[1] - c[1]) < 0.002
    assert t < S.budget + 3.0


def test_a_flat_block_ends_by_the_budget_with_no_nodule():
    se, t = _search(lambda xy: 340.0, seed=2)
    assert se.stop_reason == "budget"
    assert not se.states[-1].detected
    assert S.budget <= t < S.budget + 3.0


def test_detection_needs_the_contrast_with_confidence():
    pts = [(x, y) for x in (-0.005, 0.0, 0.005) for y in (-0.008, 0.0, 0.008)]
    flat = [_res(i, p, 340.0) for i, p in enumerate(pts)]
    assert not assess(flat, S).detected
    # one spot 10 % stiffer, pressed three times: below the 20 % threshold
    weak = flat + [_res(9 + i, (0.0, 0.0), 374.0) for i in range(3)]
    assert not assess(weak, S).detected
    strong = flat + [_res(9 + i, (0.0, 0.0), 540.0) for i in range(3)]
    assert assess(strong, S).detected


def test_failed_presses_are_left_out_not_used():
    bad = PressResult(0, (0.0, 0.0), (math.nan, math.nan), math.nan, 0, math.nan, 1.0, found=False)
    st = assess([bad, _res(1, (0.002, 0.0), 340.0)], S)
    assert st.n == 1


def test_press_stiffness_is_the_slope_and_a_hump_cancels():
    k, h = 420.0, 0.094
    F = np.linspace(0.05, 0.3, 300)
    for hump in (0.0, 0.0004):
        z = h - hump + F / k
        c = np.column_stack([np.full_like(F, 0.001), np.full_like(F, -0.002), z])
        kk, xy, n = press_stiffness(F, c, 0.1, 0.3)
        assert kk == pytest.approx(k, rel=1e-9)
        np.testing.assert_allclose(xy, (0.001, -0.002))
        assert n == int(np.sum((F >= 0.1) & (F <= 0.3)))


def test_press_stiffness_with_too_few_samples_is_nan():
    F = np.array([0.1, 0.2, 0.3])
    k, xy, n = press_stiffness(F, np.zeros((3, 3)) + [0, 0, 0.094], 0.1, 0.3)
    assert math.isnan(k) and n == 3


def test_gp_of_the_search_reads_ln_k():
    # the searcher's model is of ln k*: a press of k = e^6 at the prior mean changes nothing
    post = fit_gp(np.array([[0.0, 0.0]]), np.array([6.0]), S.prior)
    np.testing.assert_allclose(post.predict(np.array([[0.0, 0.0]]))[0], 6.0)
    st = assess([_res(0, (0.0, 0.0), math.exp(6.0))], S)
    np.testing.assert_allclose(st.baseline_k, math.exp(6.0), rtol=1e-12)
