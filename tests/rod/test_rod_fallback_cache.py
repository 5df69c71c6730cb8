"""``solve(..., fallback_cache=)``: reusing a case's cold start and homotopy changes nothing.

The cache is a pure speed-up (the cold start and the homotopy do not depend on the warm
start), so every field of the result must be the uncached one bit for bit, for the three
ways a fallback ends: the cold Newton converges, the homotopy reaches the full problem,
the homotopy stops short (the section balloons).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from rod_reference import ATM

from palpate.rod import Status, shooting, solve

# a warm start far from any equilibrium (50 N, 50 N·m): the warm Newton fails at once
BAD_START = np.full(6, 50.0)

CASES = {
    # straight appendage, axial load: the cold (straight) start converges
    "cold start": ((0.0, 0.0, 0.0), (0.0, 0.0, -1.0, 0.0, 0.0, 0.0), False, Status.OK),
    # bent by 1 atm, pushed sideways: only the homotopy gets there
    "homotopy": ((1.0, 0.0, 0.0), (0.5, 0.0, -1.0, 0.0, 0.0, 0.0), True, Status.OK),
    # 0.9 atm in every chamber: the section balloons, the homotopy stops short
    "homotopy fails": ((0.9, 0.9, 0.9), (0.3, 0.0, -0.5, 0.0, 0.0, 0.0), True,
                       Status.NO_STRETCH_ROOT),
}


def _same(a, b) -> None:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        assert np.array_equal(x, y, equal_nan=True), f.name


@pytest.mark.parametrize("name", list(CASES))
def test_cached_fallback_is_the_uncached_result(stiff_flop, monkeypatch, name):
    p_atm, tip, used_homotopy, status = CASES[name]
    p3 = np.array(p_atm) * ATM
    plain = solve(stiff_flop, p3, tip, x0=BAD_START)
    assert plain.homotopy == used_homotopy and plain.status == status

    calls = []
    newton = shooting._newton

    def counted(*args, **kw):
        calls.append(1)
        return newton(*args, **kw)

    monkeypatch.setattr(shooting, "_newton", counted)
    cache: dict = {}
    first = solve(stiff_flop, p3, tip, x0=BAD_START, fallback_cache=cache)
    n_first = len(calls)
    again = solve(stiff_flop, p3, tip, x0=BAD_START, fallback_cache=cache)
    _same(plain, first)
    _same(plain, again)
    assert len(cache) == 1
    assert n_first >= 2  # warm + cold (+ homotopy steps)
    assert len(calls) - n_first == 1  # the second solve ran only its warm Newton


def test_cache_keys_tell_cases_and_settings_apart(stiff_flop):
    """Other pressures, another tip load or other tolerances are other cases."""
    cache: dict = {}
    p3 = np.array([1.0, 0.0, 0.0]) * ATM
    tips = np.array([[0.5, 0.0, -1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]])
    for tip in tips:
        _same(solve(stiff_flop, p3, tip, x0=BAD_START),
              solve(stiff_flop, p3, tip, x0=BAD_START, fallback_cache=cache))
    assert len(cache) == 2
    _same(solve(stiff_flop, p3 * 0.5, tips[0], x0=BAD_START),
          solve(stiff_flop, p3 * 0.5, tips[0], x0=BAD_START, fallback_cache=cache))
    _same(solve(stiff_flop, p3, tips[0], x0=BAD_START, tol_force=1e-9),
          solve(stiff_flop, p3, tips[0], x0=BAD_START, tol_force=1e-9, fallback_cache=cache))
    assert len(cache) == 4


def test_a_contact_law_without_a_key_is_not_cached(stiff_flop):
    cache: dict = {}
    tip = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    r = solve(stiff_flop, np.zeros(3), contact_law=lambda c, R: tip, x0=BAD_START,
              fallback_cache=cache)
    assert r.converged and not cache
