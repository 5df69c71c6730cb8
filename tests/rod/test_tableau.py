"""The Dormand–Prince 5(4) tableau as typed in palpate.rod.integrators.

Sources: Dormand & Prince (1980), J. Comput. Appl. Math. 6(1), Table 2; the same pair
in scipy's RK45 (checked entry by entry); the order conditions of Butcher (2008),
*Numerical Methods for ODEs*, §31 (up to order 5 for b, order 4 for bhat).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from scipy.integrate._ivp.rk import RK45

from palpate.rod.integrators import DP_A, DP_B, DP_BHAT, DP_C, DP_E


def test_matches_scipy_rk45():
    np.testing.assert_allclose(DP_A[:6, :5], RK45.A, rtol=0, atol=1e-15)
    assert not DP_A[:6, 5].any()
    np.testing.assert_allclose(DP_B[:6], RK45.B, rtol=0, atol=1e-15)
    np.testing.assert_allclose(DP_C[:6], RK45.C, rtol=0, atol=1e-15)
    # scipy stores the error weights with the opposite sign convention (bhat - b)
    np.testing.assert_allclose(np.abs(DP_E), np.abs(RK45.E), rtol=0, atol=1e-15)
    np.testing.assert_allclose(DP_E, -RK45.E, rtol=0, atol=1e-15)


def _square(A):
    """The 7 x 7 stage matrix (the last stage, FSAL, evaluates at the new point)."""
    A7 = np.zeros((7, 7))
    A7[:, :6] = A
    return A7


def test_rows_sum_to_c():
    np.testing.assert_allclose(DP_A.sum(axis=1), DP_C, rtol=0, atol=1e-15)


def _conditions(b, A, c, order):
    """Residuals of the Runge–Kutta order conditions up to ``order`` (trees up to order 5)."""
    Ac = A @ c
    out = [b.sum() - 1]
    if order >= 2:
        out.append(b @ c - Fraction(1, 2))
    if order >= 3:
        out += [b @ c**2 - Fraction(1, 3), b @ Ac - Fraction(1, 6)]
    if order >= 4:
        out += [b @ c**3 - Fraction(1, 4), b @ (c * Ac) - Fraction(1, 8),
                b @ (A @ c**2) - Fraction(1, 12), b @ (A @ Ac) - Fraction(1, 24)]
    if order >= 5:
        out += [b @ c**4 - Fraction(1, 5), b @ (c**2 * Ac) - Fraction(1, 10),
                b @ (c * (A @ c**2)) - Fraction(1, 15), b @ (c * (A @ Ac)) - Fraction(1, 30),
                b @ Ac**2 - Fraction(1, 20), b @ (A @ c**3) - Fraction(1, 20),
                b @ (A @ (c * Ac)) - Fraction(1, 40), b @ (A @ (A @ c**2)) - Fraction(1, 60),
                b @ (A @ (A @ Ac)) - Fraction(1, 120)]
    return np.array([float(x) for x in out])


@pytest.mark.parametrize("weights,order", [("b", 5), ("bhat", 4)])
def test_order_conditions(weights, order):
    b = DP_B if weights == "b" else DP_BHAT
    res = _conditions(b, _square(DP_A), DP_C, order)
    assert np.abs(res).max() < 1e-14, res
    if weights == "bhat":
        # the embedded solution is order 4 exactly: it fails a fifth-order condition
        assert np.abs(_conditions(b, _square(DP_A), DP_C, 5)).max() > 1e-4
