"""The excess-push channel (imaging/push_excess.py) on synthetic passes with a known
answer, and its place among the matched filter's candidates (detect_coef.with_push).

A nut at (x0, y0) pushes only the deep scenario's tip (III) sideways; a hump pushes
both scenarios' tips the same way, the deep one ``κ`` times as far. So ``δ_III − κ δ_II``
is the nut's push alone: κ fitted on the hump's cells is exactly the synthetic ratio,
and a hump without a nut leaves no excess (up to the repeats' noise).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.imaging.detect_coef import PUSH, with_push
from palpate.imaging.matched_filter import Candidate, MatchedResult
from palpate.imaging.push_excess import push_excess

LINES = (-0.004, 0.0, 0.004)
GRID = np.arange(0.070, 0.130, 0.25e-3)
W = 0.004  # y half-width of a push [m]


def _push(lx, y, x0, y0, gain):
    """Sideways push [m] of a pass at ``lx``: linear in (lx − x0), Gaussian in y."""
    return gain * (lx - x0) * np.exp(-((y - y0) / W) ** 2)


def _profiles(nut=None, hump=None, kappa=3.0, noise=0.0, seed=0):
    """nut, hump: (x0, y0, gain) or None. The hump pushes II by ``gain`` and III by
    ``kappa × gain``; the nut pushes III only."""
    rng = np.random.default_rng(seed)
    out = []
    for k, lx in enumerate(LINES):
        for sc, d0 in (("II", 0.8e-3), ("III", 1.3e-3)):
            for rep in (1, 2):
                x = np.full(GRID.size, lx) + noise * rng.standard_normal(GRID.size)
                if hump is not None:
                    x = x + (kappa if sc == "III" else 1.0) * _push(lx, GRID, *hump)
                if nut is not None and sc == "III":
                    x = x + _push(lx, GRID, *nut)
                run = SimpleNamespace(probe="continuum", scenario=sc, repeat=rep)
                out.append(SimpleNamespace(used=True, run=run, pass_index=k,
                                           channels={"x": x, "d": np.full(GRID.size, d0)}))
    return out


def test_a_nut_alone_gives_its_push_and_its_place():
    x0, y0, g = 0.0013, 0.100, 0.5
    px = push_excess(_profiles(nut=(x0, y0, g)), GRID)
    assert px is not None and (px.deep, px.shallow) == ("III", "II")
    # the largest push is on the line farthest from x0 (-4 mm): g·|−4 − 1.3| mm times the
    # 5-cell (1.25 mm) moving average of the Gaussian at its peak
    k = np.arange(-2, 3) * 0.25e-3
    want = g * abs(LINES[0] - x0) * float(np.mean(np.exp(-(k / W) ** 2)))
    # (to 1e-5: the grid is not exactly on y0, and the median takes the far tails in)
    assert math.isclose(px.U, want, rel_tol=1e-5), (px.U, want)
    assert math.isclose(px.centre[0], x0, abs_tol=1e-9)   # the sign change, interpolated
    assert abs(px.centre[1] - y0) < 0.25e-3


def test_a_hump_is_explained_by_the_shallow_push():
    hump = (-0.0005, 0.105, 0.4)
    px = push_excess(_profiles(hump=hump, kappa=3.0), GRID)
    assert math.isclose(px.kappa, 3.0, rel_tol=1e-9)
    assert px.U < 1e-12
    # the same hump with a nut beside it: the nut's push is recovered whole
    nut = (0.0013, 0.092, 0.5)
    both = push_excess(_profiles(nut=nut, hump=hump, kappa=3.0), GRID)
    alone = push_excess(_profiles(nut=nut), GRID)
    assert math.isclose(both.U, alone.U, rel_tol=0.02), (both.U, alone.U)
    assert abs(both.centre[1] - nut[1]) < 1e-3


def test_kappa_is_clipped_and_defaults_without_a_hump():
    assert push_excess(_profiles(), GRID).kappa == 1.0       # nothing pushed the shallow tip
    px = push_excess(_profiles(hump=(0.0, 0.1, 0.4), kappa=9.0), GRID)
    assert px.kappa == 6.0                                   # the range's upper end


def test_one_scenario_gives_no_channel():
    prof = [p for p in _profiles(nut=(0.0, 0.1, 0.5)) if p.run.scenario == "III"]
    assert push_excess(prof, GRID) is None


@settings(max_examples=25, deadline=None)
@given(gain=st.floats(0.1, 1.0), x0=st.floats(-0.0035, 0.0035), y0=st.floats(0.085, 0.115),
       kappa=st.floats(1.5, 5.0))
def test_the_excess_is_linear_in_the_nut_push_and_blind_to_the_hump(gain, x0, y0, kappa):
    hump = (x0 - 0.001, y0 + 0.009, 0.3)
    one = push_excess(_profiles(nut=(x0, y0, gain), hump=hump, kappa=kappa), GRID)
    two = push_excess(_profiles(nut=(x0, y0, 2 * gain), hump=hump, kappa=kappa), GRID)
    # κ is fitted over cells the nut pushes too, so linearity holds to the fit's bias
    assert math.isclose(two.U, 2 * one.U, rel_tol=0.05), (one.U, two.U)


def test_the_push_joins_the_candidates_by_its_scaled_statistic():
    c = Candidate((0.0, 0.1), 4.0, 0.0055, "M6", (1e-3, 1e-3), 0.8, True)
    res = MatchedResult(False, c, (c,), 4.85, "test", 0.05, 4.0)
    px = push_excess(_profiles(nut=(0.0013, 0.100, 0.5)), GRID)  # U = 2.65 mm
    out = with_push(res, px, 5e-4, 0.0055)                        # T = 5.3
    assert out.best.size == PUSH and out.detected and out.t_max == out.best.T
    assert math.isclose(out.best.T, px.U / 5e-4)
    assert [k.T for k in out.candidates] == sorted((k.T for k in out.candidates), reverse=True)
    weak = with_push(res, px, 5e-3, 0.0055)                       # T = 0.53: the C disc stays
    assert weak.best is c and not weak.detected and len(weak.candidates) == 2


def test_repeat_noise_leaves_a_small_excess_on_a_flat_phantom():
    px = push_excess(_profiles(noise=2e-5, seed=3), GRID)
    # 20 µm of independent noise per sample, two repeats, a 5-cell mean: σ ≈ 7 µm; the
    # largest of ~700 cells stays under 5σ
    assert px.U < 5 * 2e-5 / math.sqrt(2 * 5) * math.sqrt(1 + 1.0 ** 2)


def test_sweeps_turn_the_channel_off_unless_asked():
    from palpate.imaging import ImagingSettings
    from palpate.imaging.settings import for_sweeps

    names = ["sweep-0.1N", "sweep-0.3N"]
    assert ImagingSettings().coef.push_scale == 7e-4
    # a sweep's controller holds the contact point on its lane: no free push to read
    assert for_sweeps(ImagingSettings(), names).coef.push_scale is None
    asked = ImagingSettings(coef={"push_scale": 1e-3})
    assert for_sweeps(asked, names).coef.push_scale == 1e-3
    assert for_sweeps(asked, names).coef.scenarios == tuple(names)
