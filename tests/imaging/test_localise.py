"""Where the nut is placed (imaging/localise.py, detect_coef._refine): from the deep
scenario's sideways push, on synthetic passes with a known answer.

A nut at (x0, y0) pushes the pressing tip away from its centre line: passes left of it
(x < x0) to −x, passes right of it to +x, by an amount that peaks at y0 and falls off
with the pass's distance from x0. The push changes sign between the two passes that
straddle x0, and linear interpolation of the mean push between them gives x0 exactly
when the push is linear in x across the nut (here: it is, by construction).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from palpate.imaging.detect_coef import _refine
from palpate.imaging.localise import deflection_centre
from palpate.imaging.matched_filter import Candidate

LINES = (-0.004, 0.0, 0.004)
GRID = np.arange(0.070, 0.130, 0.25e-3)
X0, Y0 = 0.0013, 0.100   # the nut
W = 0.004                # y half-width of the push [m]


def _push(lx: float, y: np.ndarray, x0: float, y0: float, gain: float = 0.5) -> np.ndarray:
    """Sideways push [m] of a pass at ``lx``: linear in (lx − x0), Gaussian in y."""
    return gain * (lx - x0) * np.exp(-((y - y0) / W) ** 2)


def _profiles(features=((X0, Y0, 0.5),)):
    out = []
    for k, lx in enumerate(LINES):
        for sc, d0 in (("II", 0.8e-3), ("III", 1.3e-3)):
            for rep in (1, 2):
                x = np.full(GRID.size, lx)
                if sc == "III":  # only the deep scenario is pushed
                    for fx, fy, g in features:
                        x = x + _push(lx, GRID, fx, fy, g)
                run = SimpleNamespace(probe="continuum", scenario=sc, repeat=rep)
                out.append(SimpleNamespace(used=True, run=run, pass_index=k,
                                           channels={"x": x, "d": np.full(GRID.size, d0)}))
    return out


def _cand(x, y, radius=0.0055):
    return Candidate((x, y), 10.0, radius, "M6", (1e-3, 1e-3), 1.0, True)


def test_push_sign_change_gives_x_between_the_passes():
    d = deflection_centre(_profiles(), GRID, (0.0, Y0 + 0.002), window=0.0055)
    assert d is not None and d.scenario == "III"
    assert math.isclose(d.x, X0, abs_tol=1e-9)           # linear push: exact
    assert abs(d.y - Y0) < 0.25e-3                       # the |δ| centroid, one grid step
    # pushed to −x left of the nut and to +x right of it
    assert [math.copysign(1, p) for _, p in d.pushes] == [-1.0, -1.0, 1.0]


def test_push_x_takes_x_from_the_push_and_y_from_the_filter():
    c = _cand(-0.002, Y0 + 0.0015)                       # the C map's disc: x coarse
    centre, why, dfl = _refine(_profiles(), GRID, c, "push_x")
    assert math.isclose(centre[0], X0, abs_tol=1e-9)
    assert centre[1] == c.centre[1]
    assert "x_t by the sideways push" in why and dfl is not None
    centre, _, _ = _refine(_profiles(), GRID, c, "deflection")
    assert math.isclose(centre[0], X0, abs_tol=1e-9) and abs(centre[1] - Y0) < 0.25e-3
    # push: x_t from the push, y_t the mean of the filter's and the push's
    yd = centre[1]
    centre, why, _ = _refine(_profiles(), GRID, c, "push")
    assert math.isclose(centre[0], X0, abs_tol=1e-9)
    assert math.isclose(centre[1], 0.5 * (c.centre[1] + yd), abs_tol=1e-12)
    assert "the mean of the filter's and the push's" in why


def test_a_stronger_push_outside_the_disc_is_not_followed():
    # a hump-like push 12 mm along y, three times stronger, with its sign change at +3 mm
    prof = _profiles(((X0, Y0, 0.5), (0.003, Y0 + 0.012, 1.5)))
    c = _cand(0.0, Y0)
    centre, _, _ = _refine(prof, GRID, c, "push_x")
    assert abs(centre[0] - X0) < 0.3e-3, centre          # the nut's own push, not the other
    # an unbounded search window would have followed the stronger one
    far = deflection_centre(prof, GRID, c.centre, window=0.015)
    assert abs(far.y - (Y0 + 0.012)) < 1e-3


def test_a_push_that_points_outside_the_disc_leaves_the_filter_centre():
    # the only push changes sign 7 mm from the candidate, beyond its 5.5 mm radius
    prof = _profiles(((0.009, Y0, 0.5),))
    c = _cand(0.002, Y0)
    for how in ("push_x", "deflection", "push"):
        centre, why, _ = _refine(prof, GRID, c, how)
        assert centre == c.centre, how
        assert "outside the disc" in why or "no sign change" in why
