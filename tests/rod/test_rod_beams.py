"""Classical beam solutions on a plain rod (cantilever, end moment, torsion, elastica).

A plain rod: no chambers, no caps, no rigid parts, no gravity (docs/model.md §3 with
a_p = 0, §7 with l_b = l_t = 0). The base sits at the sensor origin, so the contact
point is the module tip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from palpate.rod import Status, estimate, solve

TIGHT = dict(rtol=1e-12, atol=1e-15)


def rodrigues(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


# ---------------------------------------------------------------------------------------
# (a) small-deflection cantilever
# ---------------------------------------------------------------------------------------

# Timoshenko & Gere, *Mechanics of Materials*, cantilever with an end load:
#   Euler-Bernoulli  delta = F L^3 / (3 E I),  tip slope theta = F L^2 / (2 E I);
#   with shear (Timoshenko beam, shear stiffness k G A):  delta += F L / (k G A).
# The model's shear stiffness is G* a_m (docs/model.md §3: K_v = diag(G a, G a, E a)), i.e. a
# shear coefficient k = 1. The rod is kept only moderately slender (r/L = 0.05) so
# that the shear term (relative size 3 E I / (G A L^2) = 9/4 (r/L)^2 = 5.6e-3 at G = E/3)
# is far above the tolerance, and the load small (alpha = F L^2/EI = 1e-3). The
# geometric nonlinearity is then -(4/35) alpha^2 = -1.1e-7 relative (elastica series
# delta/L = alpha/3 - 4 alpha^3/105 + ...); rather than absorb it into the tolerance, the
# expected value carries the factor elastica(alpha) / (alpha/3) from the independent
# scipy elastica of test (c), and the tolerance is 1e-8 relative. What is left is the
# coupling of shear/extension with the nonlinearity, O(alpha^2 (r/L)^2) ~ 1e-9.

L_A, R_A, ALPHA_A = 0.1, 0.005, 1e-3
I_A = math.pi * R_A**4 / 4
A_A = math.pi * R_A**2
E_A = 10.0 / I_A  # E I = 10 N m^2, so that F = alpha E I / L^2 = 1 N
F_A = ALPHA_A * E_A * I_A / L_A**2


@pytest.mark.parametrize("hyperelastic", [True, False])
@pytest.mark.parametrize("direction_deg", [0.0, 30.0, 135.0])
@pytest.mark.parametrize("shear", ["G=E/3", "G=1e6 E"])
def test_small_deflection_cantilever(plain_rod, hyperelastic, direction_deg, shear):
    """Tip deflection F L^3/(3EI) + F L/(G A) and tip slope F L^2/(2EI) (Timoshenko & Gere)."""
    G = E_A / 3 if shear == "G=E/3" else 1e6 * E_A
    rod = plain_rod(L_A, R_A, E_A, G=G, hyperelastic=hyperelastic)
    b = math.radians(direction_deg)
    e = np.array([math.cos(b), math.sin(b), 0.0])
    res = solve(rod, np.zeros(3), np.concatenate([F_A * e, np.zeros(3)]), **TIGHT)
    assert res.converged and res.status == Status.OK
    c = res.contact
    delta_eb = F_A * L_A**3 / (3 * E_A * I_A)
    nonlinear = elastica_tip(ALPHA_A)[0] / (ALPHA_A / 3)
    delta = (delta_eb + F_A * L_A / (G * A_A)) * nonlinear
    d_along = c @ e
    assert abs(d_along - delta) <= 1e-8 * delta, (d_along, delta)
    # no out-of-plane motion
    assert abs(c @ np.array([-e[1], e[0], 0.0])) <= 1e-12 * L_A
    # tip slope: sin(theta) = d3 . e, theta = F L^2 / (2 E I) (no shear term for an end load)
    theta = F_A * L_A**2 / (2 * E_A * I_A)
    d3 = res.tip_frame[:, 2]
    assert abs(math.asin(d3 @ e) - theta) <= 1e-6 * theta
    if shear == "G=E/3":
        # the shear term is really there: Euler-Bernoulli alone is off by 9/4 (r/L)^2
        assert abs(d_along - delta_eb) / delta_eb > 5e-3


# ---------------------------------------------------------------------------------------
# (b) pure end moment → exact circular arc
# ---------------------------------------------------------------------------------------

# Euler–Bernoulli (and Kirchhoff/Cosserat): a rod under a pure end moment M has
# constant internal moment, curvature kappa = M/(E I) and bends into a circular arc
# (e.g. Antman, *Nonlinear Problems of Elasticity*, §4.1; Timoshenko & Gere, pure
# bending). With n = 0 the stretch equation (docs/model.md §4) gives lambda = 1 exactly,
# so with hyperelastic = true the radii are unchanged and the arc is the same as
# with hyperelastic = false. A tube (inner radius > 0) checks I = pi/4 (r2^4 - r1^4).

L_B, R2_B, R1_B, E_B = 0.1, 0.01, 0.004, 1e5
I_B = math.pi / 4 * (R2_B**4 - R1_B**4)


@pytest.mark.parametrize("hyperelastic", [True, False])
@pytest.mark.parametrize("turn", [0.25, 0.75, 1.5])  # kappa L / pi
@pytest.mark.parametrize("beta_deg", [0.0, 90.0, 200.0])  # direction of M in the x-y plane
def test_pure_end_moment_circular_arc(plain_rod, hyperelastic, turn, beta_deg):
    rod = plain_rod(L_B, R2_B, E_B, inner=R1_B, hyperelastic=hyperelastic)
    kappa = turn * math.pi / L_B
    b = math.radians(beta_deg)
    e = np.array([math.cos(b), math.sin(b), 0.0])  # moment axis
    M = kappa * E_B * I_B * e
    # no force, no gravity: n = 0 everywhere, m = M_b, and the tip load is (0, M_b)
    wb = np.concatenate([np.zeros(3), M])
    res = estimate(rod, wb, np.zeros(3), shape_points=41, **TIGHT)
    assert res.status[0] == Status.OK
    s = res.shape_s
    # rotation about e by kappa s: rho(s) = [sin(ks) e3 + (1 - cos(ks)) (e x e3)] / k
    e3 = np.array([0.0, 0.0, 1.0])
    arc = (np.sin(kappa * s)[:, None] * e3 + (1 - np.cos(kappa * s))[:, None] * np.cross(e, e3)) / kappa
    err = np.abs(res.shape[0] - arc).max()
    assert err <= 1e-9 * L_B, err
    np.testing.assert_allclose(res.contact[0], arc[-1], rtol=0, atol=1e-9 * L_B)
    np.testing.assert_allclose(res.tip_frame[0], rodrigues(e, kappa * L_B), rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.tip_wrench[0], wb, rtol=0, atol=1e-12 * np.abs(M).max())


def test_pure_torsion_twist_angle(plain_rod):
    """A pure twisting moment T: the rod stays straight and twists by T L / (G J),
    J = J1 + J2 = pi/2 (r2^4 - r1^4) (docs/model.md §3, K_u3 = G J3; Saint-Venant torsion of a tube)."""
    rod = plain_rod(L_B, R2_B, E_B, inner=R1_B)
    G = E_B / 3
    J = math.pi / 2 * (R2_B**4 - R1_B**4)
    phi = 1.3
    T = phi * G * J / L_B
    res = estimate(rod, [0, 0, 0, 0, 0, T], np.zeros(3), **TIGHT)
    np.testing.assert_allclose(res.contact[0], [0, 0, L_B], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.tip_frame[0], rodrigues([0, 0, 1], phi), rtol=0, atol=1e-10)


# ---------------------------------------------------------------------------------------
# (c) large-deflection cantilever: Bisshopp & Drucker (1945)
# ---------------------------------------------------------------------------------------

# K. E. Bisshopp and D. C. Drucker, "Large deflection of cantilever beams",
# Quart. Appl. Math. 3 (1945) 272–275: inextensible, unshearable (Euler) elastica
# with a dead end load P perpendicular to the undeformed axis, alpha = P L^2 / (E I).
# The pairs below are (tip deflection from the axis, horizontal
# shortening) / L: the deflection is the larger one (linear theory gives alpha/3,
# 0.333 and 0.667, which the nonlinear values undercut), the shortening the smaller.
BISSHOPP_DRUCKER = {1.0: (0.30172, 0.05643), 2.0: (0.49346, 0.16064)}
#: the table has 5 decimals: its own rounding error is up to half a unit
TABLE_ROUNDING = 5e-6


def elastica_tip(alpha):
    """Independent reference: the Euler elastica by shooting (scipy DOP853, tol 1e-13).

    theta(s) from the axis, x' = sin theta, z' = cos theta, EI theta'' = -P cos theta,
    theta(0) = 0, theta'(1) = 0 (free end), s in [0, 1].
    """

    def f(s, y):
        return [math.sin(y[2]), math.cos(y[2]), y[3], -alpha * math.cos(y[2])]

    def run(k0):
        sol = solve_ivp(f, (0.0, 1.0), [0.0, 0.0, 0.0, k0], method="DOP853", rtol=1e-13, atol=1e-14)
        return sol.y[:, -1]

    k0 = brentq(lambda k: run(k)[3], 0.0, alpha, xtol=1e-15)
    y = run(k0)
    return y[0], 1.0 - y[1]


def model_tip(plain_rod, alpha, eps, hyperelastic=True):
    """Tip (deflection, shortening)/L of a plain rod of slenderness r/L = eps, E I = 1,
    default G = E/3, under a dead tip load P = alpha along +x (solved by shooting)."""
    L = 1.0
    r = eps * L
    E = 1.0 / (math.pi * r**4 / 4)
    rod = plain_rod(L, r, E, hyperelastic=hyperelastic)
    res = solve(rod, np.zeros(3), [alpha, 0, 0, 0, 0, 0], **TIGHT)
    assert res.converged, Status.describe(res.status)
    c = res.contact
    assert abs(c[1]) <= 1e-12
    return c[0] / L, 1.0 - c[2] / L


@pytest.mark.parametrize("alpha", sorted(BISSHOPP_DRUCKER))
def test_elastica_reference_matches_bisshopp_drucker(alpha):
    """The independent scipy elastica reproduces the table (so the component reading is right)."""
    dx, dz = elastica_tip(alpha)
    ref = BISSHOPP_DRUCKER[alpha]
    assert abs(dx - ref[0]) <= TABLE_ROUNDING and abs(dz - ref[1]) <= TABLE_ROUNDING


@pytest.mark.parametrize("hyperelastic", [True, False])
@pytest.mark.parametrize("alpha", sorted(BISSHOPP_DRUCKER))
def test_slenderness_residual_is_second_order(plain_rod, alpha, hyperelastic):
    """The model (shearable, extensible) tends to Euler's elastica as (r/L)^2.

    The deviation from the elastica comes from shear (G a) and extension (E a); both
    scale as I/(a L^2) ~ (r/L)^2. Fitted log-log slope over r/L = 0.02, 0.01, 0.005
    must be 2, and extrapolated to r/L = 3e-4 (the rod of the next test) the residual
    must be < 1e-6 L, i.e. well under the table's own rounding.
    """
    ex = np.array(elastica_tip(alpha))
    eps = np.array([0.02, 0.01, 0.005])
    dev = np.array([np.abs(np.array(model_tip(plain_rod, alpha, e, hyperelastic)) - ex) for e in eps])
    for k in range(2):
        slope = np.polyfit(np.log(eps), np.log(dev[:, k]), 1)[0]
        assert 1.95 <= slope <= 2.05, (k, slope, dev[:, k])
        C = dev[-1, k] / eps[-1] ** 2
        assert C * (3e-4) ** 2 < 1e-6, C


@pytest.mark.parametrize("hyperelastic", [True, False])
@pytest.mark.parametrize("alpha", sorted(BISSHOPP_DRUCKER))
def test_large_deflection_cantilever_bisshopp_drucker(plain_rod, alpha, hyperelastic):
    """Slender plain rod (r/L = 3e-4) under a dead tip load vs Bisshopp & Drucker (1945).

    Tolerance: the table's rounding (5e-6 L) + 1e-6 L for the slenderness residual
    (bounded by the previous test at < 1e-6 L; measured ~1e-7 L) and integration.
    """
    dx, dz = model_tip(plain_rod, alpha, 3e-4, hyperelastic)
    ref = BISSHOPP_DRUCKER[alpha]
    tol = TABLE_ROUNDING + 1e-6
    assert abs(dx - ref[0]) <= tol, (dx, ref[0])
    assert abs(dz - ref[1]) <= tol, (dz, ref[1])
