"""The one-step RK4 rule for the caps (rod/integrators.py, docs/numerics.md "The caps").

The 3 mm caps at the module's ends (docs/model.md §5) are crossed in one classical RK4
step when the a-priori step measure ``omega h`` is at most CAP_OMEGA_H (scaled as the
5th-order step law with rtol). Checked here: RK4's order (4) on refinement against a tight
adaptive solution (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.1: local error
O(h^5), global O(h^4)); the one step's error on the robot's working range (tip loads
|F| <= 1 N, pair pressures in [-0.1, 0.7] atm) against the tight adaptive step; the rule
is used there and falls back to the adaptive steps beyond it; and the mesh replay (the
shooting Jacobian's map) runs the same rule.
"""

from __future__ import annotations

import numpy as np
import pytest
from rod_reference import ATM

from palpate.rod import solve
from palpate.rod.integrators import (
    CAP_OMEGA_H,
    cap_measure,
    integrate_adaptive,
    integrate_mesh,
    rk4_step,
)
from palpate.rod.model import base_state, pressure_terms, rhs
from palpate.rod.params import L_C, L_M, breakpoints, pack_params
from palpate.rod.stretch import LAM_WORK, prepare_stretch

TIGHT = (1e-13, 1e-16)


def _work():
    return np.empty((7, 18)), np.empty(18), np.empty(18)


def _adaptive(P, bp, ch, pk, y, lam, rtol, atol, record=0):
    """Integrate y in place over the pieces; returns (counters, mesh_h, mesh_seg)."""
    counters = np.zeros(3, np.int64)
    mesh_h = np.empty(record)
    mesh_seg = np.empty(record, np.int64)
    K, ytmp, ynew = _work()
    st, _ = integrate_adaptive(P, bp, ch, np.full(len(bp), -1, np.int64), pk, y, rtol, atol, 1e-3,
                               np.empty((0, 3)), mesh_h, mesh_seg, counters, lam, K, ytmp, ynew)
    assert st == 0
    return counters, mesh_h, mesh_seg


def _setup(robot, p3, wb):
    """(P, pk, stretch work, state at s = 0) for pressures p3 (3,) [Pa] and a base reading wb (6,)."""
    P = pack_params(robot)
    pk = np.empty(3)
    pressure_terms(P, np.asarray(p3, float), pk)
    y = np.empty(18)
    base_state(P, np.asarray(wb, float), y)
    lam = np.empty(LAM_WORK)
    prepare_stretch(P, pk, y[12:15], lam)
    return P, pk, lam, y


def _cap_starts(robot, p3, wb):
    """The tight states at the start of the base cap (s = 0) and of the tip cap (s = l_m - l_c)."""
    P, pk, lam, y0 = _setup(robot, p3, wb)
    bp, ch, _ = breakpoints(P)
    y1 = y0.copy()
    _adaptive(P, bp[:3], ch[:2], pk, y1, lam, *TIGHT)
    return P, pk, lam, y0, y1


def _rk4(P, pk, lam, y, length, n):
    K, ytmp, ynew = _work()
    y = y.copy()
    for _ in range(n):
        assert rk4_step(P, 0, pk, y, length / n, K, False, lam, ytmp, ynew) == 0
        y[:] = ynew
    return y


def _tight_cap(P, pk, lam, y, length):
    y = y.copy()
    _adaptive(P, np.array([0.0, length]), np.zeros(1, np.int64), pk, y, lam, *TIGHT)
    return y


def _dimless(dy, P):
    """Backbone point / l_m and the rotation matrix: one dimensionless error."""
    return float(np.linalg.norm(np.concatenate([dy[:3] / P[L_M], dy[3:12]])))


@pytest.fixture(scope="module")
def bent_case(stiff_flop):
    """A strongly bent STIFF-FLOP case (0.6/0.1/0 atm, a 0.8 N tip load), solved tight."""
    p3 = np.array([0.6, 0.1, 0.0]) * ATM
    s = solve(stiff_flop, p3, [0.5, -0.5, 0.3, 0, 0, 0], rtol=1e-12, atol=1e-15)
    assert s.converged
    return p3, s.base_wrench


@pytest.mark.parametrize("cap", [0, 1])
def test_rk4_cap_step_is_fourth_order(stiff_flop, bent_case, cap):
    """n equal RK4 steps across a cap, n = 1 ... 16: the error against the tight solution
    falls as h^4 (fitted slope 3.5–4.5, and every local rate above 3.5)."""
    P, pk, lam, *starts = _cap_starts(stiff_flop, *bent_case)
    y = starts[cap]
    ref = _tight_cap(P, pk, lam, y, P[L_C])
    ns = np.array([1, 2, 4, 8, 16])
    err = np.array([_dimless(_rk4(P, pk, lam, y, P[L_C], n) - ref, P) for n in ns])
    slope = np.polyfit(np.log(1.0 / ns), np.log(err), 1)[0]
    rates = np.diff(np.log(err)) / np.diff(np.log(1.0 / ns))
    assert 3.5 <= slope <= 4.5, (slope, err)
    assert np.all(rates > 3.5), (rates, err)
    assert err[0] > 1e3 * 1e-15  # the one step's error is resolved, not round-off


@pytest.fixture(scope="module")
def working_range(stiff_flop):
    """40 base readings shot from random tip loads (|F| <= 1 N) at random pressures in
    [-0.1, 0.7] atm (not the benchmark's or the accuracy test's seeds)."""
    rng = np.random.default_rng(4242)
    n = 40
    P = rng.uniform(-0.1, 0.7, (n, 3)) * ATM
    d = rng.normal(size=(n, 3))
    F = d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(0.0, 1.0, (n, 1)) ** (1 / 3)
    s = solve(stiff_flop, P, np.column_stack([F, np.zeros((n, 3))]), warm_start=False)
    ok = s.converged
    assert ok.sum() >= 30
    return P[ok], s.base_wrench[ok]


def test_one_step_cap_error_on_the_working_range(stiff_flop, working_range):
    """On the working range every cap passes the rule (omega h <= CAP_OMEGA_H at rtol 1e-6),
    and the one RK4 step's error against the tight adaptive step is at most 1e-7 in the
    rotation, 5e-9 m in the backbone point and 5e-9 N·m in the moment; the force is exact
    (n' is constant in a cap). A rotation error of 1e-7 moves the contact point (about
    0.1 m further on) by ~1e-8 m, 1 % of the 1 µm accuracy contract."""
    worst = np.zeros(4)
    for p3, wb in zip(*working_range):
        P, pk, lam, *starts = _cap_starts(stiff_flop, p3, wb)
        for y in starts:
            f0 = np.empty(18)
            assert rhs(P, 0, pk, y, lam, f0) == 0
            assert cap_measure(P, y, f0, P[L_C]) <= CAP_OMEGA_H
            d = _rk4(P, pk, lam, y, P[L_C], 1) - _tight_cap(P, pk, lam, y, P[L_C])
            worst = np.maximum(worst, [np.linalg.norm(d[3:12]), np.linalg.norm(d[:3]),
                                       np.linalg.norm(d[15:]), np.linalg.norm(d[12:15])])
    print(f"\ncap one-step worst errors: R {worst[0]:.2e}, rho {worst[1]:.2e} m, "
          f"m {worst[2]:.2e} N·m, n {worst[3]:.1e} N")
    assert worst[0] <= 1e-7, worst
    assert worst[1] <= 5e-9, worst
    assert worst[2] <= 5e-9, worst
    assert worst[3] <= 1e-15, worst


def test_cap_rule_used_in_range_and_adaptive_beyond(stiff_flop):
    """A hanging module: each cap is one recorded RK4 step (code -1 - piece) of four
    evaluations. A base moment of 0.2 N·m (bending rate ~90 rad/m, omega h ~ 0.27) is beyond
    the rule: the base cap is integrated by the adaptive Dormand–Prince steps instead, and
    so is every cap at rtol 1e-11."""
    mg = stiff_flop.total_mass * 9.81
    P, pk, lam, y = _setup(stiff_flop, [0.2 * ATM, 0, 0], [0, 0, mg, 0, 0, 0])
    bp, ch, _ = breakpoints(P)
    cap = bp[:2], ch[:1]
    c, mh, ms = _adaptive(P, *cap, pk, y.copy(), lam, 1e-6, 1e-9, record=10)
    assert list(c) == [1, 0, 4] and ms[0] == -1 and mh[0] == P[L_C]
    c, mh, ms = _adaptive(P, bp, ch, pk, y.copy(), lam, 1e-6, 1e-9, record=100)
    assert ms[0] == -1 and ms[c[0] - 1] == -3 and np.all(ms[1:c[0] - 1] == 1)
    # beyond the rule
    P, pk, lam, y = _setup(stiff_flop, [0.2 * ATM, 0, 0], [0, 0, mg, 0.2, 0, 0])
    f0 = np.empty(18)
    rhs(P, 0, pk, y, lam, f0)
    assert cap_measure(P, y, f0, P[L_C]) > 2 * CAP_OMEGA_H
    c, mh, ms = _adaptive(P, *cap, pk, y.copy(), lam, 1e-6, 1e-9, record=10)
    assert c[2] >= 7 and np.all(ms[:c[0]] == 0)
    yd = y.copy()
    _adaptive(P, *cap, pk, yd, lam, 1e-6, 1e-9)
    assert _dimless(yd - _tight_cap(P, pk, lam, y, P[L_C]), P) < 1e-6  # the tolerance's scale
    # tight tolerances: the rule's bound scales with rtol^(1/5), no cap of a bent case passes
    P, pk, lam, y = _setup(stiff_flop, [0.2 * ATM, 0, 0], [0, 0, mg, 0.01, 0, 0])
    c, mh, ms = _adaptive(P, *cap, pk, y.copy(), lam, 1e-11, 1e-14, record=100)
    assert np.all(ms[:c[0]] == 0)


def test_mesh_replay_runs_the_cap_rule(stiff_flop, bent_case):
    """The recorded mesh, replayed without error control (the shooting Jacobian's map),
    gives the adaptive run's end state (same steps, same rules; the stretch warm starts
    differ, so to round-off)."""
    P, pk, lam, y = _setup(stiff_flop, *bent_case)
    bp, ch, _ = breakpoints(P)
    ya = y.copy()
    c, mh, ms = _adaptive(P, bp, ch, pk, ya, lam, 1e-6, 1e-9, record=200)
    assert ms[0] == -1 and ms[c[0] - 1] == -3
    yr = y.copy()
    lam2 = np.empty(LAM_WORK)
    prepare_stretch(P, pk, y[12:15], lam2)
    K, ytmp, ynew = _work()
    assert integrate_mesh(P, ch, pk, yr, mh, ms, c[0], lam2, K, ytmp, ynew) == 0
    assert np.abs(yr - ya).max() <= 1e-13
