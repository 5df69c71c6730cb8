"""Property tests on random loads and pressures, with hypothesis.

Admissible range: pair pressures in [-0.1, 0.4] atm and tip forces up to 1 N. There,
by the independent check below, the stretch equation (docs/model.md §4) has a root at every
point for any orientation of the section (H_max(S) exceeds the largest possible axial
tension |F_t| + total weight), so every sample must come out OK.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rod_reference import ATM, Section

from palpate.rod import Status, estimate, solve

SETTINGS = settings(max_examples=100, deadline=None, database=None)
P_LO, P_HI = -0.1, 0.4  # atm
F_MAX = 1.0  # N

pressure = st.floats(P_LO, P_HI, allow_nan=False).map(lambda p: p * ATM)
pressures = st.tuples(pressure, pressure, pressure).map(np.array)
unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def tip_loads(draw):
    v = np.array([draw(unit), draw(unit), draw(unit)])
    nv = np.linalg.norm(v)
    f = draw(st.floats(0.0, F_MAX)) * (v / nv if nv > 1e-6 else np.array([0.0, 0.0, 1.0]))
    m = np.array([draw(st.floats(-2e-3, 2e-3)) for _ in range(3)])
    return np.concatenate([f, m])


def test_admissible_range_has_a_stretch_root_everywhere(stiff_flop_dict):
    """Justifies "status OK in the admissible range": at the largest chamber sum
    S = 6 * 0.4 atm, a root exists for any axial tension up to |F_t| + weight."""
    sec = Section(stiff_flop_dict)
    worst_tension = F_MAX + sec.total_mass() * 9.81
    assert sec.H_max(6 * P_HI * ATM) > 1.2 * worst_tension


def _orthonormality(R):
    return np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max()


@SETTINGS
@given(p=pressures, tip=tip_loads())
def test_round_trip_and_equilibrium_random(stiff_flop, p, tip):
    s = solve(stiff_flop, p, tip)
    assert s.converged and s.status == Status.OK
    e = estimate(stiff_flop, s.base_wrench, p)
    assert e.status[0] == Status.OK
    assert np.abs(e.tip_wrench[0] - tip).max() <= 1e-9
    # force balance (docs/model.md §6–§7): F_b = F_t + m_total g
    g = np.array(stiff_flop.environment.gravity)
    mass = Section(stiff_flop.model_dump()).total_mass()
    assert np.abs(s.base_wrench[:3] - tip[:3] - mass * g).max() <= 1e-9
    # the tip frame stays a rotation (to the default integration tolerance)
    assert _orthonormality(e.tip_frame) <= 1e-5
    assert abs(np.linalg.det(e.tip_frame[0]) - 1.0) <= 1e-5
    # the contact point stays within reach: |c - rho_b| <= stretched length bound
    reach = 5 * stiff_flop.module.length + stiff_flop.tip.length
    assert np.linalg.norm(e.contact[0] - [0, 0, stiff_flop.base.length]) <= reach


@SETTINGS
@given(p=st.lists(pressures, min_size=1, max_size=6),
       dF=st.lists(st.tuples(unit, unit, unit), min_size=6, max_size=6),
       dM=st.lists(st.tuples(unit, unit, unit), min_size=6, max_size=6))
def test_forward_random_base_readings(stiff_flop, p, dF, dM):
    """Random base readings: the hanging weight plus up to ~1 N and 10 mN·m. Status OK,
    finite outputs, F_t = F_b - m_total g, R orthonormal, and a repeat is bit-identical."""
    n = len(p)
    P = np.array(p)
    g = np.array(stiff_flop.environment.gravity)
    mass = Section(stiff_flop.model_dump()).total_mass()
    W = np.column_stack([mass * g + 0.577 * np.array(dF[:n]), 0.01 * np.array(dM[:n])])
    a = estimate(stiff_flop, W, P, shape_points=5)
    assert np.all(a.status == Status.OK), a.status
    assert np.all(np.isfinite(a.contact)) and np.all(np.isfinite(a.tip_wrench)) and np.all(np.isfinite(a.shape))
    np.testing.assert_allclose(a.tip_force, W[:, :3] - mass * g, rtol=0, atol=1e-12)
    assert _orthonormality(a.tip_frame) <= 1e-5
    b = estimate(stiff_flop, W, P, shape_points=5)
    for x, y in [(a.contact, b.contact), (a.tip_wrench, b.tip_wrench), (a.tip_frame, b.tip_frame),
                 (a.shape, b.shape), (a.n_steps, b.n_steps)]:
        assert np.array_equal(x, y)
    # the shape starts at the module base and ends where the tip body starts
    np.testing.assert_allclose(a.shape[:, 0], np.tile([0, 0, stiff_flop.base.length], (n, 1)), atol=1e-15)
    np.testing.assert_allclose(a.contact, a.shape[:, -1] + stiff_flop.tip.length * a.tip_frame[:, :, 2],
                               atol=1e-14)


@pytest.mark.parametrize("seed", [0])
def test_orthonormality_drift_is_at_the_tolerance_level(stiff_flop, seed):
    """Dormand–Prince does not preserve R^T R = I exactly; the drift must shrink with the
    tolerance (default rtol 1e-6 → tight 1e-11)."""
    rng = np.random.default_rng(seed)
    n = 50
    P = rng.uniform(P_LO, P_HI, (n, 3)) * ATM
    mg = stiff_flop.total_mass * 9.81
    W = np.column_stack([rng.uniform(-0.5, 0.5, (n, 2)), mg + rng.uniform(-0.8, 0.5, n),
                         rng.uniform(-0.01, 0.01, (n, 3))])
    d_default = _orthonormality(estimate(stiff_flop, W, P).tip_frame)
    d_tight = _orthonormality(estimate(stiff_flop, W, P, rtol=1e-11, atol=1e-14).tip_frame)
    assert d_default <= 1e-5
    assert d_tight <= 1e-10
