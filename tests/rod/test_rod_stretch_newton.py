"""The bracketed stretch Newton of rod/stretch.py: its early stop is as exact as the residual test.

``_newton_in_bracket`` stops after a Newton step below LAMBDA_NEWTON_DONE (relative)
without a check evaluation; that is exact to KAPPA_MAX * 1e-14 only if
kappa = |F''| / (2 |F'|) <= KAPPA_MAX on the certified bracket (Newton's error after a
step d is kappa d^2). Checked here on the shipped robot configs over their working range,
with F'' by central differences of the analytic F' (an independent estimate).
"""

from __future__ import annotations

import numpy as np
import pytest
from rod_reference import ATM

from palpate.config import load_robot
from palpate.rod import stretch
from palpate.rod.params import pack_params

#: the shipped configs with the default law (tmtdyn-stiff-flop stiffens: no bracket, the
#: full search at every evaluation, see test_no_bracket_for_the_stiffening_law)
ROBOTS = ["stiff-flop", "tmtdyn-authors"]
#: pair pressures [atm] and the axial load range [N] of the working range (tip loads to 1 N
#: plus the module's weight, with the prepare_stretch margin)
P_ATM = np.linspace(-0.1, 0.7, 9)
N_MAX = 1.5


def _bracket(P, chambered, S):
    pk = np.array([S, 0.0, 0.0])
    work = np.empty(stretch.LAM_WORK)
    stretch.prepare_stretch(P, pk, np.array([0.0, 0.0, N_MAX]), work)
    base = 1 if chambered else 4
    return work[base], work[base + 1], work[base + 2]


@pytest.mark.parametrize("name", ROBOTS)
def test_kappa_bound_holds_on_the_certified_brackets(name):
    P = pack_params(load_robot(name))
    worst = 0.0
    n_cert = 0
    for p in P_ATM:
        for chambered in (1, 0):
            S = 6 * p * ATM if chambered else 0.0
            nmax, lo, hi = _bracket(P, chambered, S)
            if nmax <= 0.0:
                continue
            n_cert += 1
            law = stretch.stretch_law(P, chambered)
            for N3 in np.linspace(-nmax, nmax, 7):
                for lam in np.linspace(lo, hi, 41):
                    _, d1, _, _ = stretch._law_residual(law, lam, N3, S)
                    h = 1e-6
                    _, dp, _, _ = stretch._law_residual(law, lam + h, N3, S)
                    _, dm, _, _ = stretch._law_residual(law, lam - h, N3, S)
                    worst = max(worst, abs((dp - dm) / (2 * h)) / (2 * abs(d1)))
    assert n_cert >= 9  # the brackets exist over the working range
    assert worst <= stretch.KAPPA_MAX, worst


@pytest.mark.parametrize("name", ROBOTS)
def test_early_stop_is_as_exact_as_the_residual_test(name):
    """From guesses off by 1e-9 … 1e-3 the bracketed Newton lands as close to the root (found by
    bisection to the last bit) as the residual test guarantees, or closer."""
    P = pack_params(load_robot(name))
    rng = np.random.default_rng(7)
    tried = 0
    for p in (0.0, 0.3, 0.6):
        S = 6 * p * ATM
        nmax, lo, hi = _bracket(P, 1, S)
        if nmax <= 0.0:  # not certified there: the bracketed Newton is not used
            continue
        tried += 1
        law = stretch.stretch_law(P, 1)
        for N3 in rng.uniform(-nmax, nmax, 5):
            a, b = lo, hi
            for _ in range(200):  # bisection: F is increasing in lam on the bracket
                m = 0.5 * (a + b)
                if m in (a, b):
                    break
                if stretch._law_residual(law, m, N3, S)[0] < 0.0:
                    a = m
                else:
                    b = m
            root = 0.5 * (a + b)
            # what the residual test |F| <= LAMBDA_RTOL scale alone guarantees, and the early
            # stop's own bound
            _, d1, _, scale = stretch._law_residual(law, root, N3, S)
            bound = max(stretch.LAMBDA_RTOL * scale / abs(d1), stretch.KAPPA_MAX * 1e-14 * root) + 4e-16
            for off in (1e-9, 1e-8, 1e-7, 1e-5, 1e-3):
                for sign in (-1.0, 1.0):
                    x, _ = stretch._newton_in_bracket(law, N3, S, root * (1 + sign * off), lo, hi)
                    assert abs(x - root) <= bound, (p, N3, off, x - root, bound)
    assert tried >= 2


def test_no_bracket_for_the_stiffening_law():
    P = pack_params(load_robot("tmtdyn-stiff-flop"))
    assert P[stretch.STIFF] != 0.0
    for chambered in (1, 0):
        assert _bracket(P, chambered, 0.3 * ATM if chambered else 0.0)[0] == 0.0
