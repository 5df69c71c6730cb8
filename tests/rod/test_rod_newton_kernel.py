"""The compiled Newton loop (rod/newton.py) against its Python form (shooting._newton_python).

Both run the same algorithm (frozen-mesh Jacobian, backtracking, Levenberg–Marquardt),
so on the same cases they must take the same decisions (status, iteration count, homotopy
use) and reach the same base reading to roundoff, far inside the solver's tolerance
(1e-10 N, 1e-11 N·m). Checked for a fixed tip load (the compiled path of every
``tip_wrench`` solve, the homotopy included) and for a law with a C form (a spring pulling
the tip to a point, a numba ``cfunc`` on the interface of rod/tip_law.py), whose Python
form is the same law called back from Python.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import carray, cfunc, types
from rod_reference import ATM

from palpate.rod import Status, shooting, solve
from palpate.rod.tip_law import CLaw

_D = types.CPointer(types.float64)


@cfunc(types.void(_D, _D, _D, types.int64, _D, types.int64, _D))
def _spring_c(c, R, P, n_p, table, n_t, out):
    cc = carray(c, 3)
    p = carray(P, n_p)
    o = carray(out, 6)
    for j in range(3):  # F = -k (c - anchor), no moment about c
        o[j] = -p[0] * (cc[j] - p[1 + j])
        o[3 + j] = 0.0


class SpringLaw:
    """Tip pulled to ``anchor`` [m] by a spring of stiffness ``k`` [N/m], base frame."""

    def __init__(self, k: float, anchor):
        self.P = np.array([k, *anchor], dtype=float)
        self.c_law = CLaw(_spring_c.address, self.P, np.zeros(0), 6)

    def __call__(self, c, R):
        return np.concatenate([-self.P[0] * (np.asarray(c) - self.P[1:]), np.zeros(3)])


def _python_only(law):
    return lambda c, R: law(c, R)  # no c_law: solve runs the Python loop


def _same_case(a, b, force_tol=1e-12, contact_tol=1e-13):
    assert bool(a.converged) == bool(b.converged)
    assert int(a.status) == int(b.status)
    assert int(a.iterations) == int(b.iterations)
    assert bool(a.homotopy) == bool(b.homotopy)
    if a.converged:
        assert np.abs(a.base_wrench[:3] - b.base_wrench[:3]).max() < force_tol
        assert np.abs(a.base_wrench[3:] - b.base_wrench[3:]).max() < force_tol * 0.1
        assert np.abs(a.contact - b.contact).max() < contact_tol


def test_fixed_load_compiled_matches_python(stiff_flop, monkeypatch):
    rng = np.random.default_rng(7)
    P = rng.uniform(-0.1, 0.7, (12, 3)) * ATM
    T = np.concatenate([rng.uniform(-0.5, 0.5, (12, 3)), np.zeros((12, 3))], axis=1)
    compiled = solve(stiff_flop, P, T)
    # the Python loop for the same targets: a target without a compiled form
    monkeypatch.setattr(shooting, "_fixed_target",
                        lambda Ti: shooting._Target(lambda c, R: Ti, None))
    python = solve(stiff_flop, P, T)
    assert compiled.converged.sum() >= 10
    for i in range(len(P)):
        _same_case(compiled.case(i), python.case(i))


def test_homotopy_compiled_matches_python(stiff_flop, monkeypatch):
    # bent by 1 atm, pushed sideways: only the homotopy reaches it (test_rod_fallback_cache)
    p, T = np.array([1.0, 0.0, 0.0]) * ATM, np.array([0.5, 0.0, -1.0, 0.0, 0.0, 0.0])
    a = solve(stiff_flop, p, T)
    monkeypatch.setattr(shooting, "_fixed_target",
                        lambda Ti: shooting._Target(lambda c, R: Ti, None))
    b = solve(stiff_flop, p, T)
    assert a.converged and a.homotopy
    _same_case(a, b)


@pytest.mark.parametrize("k", [20.0, 400.0])
def test_c_law_compiled_matches_python(stiff_flop, k):
    law = SpringLaw(k, [0.004, -0.002, 0.09])
    P = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.1], [0.0, 0.4, 0.0], [0.2, 0.2, 0.5]]) * ATM
    a = solve(stiff_flop, P, contact_law=law)
    b = solve(stiff_flop, P, contact_law=_python_only(law))
    assert a.converged.all()
    for i in range(len(P)):
        _same_case(a.case(i), b.case(i))
        # the solution carries the law's load at its own contact point
        assert np.abs(a.tip_wrench[i] - law(a.contact[i], a.tip_frame[i])).max() < 1e-9


def test_compiled_start_failure_is_reported(stiff_flop):
    # a non-finite start: the kernel's first forward solve fails, as the Python loop's does
    prob = shooting._Problem(stiff_flop, 1e-6, 1e-9)
    prob.tol_f, prob.tol_m = 1e-10, 1e-11
    target = shooting._fixed_target(np.zeros(6))
    res = shooting._newton(prob, np.zeros(3), target, np.full(6, np.nan), 1.0, 1e-10, 1e-11, 30)
    ref = shooting._newton_python(prob, np.zeros(3), target, np.full(6, np.nan), 1.0, 1e-10, 1e-11, 30)
    assert res.status == ref.status == Status.BAD_INPUT
    assert res.iterations == ref.iterations == 0
    assert np.isnan(res.residual).all()
