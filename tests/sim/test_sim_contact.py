"""Contact law of the twin: analytic values, conservativeness, continuity, signs."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.config import validate_config
from palpate.sim.contact import (
    ContactLaw,
    nodule_weight,
    normal_energy,
    normal_force,
    normal_stiffness,
    surface_height_map,
)
from palpate.sim.phantom import PhantomConfig, load_phantom

PH = load_phantom()
H = PH.setup.surface_height
RS = 0.005


def _phantom(**changes):
    d = PH.to_dict()
    for dotted, value in changes.items():
        table, key = dotted.split("__")
        d[table][key] = value
    return validate_config(PhantomConfig, d)


FRICTIONLESS = _phantom(contact__friction=0.0)
TIPVEL = _phantom(contact__tip_velocity=True)


def _frame(tilt_x=0.0, tilt_y=0.0):
    cx, sx, cy, sy = math.cos(tilt_x), math.sin(tilt_x), math.cos(tilt_y), math.sin(tilt_y)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return Rx @ Ry


# ---------------------------------------------------------------- analytic values

def test_hertz_limit_matches_johnson():
    # Johnson, Contact Mechanics (1985) Eq. 4.23: F = 4/3 E* R^1/2 delta^3/2,
    # E* = E/(1 - nu^2) = 4E/3 at nu = 1/2. E = 55 kPa, R = 5 mm, delta = 0.8 mm:
    # 16/9 * 55e3 * sqrt(5e-3 * 8e-4) * 8e-4 = 0.156444... N
    assert normal_force(8e-4, 0.03, RS, 55e3, thin_layer=False) == pytest.approx(
        0.15644444444444444, rel=1e-12)
    assert normal_force(1e-3, 0.03, RS, 55e3, thin_layer=False) == pytest.approx(
        0.21863775779997943, rel=1e-12)


def test_thin_layer_correction_at_chi_one():
    # Dimitriadis et al. 2002 Eq. 12 (bonded): at chi = sqrt(R delta)/t = 1 the factor
    # is 1 + 1.133 + 1.283 + 0.769 + 0.0975 = 4.2825. R = 5 mm, delta = 0.8 mm, t = 2 mm.
    f = normal_force(8e-4, 2e-3, RS, 55e3)
    assert f == pytest.approx(0.15644444444444444 * 4.2825, rel=1e-12)


def test_no_force_without_indentation():
    assert normal_force(0.0, 0.03, RS, 55e3) == 0.0
    assert normal_force(-1e-3, 0.03, RS, 55e3) == 0.0
    law = ContactLaw.from_phantom(PH, RS).at()
    assert np.all(law(np.array([0.0, 0.0, H - 1e-4]), np.eye(3)) == 0.0)


def test_energy_is_integral_of_force_and_stiffness_its_derivative():
    from scipy.integrate import quad

    for t in (0.03, 0.002):
        for d in (2e-4, 1e-3, 2.5e-3):
            W = normal_energy(d, t, RS, 55e3)
            ref, _ = quad(lambda x, t=t: normal_force(x, t, RS, 55e3), 0.0, d, epsabs=0, epsrel=1e-12)
            assert W == pytest.approx(ref, rel=1e-9)
            h = d * 1e-6
            fd = (normal_force(d + h, t, RS, 55e3) - normal_force(d - h, t, RS, 55e3)) / (2 * h)
            assert normal_stiffness(d, t, RS, 55e3) == pytest.approx(fd, rel=1e-6)


def test_flat_tissue_gives_the_layer_force():
    # far from the nut and the bump, a vertical sphere pressed d: F = (0, -mu F_n, -F_n)
    law = ContactLaw.from_phantom(PH, RS).at(slider_y=0.0)
    d = 1.2e-3
    w = law(np.array([0.0, 0.0, H + d]), np.eye(3))
    fn = normal_force(d, PH.tissue.size[2], RS, PH.tissue.youngs_modulus)
    assert w[2] == pytest.approx(-fn, rel=1e-12)
    assert w[1] == pytest.approx(-PH.contact.friction * fn, rel=1e-9)
    assert abs(w[0]) < 1e-15
    # friction acts at the contact spot, which is the contact point for a vertical
    # tip on flat tissue: no moment about c
    assert np.allclose(w[3:], 0.0, atol=1e-15)


# ---------------------------------------------------------------- friction

def test_friction_sign_phantom_moving_minus_y_drags_probe_minus_y():
    # The phantom slides along -y under a still probe: the probe slips along +y on the
    # tissue, so friction on the probe points along -y.
    law = ContactLaw.from_phantom(PH, RS)
    c = np.array([0.0, 0.0, H + 1e-3])
    w = law.at(tissue_velocity=(0.0, -0.007, 0.0))(c, np.eye(3))
    assert w[1] < 0
    w_rev = law.at(tissue_velocity=(0.0, +0.007, 0.0))(c, np.eye(3))
    assert w_rev[1] == pytest.approx(-w[1], rel=1e-12)
    w_x = law.at(tissue_velocity=(-0.007, 0.0, 0.0))(c, np.eye(3))
    assert w_x[0] < 0 and abs(w_x[1]) < 1e-15


def test_friction_vanishes_at_zero_slip_and_saturates_at_sliding():
    law = ContactLaw.from_phantom(PH, RS)
    c = np.array([0.0, 0.0, H + 1e-3])
    fn = -law.at()(c, np.eye(3))[2]
    assert abs(law.at(tissue_velocity=(0, 0, 0))(c, np.eye(3))[1]) < 1e-15 * fn
    # with tip_velocity on, a tip moving with the tissue does not slip either; with it
    # off (the default) the slip is the sliding alone
    dt = 0.02
    prev = c - np.array([0.0, -0.007, 0.0]) * dt
    w = ContactLaw.from_phantom(TIPVEL, RS).at(previous_contact=prev, dt=dt)(c, np.eye(3))
    assert abs(w[1]) < 1e-12 * fn
    w = law.at(previous_contact=prev, dt=dt)(c, np.eye(3))
    assert w[1] == pytest.approx(-PH.contact.friction * fn, rel=1e-11)
    # slip of v_eps: tanh(1) of the Coulomb value
    veps = PH.contact.slip_velocity_scale
    w = law.at(tissue_velocity=(0, -veps, 0))(c, np.eye(3))
    assert w[1] == pytest.approx(-PH.contact.friction * fn * math.tanh(1.0), rel=1e-12)
    # steady sliding at V_y = 14 v_eps: Coulomb to 1e-11
    assert law.at()(c, np.eye(3))[1] == pytest.approx(-PH.contact.friction * fn, rel=1e-11)


def test_lateral_tip_motion_is_resisted():
    # a tip creeping along +x while the phantom slides: friction gets a -x component
    law = ContactLaw.from_phantom(TIPVEL, RS)
    c = np.array([0.0, 0.0, H + 1e-3])
    prev = c - np.array([1e-5, 0.0, 0.0])
    w = law.at(previous_contact=prev, dt=0.02)(c, np.eye(3))
    assert w[0] < 0


# ---------------------------------------------------------------- nodule, surface

def test_nodule_raises_the_normal_force_over_the_nut_only():
    # the rigid-floor law: over the nut the bonded layer law of thickness = nut depth
    law = ContactLaw.from_phantom(_phantom(nodule__model="rigid_floor", nodule__interface="bonded",
                                           nodule__edge_width=0.0015), RS)
    c = np.array([0.0, 0.0, H + 1e-3])
    ny = PH.nodule.centre[1]
    flat = law.at(slider_y=0.02).evaluate(c, np.eye(3))
    over = law.at(slider_y=ny).evaluate(c, np.eye(3))
    t_n = PH.nodule.depth
    assert over.nodule_weight > 0.99
    assert flat.nodule_weight < 1e-12
    assert over.normal_force > 3 * flat.normal_force
    assert over.normal_force == pytest.approx(
        normal_force(1e-3, t_n, RS, PH.tissue.youngs_modulus), rel=0.01)


def test_nodule_weight_shape():
    n = PH.nodule
    cx, cy = n.centre
    w = nodule_weight(PH, [cx, cx, cx + n.inradius, cx + 0.03], [cy, cy + n.circumradius, cy, cy])
    # at the axis: six slabs, each sigma(r_in / edge_width)
    assert w[0, 0] == pytest.approx((0.5 * (1 + math.tanh(n.inradius / n.edge_width))) ** 6,
                                    rel=1e-12)
    assert w[0, 0] > 0.98
    # at the boundary (a corner or the middle of a flat side) the weight is about half
    assert 0.2 < w[1, 0] < 0.6
    assert 0.4 < w[2, 0] < 0.6
    assert w[3, 0] < 1e-12
    # the gradient points into the nut
    assert w[2, 1] < 0


def test_surface_map_has_the_hump_before_the_nodule():
    b = PH.surface.bumps[0]
    e = surface_height_map(PH, [b.x_t, 0.0], [b.y_t, 0.01])
    assert e[0] == pytest.approx(-b.height)
    assert abs(e[1]) < 1e-12
    assert b.y_t < PH.nodule.centre[1]


def test_slope_and_stiffness_gradient_push_the_probe_back():
    # frictionless: on the rising flank of the hump and just before the nut edge the
    # tangential force on the probe points along -y (against its motion over the tissue)
    no_nut = validate_config(PhantomConfig, {**FRICTIONLESS.to_dict(), "nodule": {"enabled": False}})
    law = ContactLaw.from_phantom(no_nut, RS)
    b = PH.surface.bumps[0]
    c = np.array([0.0, 0.0, H + 1e-3])
    w = law.at(slider_y=b.y_t - b.width)(c, np.eye(3))
    assert w[1] < 0
    w = law.at(slider_y=b.y_t + b.width)(c, np.eye(3))
    assert w[1] > 0
    edge = PH.nodule.centre[1] - PH.nodule.circumradius
    no_bump = validate_config(PhantomConfig, {**FRICTIONLESS.to_dict(), "surface": {"bumps": []}})
    law = ContactLaw.from_phantom(no_bump, RS)
    w = law.at(slider_y=edge - 1e-3)(c, np.eye(3))
    assert w[1] < 0


# ---------------------------------------------------------------- properties

points = st.tuples(
    st.floats(-0.012, 0.012),              # x
    st.floats(0.045, 0.085),               # s_y + y: across the hump and the nut
    st.floats(-2e-4, 2.5e-3),              # depth of c below the plane
    st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),  # tip tilt [rad]
)


@settings(max_examples=60, deadline=None)
@given(points)
def test_frictionless_law_is_conservative(p):
    """Without friction F = -grad_c U and the force passes through the sphere centre."""
    x, y, d, ax, ay = p
    R = _frame(ax, ay)
    law = ContactLaw.from_phantom(FRICTIONLESS, RS).at(slider_y=y)
    c = np.array([x, 0.0, H + d])
    F = law(c, R)
    h = 1e-9
    grad = np.empty(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        grad[k] = (law.potential(c + e, R) - law.potential(c - e, R)) / (2 * h)
    # floor: a central difference straddling the onset delta = 0 errs by ~F(h) ~ 1e-9 N
    scale = max(np.abs(F[:3]).max(), 1e-2)
    assert np.allclose(F[:3], -grad, atol=1e-6 * scale, rtol=1e-5)
    o = c - RS * R[:, 2]
    assert np.allclose(F[3:], np.cross(o - c, F[:3]), atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(points, st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)))
def test_law_is_lipschitz_continuous(p, direction):
    """Small moves of c give small changes of the wrench, at the onset of contact, across
    the nut edges and the hump, with friction on and a moving tip."""
    x, y, d, ax, ay = p
    R = _frame(ax, ay)
    c = np.array([x, 0.0, H + d])
    law = ContactLaw.from_phantom(TIPVEL, RS).at(slider_y=y, previous_contact=c, dt=0.02)
    u = np.array(direction)
    if np.linalg.norm(u) < 1e-3:
        return
    u /= np.linalg.norm(u)
    eps = 1e-7
    dF = np.abs(law(c + eps * u, R) - law(c, R))
    # bound: tangent stiffness over the nut at 2.7 mm (< 2e4 N/m) plus friction's
    # tip-velocity term mu F_n / (V dt) (< 1e4 N/m); moments with lever < 1 cm
    assert dF[:3].max() <= 3e4 * eps
    assert dF[3:].max() <= 3e4 * eps * 0.01 + 1e-12


def test_conservative_work_around_a_loop_vanishes():
    # frictionless: the work of F along a closed loop through the nut edge is zero,
    # while friction makes the same loop dissipate
    def loop_work(ph):
        law = ContactLaw.from_phantom(ph, RS).at(slider_y=0.0)
        cy = PH.nodule.centre[1] - PH.nodule.circumradius
        th = np.linspace(0, 2 * np.pi, 4001)
        pts = np.stack([3e-3 * np.cos(th), cy + 3e-3 * np.sin(th),
                        H + 1.5e-3 + 5e-4 * np.sin(2 * th)], axis=1)
        F = np.array([law(q, np.eye(3))[:3] for q in pts])
        mid = 0.5 * (F[1:] + F[:-1])
        return np.sum(np.einsum("ij,ij->i", mid, np.diff(pts, axis=0)))

    scale = 1.0 * 3e-3  # ~N times the loop radius
    assert abs(loop_work(FRICTIONLESS)) < 1e-6 * scale
    assert loop_work(PH) < -1e-3 * scale
