"""Round trip, global equilibrium and rotation invariance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rod_reference import ATM
from rod_reference import merge as _merge

from palpate.rod import Status, estimate, solve

TIGHT = dict(rtol=1e-12, atol=1e-15)

# A spread of STIFF-FLOP cases in the working range (pressures in atm, tip loads in N, N·m)
CASES = [
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ([0.25, 0.42, 0.5], [0.0, 0.3, -0.6, 0.0, 0.0, 0.0]),  # scenario I, pressing into tissue
    ([0.41, 0.0, 0.0], [0.2, -0.4, -0.5, 0.0, 0.0, 0.0]),  # scenario II
    ([-0.1, 0.0, 0.05], [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]),  # III*
    ([0.1, 0.5, 0.7], [0.3, 0.2, -0.3, 1e-3, -2e-3, 5e-4]),  # I*, with a tip moment
    ([0.7, -0.1, 0.2], [-0.6, 0.5, 0.4, 0.0, 0.0, 0.0]),
]


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ---------------------------------------------------------------------------------------
# (e) round trip
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("tol", ["default", "tight"])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_round_trip_solve_then_estimate(stiff_flop, case, tol):
    """docs/model.md §8: the shooting answer re-integrated forward reproduces the tip load (1e-9)."""
    kw = {} if tol == "default" else TIGHT
    p, tip = CASES[case]
    s = solve(stiff_flop, np.array(p) * ATM, tip, **kw)
    assert s.converged and s.status == Status.OK
    e = estimate(stiff_flop, s.base_wrench, np.array(p) * ATM, **kw)
    assert e.status[0] == Status.OK
    assert np.abs(e.tip_wrench[0] - tip).max() <= 1e-9
    np.testing.assert_array_equal(e.contact[0], s.contact)


def test_round_trip_with_contact_law(stiff_flop):
    """The contact-law hook: a linear tissue spring below z = h (docs/model.md §9 set-up); the
    solution re-integrated gives back law(contact, frame) at its own contact point."""
    h, k = 0.089, 300.0

    def law(c, R):
        d = c[2] - h
        return np.array([0.0, -0.2 * k * max(d, 0.0), -k * max(d, 0.0), 0.0, 0.0, 0.0])

    p = np.array([[0.25, 0.42, 0.5], [0.41, 0.0, 0.0], [0.0, 0.0, 0.0]]) * ATM
    s = solve(stiff_flop, p, contact_law=law)
    assert np.all(s.converged)
    e = estimate(stiff_flop, s.base_wrench, p)
    for i in range(3):
        assert np.abs(e.tip_wrench[i] - law(e.contact[i], e.tip_frame[i])).max() <= 1e-9
    # the straight probe reaches 2 mm below h, so at least the passive case is in contact
    assert e.tip_wrench[2, 2] < -0.1


# ---------------------------------------------------------------------------------------
# (f) global equilibrium
# ---------------------------------------------------------------------------------------


def simpson(f, x):
    n = len(x) - 1
    assert n % 2 == 0
    h = (x[-1] - x[0]) / n
    return h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum(axis=0) + 2 * f[2:-1:2].sum(axis=0))


@pytest.mark.parametrize("gravity", [[0.0, 0.0, 9.81], [3.0, -4.0, 8.0]])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_global_equilibrium(stiff_flop_dict, stiff_flop_variant, section, gravity, case):
    """Statics of the whole appendage as a free body (docs/model.md §1, §6, §7):

    F_b = F_t + m_total g,
    M_b = M_t + c x F_t + (rho_b/2) x m_b g + int w(s) rho(s) ds x g + c_m x m_t g,

    with w(s) the mass per reference length (undeformed areas, §6) and c_m the tip-body
    centre of mass. Masses are recomputed from the config here; the distributed weight's
    moment is a Simpson quadrature over the shape returned by estimate (201 points per
    piece, breakpoints at the caps).
    """
    d = _merge(stiff_flop_dict, {"environment": {"gravity": gravity}})
    robot = stiff_flop_variant({"environment": {"gravity": gravity}})
    sec = section(d)
    g = np.array(gravity)
    p, tip = CASES[case]
    p = np.array(p) * ATM
    s = solve(robot, p, tip, **TIGHT)
    assert s.converged
    Fb, Mb = s.base_wrench[:3], s.base_wrench[3:]
    # force balance: n' = -f_sigma is piecewise constant, so this is exact to rounding
    np.testing.assert_allclose(Fb, np.array(tip[:3]) + sec.total_mass() * g, rtol=0, atol=1e-12)
    # the same also with the default tolerances (the force balance does not depend on them)
    sd = solve(robot, p, tip)
    np.testing.assert_allclose(sd.base_wrench[:3], np.array(tip[:3]) + sec.total_mass() * g,
                               rtol=0, atol=1e-12)

    pieces = [(0.0, sec.l_c, sec.w_cap()), (sec.l_c, sec.l_m - sec.l_c, sec.w_chambered()),
              (sec.l_m - sec.l_c, sec.l_m, sec.w_cap())]
    grids = [np.linspace(a, b, 201) for a, b, _ in pieces]
    s_all = np.unique(np.concatenate(grids))
    e = estimate(robot, s.base_wrench, p, shape_points=s_all, **TIGHT)
    assert e.status[0] == Status.OK
    rho = e.shape[0]
    first_moment = np.zeros(3)
    for (_a, _b, w), grid in zip(pieces, grids):
        idx = np.searchsorted(s_all, grid)
        first_moment += w * simpson(rho[idx], grid)
    c = e.contact[0]
    Ft, Mt = e.tip_wrench[0, :3], e.tip_wrench[0, 3:]
    d3 = e.tip_frame[0][:, 2]
    c_m = rho[-1] + sec.l_com * d3
    rho_b = np.array([0.0, 0.0, sec.l_b])
    M_pred = Mt + np.cross(c, Ft) + np.cross(rho_b / 2, sec.m_b * g) + np.cross(first_moment, g) \
        + np.cross(c_m, sec.m_t * g)
    np.testing.assert_allclose(Mb, M_pred, rtol=0, atol=1e-12)  # measured <= 8e-14
    # the contact point is where the tip body says: c = rho(l_m) + l_t d3
    np.testing.assert_allclose(c, rho[-1] + sec.l_t * d3, rtol=0, atol=1e-14)


# ---------------------------------------------------------------------------------------
# (g) invariance under rotations of the whole set-up
# ---------------------------------------------------------------------------------------


def _random_inputs(rng, n, robot):
    """Base readings near the hanging weight, and pressures in the working range (-0.1 to 0.7 atm)."""
    mg = robot.total_mass * 9.81
    W = np.column_stack([rng.uniform(-0.5, 0.5, (n, 2)), mg + rng.uniform(-0.8, 0.5, n),
                         rng.uniform(-0.02, 0.02, (n, 3))])
    P = rng.uniform(-0.1, 0.45, (n, 3)) * ATM
    return W, P


def _transform(res, Q, pseudo=1.0):
    return (res.contact @ Q.T, res.tip_force @ Q.T, pseudo * res.tip_moment @ Q.T,
            np.einsum("ij,njk,lk->nil", Q, res.tip_frame, Q))


def _compare(res_rot, expected, scale_c=1e-10, scale_w=1e-10):
    c, F, M, R = expected
    np.testing.assert_allclose(res_rot.contact, c, rtol=0, atol=scale_c)
    np.testing.assert_allclose(res_rot.tip_force, F, rtol=0, atol=scale_w)
    np.testing.assert_allclose(res_rot.tip_moment, M, rtol=0, atol=scale_w * 0.1)
    np.testing.assert_allclose(res_rot.tip_frame, R, rtol=0, atol=1e-10)


@pytest.mark.parametrize("turns", [1, 2])
def test_rotation_by_120_deg_with_chamber_relabelling(stiff_flop, stiff_flop_variant, turns):
    """The section (docs/model.md §3: pairs at 90°, -30°, -150°) maps onto itself under a rotation
    Q = Rz(120°) about the backbone; pair 2 goes to pair 1's place, 3 to 2's, 1 to 3's. So
    the rotated set-up — gravity Q g, base reading (Q F_b, Q M_b), pressures (p2, p3, p1) —
    is a state of the same robot, and every output rotates: c → Q c, F_t → Q F_t,
    M_t → Q M_t, R(l_m) → Q R Q^T."""
    rng = np.random.default_rng(7 + turns)
    g = np.array([1.5, -2.0, 9.5])
    Q = rot_z(turns * 2 * math.pi / 3)
    W, P = _random_inputs(rng, 12, stiff_flop)
    a = estimate(stiff_flop_variant({"environment": {"gravity": list(g)}}), W, P, **TIGHT)
    Wq = np.column_stack([W[:, :3] @ Q.T, W[:, 3:] @ Q.T])
    Pq = np.roll(P, -turns, axis=1)  # turns=1: (p2, p3, p1)
    b = estimate(stiff_flop_variant({"environment": {"gravity": list(Q @ g)}}), Wq, Pq, **TIGHT)
    assert np.all(a.ok) and np.all(b.ok)
    _compare(b, _transform(a, Q))
    # and the relabelling is needed: without it the answer is different
    wrong = estimate(stiff_flop_variant({"environment": {"gravity": list(Q @ g)}}), Wq, P, **TIGHT)
    assert np.abs(wrong.contact - a.contact @ Q.T).max() > 1e-4


def test_mirror_symmetry_about_yz_plane(stiff_flop, stiff_flop_variant):
    """The section is symmetric under x → -x (pair 1 straddles +y; pairs 2 and 3 swap). With
    Q = diag(-1, 1, 1): forces and points map by Q, moments (pseudovectors) by det(Q) Q, and
    pressures (p1, p3, p2). Checks the chamber ordering and the sign of tau_p."""
    rng = np.random.default_rng(3)
    g = np.array([1.5, -2.0, 9.5])
    Q = np.diag([-1.0, 1.0, 1.0])
    W, P = _random_inputs(rng, 12, stiff_flop)
    a = estimate(stiff_flop_variant({"environment": {"gravity": list(g)}}), W, P, **TIGHT)
    Wq = np.column_stack([W[:, :3] @ Q.T, -(W[:, 3:] @ Q.T)])
    b = estimate(stiff_flop_variant({"environment": {"gravity": list(Q @ g)}}), Wq, P[:, [0, 2, 1]], **TIGHT)
    assert np.all(a.ok) and np.all(b.ok)
    _compare(b, _transform(a, Q, pseudo=-1.0))


@pytest.mark.parametrize("angle_deg", [37.0, 120.0, 251.0])
def test_isotropic_plain_rod_any_rotation_about_axis(plain_rod, angle_deg):
    """A plain rod with a circular section is isotropic about its axis: any rotation Q about
    z of gravity and base reading rotates every output (c, F_t, M_t by Q, R by Q R Q^T)."""
    rng = np.random.default_rng(int(angle_deg))
    g = np.array([2.0, 1.0, 9.0])
    mk = lambda gv: plain_rod(0.06, 0.01, 2e5, inner=0.003, gravity=gv)  # noqa: E731
    rod = robot_density(mk(g))
    Q = rot_z(math.radians(angle_deg))
    W = np.column_stack([rng.uniform(-0.3, 0.3, (8, 3)), rng.uniform(-0.01, 0.01, (8, 3))])
    a = estimate(rod, W, np.zeros((8, 3)), **TIGHT)
    b = estimate(robot_density(mk(Q @ g)), np.column_stack([W[:, :3] @ Q.T, W[:, 3:] @ Q.T]),
                 np.zeros((8, 3)), **TIGHT)
    assert np.all(a.ok) and np.all(b.ok)
    _compare(b, _transform(a, Q))


def robot_density(rod):
    """The plain rod with silicone density, so that gravity acts on it."""
    from palpate.config import robot_from_dict

    d = rod.model_dump()
    d["module"]["density"] = 1070.0
    return robot_from_dict(d)
