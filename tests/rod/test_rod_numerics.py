"""Integrator convergence order, and batch = streaming = single sample bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from rod_reference import ATM

from palpate.rod import Estimator, Status, estimate, solve
from palpate.rod.integrators import integrate_adaptive, integrate_fixed
from palpate.rod.model import base_state, pressure_terms
from palpate.rod.params import breakpoints, pack_params

# ---------------------------------------------------------------------------------------
# (h) convergence order
# ---------------------------------------------------------------------------------------

# Dormand & Prince (1980), J. Comput. Appl. Math. 6(1): RK5(4)7M advances with the
# 5th-order weights, so the global error of equal steps h is O(h^5) (Hairer, Nørsett &
# Wanner, Solving ODEs I, §II.3, Thm 3.6). Pieces as forward.py prepares them
# (breakpoints at the caps, docs/model.md §5); the reference is the adaptive integrator at
# rtol 1e-13 (its distance to 2048 equal steps per piece is ~1e-14).


def _pieces(robot, p_atm, tip):
    P = pack_params(robot)
    bp, ch, oi = breakpoints(P)
    p3 = np.array(p_atm) * ATM
    s = solve(robot, p3, tip, rtol=1e-12, atol=1e-15)
    assert s.converged
    pk = np.empty(3)
    pressure_terms(P, p3, pk)
    return P, bp, ch, oi, pk, s.base_wrench


def _fixed(P, bp, ch, pk, wb, n):
    y = np.empty(18)
    base_state(P, wb, y)
    st = integrate_fixed(P, bp, ch, pk, y, n, np.ones(1), np.empty((7, 18)), np.empty(18), np.empty(18))
    assert st == Status.OK
    return y


def _adaptive(P, bp, ch, oi, pk, wb, rtol, atol):
    y = np.empty(18)
    base_state(P, wb, y)
    counters = np.zeros(3, np.int64)
    st, _ = integrate_adaptive(P, bp, ch, oi, pk, y, rtol, atol, 1e-3, np.empty((0, 3)), np.empty(0),
                               np.empty(0, np.int64), counters, np.ones(1), np.empty((7, 18)),
                               np.empty(18), np.empty(18))
    assert st == Status.OK
    return y


def _errors(robot, p_atm, tip, ns):
    P, bp, ch, oi, pk, wb = _pieces(robot, p_atm, tip)
    ref = _adaptive(P, bp, ch, oi, pk, wb, 1e-13, 1e-16)
    # sanity of the reference itself
    assert np.abs(ref[:12] - _fixed(P, bp, ch, pk, wb, 2048)[:12]).max() < 2e-13
    l_m = P[0]
    err = []
    for n in ns:
        y = _fixed(P, bp, ch, pk, wb, n)
        # dimensionless: backbone point / l_m and the rotation matrix
        err.append(np.linalg.norm(np.concatenate([(y[:3] - ref[:3]) / l_m, y[3:12] - ref[3:12]])))
    return np.array(err)


def test_convergence_order_fitted_slope(stiff_flop):
    """A moderately bent STIFF-FLOP case (0.3 atm in pair 1, hanging under gravity):
    fitted log-log slope of the error against h over 2, 4, ..., 32 steps per piece."""
    ns = np.array([2, 4, 8, 16, 32])
    err = _errors(stiff_flop, [0.3, 0.0, 0.0], np.zeros(6), ns)
    slope = np.polyfit(np.log(1.0 / ns), np.log(err), 1)[0]
    assert 4.5 <= slope <= 5.5, (slope, err)
    assert err[-1] < 1e-11  # still far above the reference's own error


def test_convergence_order_strongly_bent_reaches_five(stiff_flop):
    """A strongly bent case (0.6/0.1/0 atm and a 0.8 N tip load): on coarse meshes the
    error falls faster than h^5 (pre-asymptotic: measured local rates 6.6, 6.2, 5.9, 5.5
    over 2→32); the rate between 32 and 64 steps per piece is the asymptotic 5."""
    ns = np.array([2, 4, 8, 16, 32, 64])
    err = _errors(stiff_flop, [0.6, 0.1, 0.0], [0.5, -0.5, 0.3, 0, 0, 0], ns)
    rates = np.diff(np.log(err)) / np.diff(np.log(1.0 / ns))
    assert np.all(rates > 4.5), rates
    assert 4.5 <= rates[-1] <= 5.5, rates


# ---------------------------------------------------------------------------------------
# (i) batch = streaming = one sample at a time
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("shape_points", [0, 7])
@pytest.mark.parametrize("tol", [{}, dict(rtol=1e-9, atol=1e-12)])
def test_batch_equals_streaming_equals_single(stiff_flop, shape_points, tol):
    """The batch path, the streaming Estimator and single-sample calls give the same numbers
    bit for bit (they run one kernel; forward.py). A failing sample in the middle of the
    stream (a ballooned section, a NaN) does not change the samples after it."""
    rng = np.random.default_rng(11)
    n = 40
    mg = stiff_flop.total_mass * 9.81
    W = np.column_stack([rng.uniform(-0.6, 0.6, (n, 2)), mg + rng.uniform(-1.0, 0.6, n),
                         rng.uniform(-0.03, 0.03, (n, 3))])
    P = rng.uniform(-0.1, 0.7, (n, 3)) * ATM
    P[5] = 0.7 * ATM  # balloons
    W[9, 2] = np.nan  # bad input
    batch = estimate(stiff_flop, W, P, shape_points=shape_points, **tol)
    assert batch.status[5] == Status.NO_STRETCH_ROOT and batch.status[9] == Status.BAD_INPUT
    assert np.sum(batch.ok) >= n - 6
    est = Estimator(stiff_flop, shape_points=shape_points, **tol)
    for i in range(n):
        one = estimate(stiff_flop, W[i], P[i], shape_points=shape_points, **tol)
        st = est.update(0.02 * i, P[i], W[i])
        assert int(st.status) == int(batch.status[i]) == int(one.status[0])
        for a, b in [(batch.contact[i], one.contact[0]), (batch.contact[i], st.contact),
                     (batch.tip_wrench[i], one.tip_wrench[0]), (batch.tip_wrench[i], st.tip_wrench),
                     (batch.tip_frame[i], one.tip_frame[0]), (batch.tip_frame[i], st.tip_frame)]:
            assert np.array_equal(a, b, equal_nan=True)
        if shape_points:
            assert np.array_equal(batch.shape[i], one.shape[0], equal_nan=True)
            assert np.array_equal(batch.shape[i], st.shape, equal_nan=True)
        else:
            assert st.shape is None and batch.shape is None
    # the allocation-free form (the live loop's) gives the same numbers into its own arrays,
    # NaN on the failed samples and nothing left over from the sample before
    lean = Estimator(stiff_flop, shape_points=shape_points, **tol)
    contact_buf = lean.contact
    for i in range(n):
        code = lean.update_in_place(0.02 * i, P[i], W[i])
        assert code == int(batch.status[i]) and lean.contact is contact_buf
        assert np.array_equal(lean.contact, batch.contact[i], equal_nan=True)
        assert np.array_equal(lean.tip_wrench, batch.tip_wrench[i], equal_nan=True)
        assert np.array_equal(lean.tip_frame, batch.tip_frame[i], equal_nan=True)
        if shape_points:
            assert np.array_equal(lean.shape, batch.shape[i], equal_nan=True)
    # order does not matter either: the batch reversed is the reverse of the batch
    rev = estimate(stiff_flop, W[::-1], P[::-1], shape_points=shape_points, **tol)
    assert np.array_equal(rev.contact[::-1], batch.contact, equal_nan=True)
    assert np.array_equal(rev.tip_wrench[::-1], batch.tip_wrench, equal_nan=True)


def test_solve_batch_equals_single_without_warm_start(stiff_flop):
    """Without warm starts, solving many cases at once gives each case's own answer bit for bit."""
    rng = np.random.default_rng(5)
    P = rng.uniform(-0.1, 0.4, (6, 3)) * ATM
    T = np.column_stack([rng.uniform(-0.5, 0.5, (6, 3)), np.zeros((6, 3))])
    batch = solve(stiff_flop, P, T, warm_start=False)
    assert np.all(batch.converged)
    for i in range(6):
        one = solve(stiff_flop, P[i], T[i])
        assert np.array_equal(one.base_wrench, batch.base_wrench[i])
