"""The optional strain-stiffening law (module.stiffening = beta; docs/file-formats.md).

E* and G* of docs/model.md §4 times 1 + beta (lam - 1)^2. The default (beta = 0) is the
§4 law exactly; with beta > 0 the stretch equation has its root where the real braided
module needs one: two pairs at 107 + 72 kPa, where the §4 law has none (the section
"balloons": its axial restoring force saturates near E·a_m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from palpate.config import load_robot
from palpate.rod import estimate, pack_params
from palpate.rod.stretch import solve_stretch, stretch_residual


def _robot(beta):
    r = load_robot("tmtdyn-authors")
    return r.model_copy(update={"module": r.module.model_copy(update={"stiffening": beta})})


def _sum_p(kpa_pairs):
    return 2.0 * sum(kpa_pairs) * 1e3  # both chambers of a pair carry its pressure


def _independent_residual(robot, lam, N3, S, beta):
    """(lam-1) E* a_m - N3 - a_p S written out from docs/model.md §3–§4 (braid, hyperelastic)."""
    m, c = robot.module, robot.chambers
    g = math.radians(c.braid_angle)
    ap = math.pi * c.radius**2 * (1 - lam**2 * math.cos(g) ** 2) / math.sin(g) ** 2
    am = math.pi * (m.outer_radius**2 - m.inner_radius**2) / lam - 6 * ap
    Es = m.youngs_modulus / lam * (1 + beta * (lam - 1) ** 2)
    return (lam - 1) * Es * am - N3 - ap * S


def test_default_law_has_no_root_at_the_recorded_pressures():
    P = pack_params(_robot(0.0))
    assert solve_stretch(P, 1, 0.0, _sum_p([107, 72]), 1.0) == -1.0


@pytest.mark.parametrize("beta", [1.0, 2.4, 5.0])
def test_stiffening_law_has_the_root(beta):
    robot = _robot(beta)
    P = pack_params(robot)
    S = _sum_p([107, 72])
    lam = solve_stretch(P, 1, 0.0, S, 1.0)
    assert lam > 1.0
    assert abs(_independent_residual(robot, lam, 0.0, S, beta)) < 1e-9
    F, dF, _, _ = stretch_residual(P, lam, 1, 0.0, S)
    h = 1e-6
    Fp, _, _, _ = stretch_residual(P, lam + h, 1, 0.0, S)
    Fm, _, _, _ = stretch_residual(P, lam - h, 1, 0.0, S)
    assert dF == pytest.approx((Fp - Fm) / (2 * h), rel=1e-6)  # the Newton derivative is the derivative
    # the root nearest 1: no sign change between 1 and lam on a fine grid
    grid = np.linspace(1.0, lam, 400)[:-1]
    assert all(_independent_residual(robot, x, 0.0, S, beta) < 0 for x in grid[1:])


def test_default_law_bit_for_bit():
    r0 = load_robot("tmtdyn-authors")
    r1 = _robot(0.0)
    rng = np.random.default_rng(3)
    p = rng.uniform(0, 60e3, (20, 3))
    w = np.c_[rng.normal(0, 0.05, (20, 2)), 0.37 + rng.normal(0, 0.05, 20), rng.normal(0, 2e-3, (20, 3))]
    a, b = estimate(r0, w, p), estimate(r1, w, p)
    np.testing.assert_array_equal(a.contact, b.contact)
    np.testing.assert_array_equal(a.tip_wrench, b.tip_wrench)
    # and a small beta moves the answer a little, continuously
    c = estimate(_robot(1e-6), w, p)
    assert np.abs(c.contact - a.contact).max() < 1e-7
    assert np.abs(c.contact - a.contact).max() > 0
