"""The embedded nodule (docs/simulator.md §2.2): limits, equilibrium, conservativeness,
smoothness, nodules elsewhere, and the calibration against the paper at small size."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from palpate.config import validate_config
from palpate.sim.contact import DIMITRIADIS_BONDED, DIMITRIADIS_SLIP, ContactLaw, normal_force
from palpate.sim.nodule import embedded_nut_batch, equivalent_radius, hexagon_weight, support_stiffness
from palpate.sim.phantom import PhantomConfig, load_phantom
from palpate.sim.truth import probe_maps

PH = load_phantom()
H = PH.setup.surface_height
RS = 0.005
E = PH.tissue.youngs_modulus
T_BLOCK = PH.tissue.size[2]
RIN = PH.nodule.inradius


def _phantom(**nodule):
    d = PH.to_dict()
    d["nodule"].update(nodule)
    d["contact"]["friction"] = 0.0
    return validate_config(PhantomConfig, d)


def _nut(delta, qy, *, kh, kz, t_nut=0.002, coeffs=DIMITRIADIS_BONDED, qx=0.0):
    return embedded_nut_batch(delta, qx, qy, inradius=RIN, rotation=0.0, edge_width=0.0015,
                              lateral_stiffness=kh, vertical_stiffness=kz, nut_depth=t_nut,
                              block_thickness=T_BLOCK, sphere_radius=RS, youngs_modulus=E,
                              coefficients=np.concatenate([coeffs, DIMITRIADIS_BONDED]))


def _over_nut(ph, depth_below_plane, dy=0.0):
    law = ContactLaw.from_phantom(ph, RS)
    c = np.array([ph.nodule.centre[0], 0.0, H + depth_below_plane])
    return law.at(slider_y=ph.nodule.centre[1] + dy).evaluate(c, np.eye(3))


# ---------------------------------------------------------------- constants

def test_support_stiffness_is_the_flat_punch_and_mindlin():
    # Johnson (1985) §3.8: k_z = 2 a E*, E* = E/(1 - nu^2) = 4E/3 at nu = 1/2;
    # Mindlin (1949): k_h = 8 G a/(2 - nu), G = E/3 at nu = 1/2.
    a = equivalent_radius(0.0144)
    # hexagon of circumradius 7.2 mm: area 3 sqrt(3)/2 R^2 = 1.34688e-4 m^2
    assert math.pi * a * a == pytest.approx(1.5 * math.sqrt(3) * 0.0072**2, rel=1e-12)
    kh, kz = support_stiffness(0.0144, 55e3, 1.0, 1.0)
    assert kz == pytest.approx(2 * a * 4 * 55e3 / 3, rel=1e-12)
    assert kh == pytest.approx(8 * (55e3 / 3) * a / 1.5, rel=1e-12)
    kh2, kz2 = support_stiffness(0.0144, 55e3, 2.0, 3.0)
    assert (kh2, kz2) == pytest.approx((3 * kh, 2 * kz), rel=1e-12)


def test_slip_coefficients_follow_dimitriadis_general_form():
    # Dimitriadis et al. (2002) Eqs. 11-13: not bonded, alpha0 = -0.347 (3 - 2 nu)/(1 - nu),
    # beta0 = 0.056 (5 - 2 nu)/(1 - nu); bonded alpha0 = -(1.2876 - 1.4678 nu + 1.3442 nu^2)
    # /(1 - nu), beta0 = (0.6387 - 1.0277 nu + 1.5164 nu^2)/(1 - nu); nu = 1/2
    def series(a0, b0):
        pi = math.pi
        return (1.0, -2 * a0 / pi, 4 * a0**2 / pi**2,
                -8 / pi**3 * (a0**3 + 4 * pi**2 * b0 / 15),
                16 * a0 / pi**4 * (a0**3 + 3 * pi**2 * b0 / 5))
    nu = 0.5
    slip = series(-0.347 * (3 - 2 * nu) / (1 - nu), 0.056 * (5 - 2 * nu) / (1 - nu))
    bonded = series(-(1.2876 - 1.4678 * nu + 1.3442 * nu**2) / (1 - nu),
                    (0.6387 - 1.0277 * nu + 1.5164 * nu**2) / (1 - nu))
    assert np.allclose(DIMITRIADIS_SLIP, slip, atol=6e-4)
    # bonded: the general form reproduces the printed Eq. 12 to chi^3; its chi^4 term comes
    # out as -0.0975 against the printed +0.0975 (a 0.1 % effect at chi = 0.33; left as
    # printed, as the rest of the law)
    assert np.allclose(DIMITRIADIS_BONDED[:4], bonded[:4], atol=6e-4)
    assert abs(DIMITRIADIS_BONDED[4]) == pytest.approx(abs(bonded[4]), abs=6e-4)


# ---------------------------------------------------------------- limits

def test_rigid_support_gives_back_the_thin_layer_law():
    d, qy = np.full(5, 1.2e-3), np.array([-9e-3, -6e-3, -3e-3, 0.0, 4e-3])
    stiff = _nut(d, qy, kh=1e12, kz=1e12)
    fixed = _nut(d, qy, kh=math.inf, kz=math.inf)
    assert np.allclose(stiff[:, :5], fixed[:, :5], rtol=1e-6, atol=1e-12)
    # fixed nut on its axis: the excess is exactly the layer law's over the block's
    ref = normal_force(1.2e-3, 0.002, RS, E) - normal_force(1.2e-3, T_BLOCK, RS, E)
    assert fixed[3, 1] == pytest.approx(hexagon_weight(0.0, 0.0, RIN, 0.0, 0.0015)[0] * ref,
                                        rel=1e-12)
    # and through the phantom: huge support factors = the rigid-floor model
    a = _over_nut(_phantom(vertical_support_factor=1e9, lateral_support_factor=1e9,
                           interface="bonded"), 1.2e-3, dy=-5e-3)
    b = _over_nut(_phantom(model="rigid_floor", interface="bonded"), 1.2e-3, dy=-5e-3)
    assert np.allclose(a.wrench, b.wrench, rtol=1e-6, atol=1e-9)
    assert a.normal_force == pytest.approx(b.normal_force, rel=1e-6)


def test_deep_nodule_changes_nothing():
    # a thick block (0.3 m) so that the nut can lie deep; the plain block is the reference
    def ph(**nodule):
        d = PH.to_dict()
        d["nodule"].update(nodule)
        d["contact"]["friction"] = 0.0
        d["tissue"]["size"] = [0.08, 0.14, 0.3]
        return validate_config(PhantomConfig, d)

    plain = _over_nut(ph(enabled=False), 1.5e-3)
    excess = []
    for depth in (0.002, 0.005, 0.02, 0.08, 0.25):
        s = _over_nut(ph(depth=depth), 1.5e-3)
        excess.append(s.normal_force / plain.normal_force - 1.0)
    assert all(a > b for a, b in zip(excess, excess[1:], strict=False))  # monotone
    assert excess[0] > 0.5
    assert abs(excess[-1]) < 2e-3
    # and in the kernel itself: a layer over the nut as thick as the block adds nothing
    out = _nut(np.array([1.5e-3]), 0.0, kh=640.0, kz=960.0, t_nut=T_BLOCK)
    assert abs(out[0, 1]) < 1e-15 and abs(out[0, 7]) < 1e-18


def test_soft_support_lets_the_nut_sink_and_slide_back():
    kh, kz = support_stiffness(0.0144, E, 1.0, 1.0)
    d = np.full(3, 1.5e-3)
    out = _nut(d, np.array([0.0, -6e-3, 6e-3]), kh=kh, kz=kz)
    # on the axis it sinks and does not slide; the equilibrium k_z u_z = w dF holds
    assert out[0, 7] > 1e-4 and abs(out[0, 6]) < 1e-12
    assert kz * out[0, 7] == pytest.approx(out[0, 1], rel=1e-9)
    # at the leading edge (sphere at -6 mm) the nut is pushed along +y, ahead of the
    # probe; at the trailing edge along -y; equilibrium k_h u_h = dW grad w
    assert out[1, 6] > 1e-5 and out[2, 6] < -1e-5
    assert kh * out[1, 6] == pytest.approx(out[1, 3], rel=1e-9)
    # a softer support carries less force than the fixed nut
    fixed = _nut(d, np.array([0.0, -6e-3, 6e-3]), kh=math.inf, kz=math.inf)
    assert np.all(out[:, 1] < fixed[:, 1])


# ---------------------------------------------------------------- energy and smoothness

def test_force_is_the_derivative_of_the_energy_along_a_press():
    ph = _phantom()
    for dy in (0.0, -5.5e-3):
        F = lambda z, dy=dy: _over_nut(ph, z, dy).normal_force  # noqa: E731
        for depth in (5e-4, 1.5e-3, 2.5e-3):
            U = _over_nut(ph, depth, dy).energy
            # from above the surface (the hump lifts it by up to 0.1 mm here): U = 0 there
            z0 = -5e-4
            assert _over_nut(ph, z0, dy).energy == 0.0
            ref, _ = quad(F, z0, depth, epsabs=0, epsrel=1e-10, limit=200)
            assert U == pytest.approx(ref, rel=1e-7)
            h = 1e-8
            fd = (F(depth + h) - F(depth - h)) / (2 * h)
            assert _over_nut(ph, depth, dy).normal_stiffness == pytest.approx(fd, rel=1e-5)


def test_embedded_law_is_c1_across_the_nut():
    """The force and its tangent stiffness change smoothly along a pass over the nut."""
    law = ContactLaw.from_phantom(_phantom(), RS)
    ys = PH.nodule.centre[1] + np.linspace(-0.012, 0.012, 2401)  # 10 um steps
    c = np.array([0.0, 0.0, H + 1.5e-3])
    F = np.array([law.at(slider_y=y)(c, np.eye(3))[:3] for y in ys])
    K = np.array([law.at(slider_y=y).evaluate(c, np.eye(3)).normal_stiffness for y in ys])
    step = ys[1] - ys[0]
    dF = np.abs(np.diff(F, axis=0)) / step
    dK = np.abs(np.diff(K))
    # the largest gradient of the force (N/m) stays below a few tissue stiffnesses, and
    # the tangent stiffness moves by < 1 % of its range per 10 um step: no jumps
    assert dF.max() < 5e3
    assert dK.max() < 0.01 * (K.max() - K.min())


# ---------------------------------------------------------------- nodules elsewhere

@pytest.mark.parametrize("centre, depth, rotation", [
    ((0.012, 0.075), 0.001, 0.0), ((-0.02, 0.12), 0.003, 17.0), ((0.0, 0.1), 0.004, 30.0)])
def test_nodule_elsewhere_is_found_where_it_is(centre, depth, rotation):
    d = PH.to_dict()
    d["nodule"].update(centre=list(centre), depth=depth, rotation=rotation)
    d["surface"]["bumps"] = []
    d["rigid_probe"]["indentations"] = [0.0008]
    ph = validate_config(PhantomConfig, d)
    y = centre[1] + np.linspace(-0.03, 0.03, 241)
    m = probe_maps(ph, np.full_like(y, centre[0]), y, 0.0008)
    kz = m["kz"]
    soft = np.abs(y - centre[1]) > 0.015
    assert abs(y[np.argmax(kz)] - centre[1]) < 0.004
    assert kz.max() > 1.3 * np.median(kz[soft])
    # the nut sinks under the probe, more the shallower it lies
    s = _over_nut(ph, 0.0008)
    assert s.nodule_displacement[2] > 0.0


def test_nodule_model_keys_are_validated():
    from palpate.config import ConfigError

    for key, bad in (("model", "floating"), ("interface", "glued"),
                     ("vertical_support_factor", 0.0), ("lateral_support_factor", -1.0)):
        d = PH.to_dict()
        d["nodule"][key] = bad
        with pytest.raises(ConfigError, match=f"nodule.{key}"):
            validate_config(PhantomConfig, d, "ph.toml")
    assert PH.nodule.model == "embedded"


# ---------------------------------------------------------------- calibration, small size

def test_rigid_probe_rises_as_in_the_paper(tmp_path):
    """docs/simulator.md §2.5 at small size: the rigid probe (scenario IV, 1 repeat, 1 pass,
    ideal sensors) sees k_z and k_y rise within ±30 % of the paper's ≈ +100 % (§III, Fig. 9),
    where the nut fixed on a rigid floor gives several hundred percent."""
    from palpate.app.simulate import simulate_experiment
    from palpate.estimation import estimate_manifest
    from palpate.imaging import ImagingSettings, paper_comparison, process_runs

    s = ImagingSettings(stiffness={"contact_point": "sphere", "surface_exponent": 1.5})

    def rises(ph, name):
        simulate_experiment(tmp_path / name, scenarios=("IV",), repeats=1, passes=1, seed=0,
                            phantom=ph, progress=False, noise=False)
        runs, _, warns = estimate_manifest(tmp_path / name / "manifest.json", s.for_estimation)
        core = process_runs(runs, s, surface_height=H, true_nodule=tuple(ph.nodule.centre),
                            warnings=warns)
        return paper_comparison(core)

    pc = rises(PH, "embedded")
    assert 70.0 <= pc.rigid_kz_rise_pct <= 130.0
    assert 70.0 <= pc.rigid_ky_rise_pct <= 130.0
    fixed = validate_config(PhantomConfig, {**PH.to_dict(), "nodule": {**PH.to_dict()["nodule"],
                                                          "model": "rigid_floor"}})
    assert rises(fixed, "fixed").rigid_kz_rise_pct > 200.0
