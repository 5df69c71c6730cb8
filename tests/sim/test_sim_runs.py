"""Probing runs of the twin: physics checks on simulated runs (small, fast runs)."""

import math
import warnings

import numpy as np
import pytest
from simtest_util import modified

from palpate.rod import Status, estimate, tip_wrench_from_sensor
from palpate.sim.contact import ContactLaw, normal_force
from palpate.sim.runs import (
    RunSpec,
    SimulationWarning,
    approach_offset,
    pressure_schedule,
    simulate_continuum_run,
    simulate_rigid_run,
)
from palpate.units import ATM

WRENCH = ["fx", "fy", "fz", "mx", "my", "mz"]


def cspec(scenario="III", repeat=1, line_x=0.0, key=(7, 1, 0, 0)):
    return RunSpec(f"{scenario}-r{repeat}-x0.csv", scenario, repeat, "continuum", line_x, key)


def rspec(d=8e-4, line_x=0.0):
    return RunSpec("IV-r1-d0.8.csv", "IV", 1, "rigid", line_x, (9, 1, 0, 1), d)


def cols(res, prefix):
    return np.stack([res.columns[f"{prefix}{k}"] for k in WRENCH], axis=1)


def test_approach_and_pressure_schedule():
    t = np.linspace(0, 2, 201)
    a, da = approach_offset(t, 1.0, 0.012)
    assert a[0] == 0.012 and a[-1] == 0.0 and np.all(np.diff(a) <= 0)
    # C1: the rate starts and ends at zero and matches the finite difference
    assert da[0] == 0.0 and abs(da[100]) < 1e-12
    assert np.allclose(np.gradient(a, t)[5:95], da[5:95], rtol=2e-3, atol=1e-6)
    p0, ps = np.array([1.0, 2.0, 3.0]), np.array([0.0, 4.0, 3.0])
    assert np.all(pressure_schedule(5.0, p0, ps, None, 0.5) == p0)
    assert np.all(pressure_schedule(1.0, p0, ps, 1.0, 0.5) == p0)
    p = pressure_schedule(1.5, p0, ps, 1.0, 0.5)
    assert np.allclose(p, ps + (p0 - ps) * math.exp(-1.0))


def test_no_contact_reads_the_weight_and_estimates_no_tip_load(robot, short_phantom):
    # the tissue 0.2 m away: the probe hangs free. Scenario II bends the appendage, so the
    # base moment is not trivially zero, but the base force is the weight.
    ph = modified(short_phantom, setup__surface_height=0.2)
    with pytest.warns(SimulationWarning, match="never reached the tissue"):
        res = simulate_continuum_run(robot, ph, cspec("II"), noise=False)
    assert np.all(res.status == 0)
    base = cols(res, "base_")
    weight = robot.total_mass * np.array(robot.environment.gravity)
    assert np.allclose(base[:, :3], weight, rtol=0, atol=1e-9)
    assert np.all(np.abs(base[:, 3]) > 1e-4)  # bent: gravity has a lever arm
    P = np.stack([res.columns[f"p{j}"] for j in (1, 2, 3)], axis=1)
    est = estimate(robot, base, P)
    assert np.all(est.status == 0)
    assert np.abs(est.tip_wrench[:, :3]).max() <= 1e-9
    assert np.abs(est.tip_wrench[:, 3:]).max() <= 1e-10
    assert np.all(np.isnan(res.columns["true_kz"]))


def test_ideal_run_round_trip_through_the_estimator(robot, short_phantom):
    """The estimator fed the ideal base reading and pressures recovers the true tip load
    (<= 1e-6 N) and contact point (<= 1 um); the tip sensor maps back to the same load."""
    for scenario in ("I", "II", "III"):
        res = simulate_continuum_run(robot, short_phantom, cspec(scenario), noise=False)
        ok = res.status == 0
        assert ok.all()
        base = cols(res, "base_")
        P = np.stack([res.columns[f"p{j}"] for j in (1, 2, 3)], axis=1)
        est = estimate(robot, base, P)
        true_w = cols(res, "true_")
        true_c = np.stack([res.columns[f"true_p{k}"] for k in "xyz"], axis=1)
        assert np.abs(est.tip_wrench[:, :3] - true_w[:, :3]).max() <= 1e-6
        assert np.abs(est.tip_wrench[:, 3:] - true_w[:, 3:]).max() <= 1e-7
        assert np.abs(est.contact - true_c).max() <= 1e-6
        # sensor -> base frame multiplies by R R^T, which is I only to the integrator's
        # orthogonality drift of R(l_m) (~1e-8): bound the error by it
        back = tip_wrench_from_sensor(robot, est.tip_frame, cols(res, "tip_"))
        R = est.tip_frame
        orth = np.abs(np.einsum("nij,nkj->nik", R, R) - np.eye(3)).max(axis=(1, 2))
        scale = np.abs(true_w).max(axis=1) * 3 * (1 + robot.tip.length)
        assert np.all(np.abs(back - true_w).max(axis=1) <= orth * scale + 1e-15)
        # the run touched the tissue and pressed into it
        assert np.count_nonzero(true_w[:, 2] < -0.05) > 50


def test_true_load_is_the_contact_law_at_the_true_contact(robot, short_phantom):
    res = simulate_continuum_run(robot, short_phantom, cspec("III"), noise=False)
    law = ContactLaw.from_phantom(short_phantom, robot.tip.sphere_radius)
    # the no-contact samples of the approach and a contact sample at the end
    c = np.stack([res.columns[f"true_p{k}"] for k in "xyz"], axis=1)
    w = cols(res, "true_")
    k = len(c) - 1
    sy = res.columns["slider_y"][k]
    pass_x = res.info["pass_x"]
    est = estimate(robot, cols(res, "base_")[k:], np.stack(
        [res.columns[f"p{j}"] for j in (1, 2, 3)], axis=1)[k:])
    R = est.tip_frame[0]
    bound = law.at(slider_y=sy, pass_x=pass_x,
                   surface_offset=res.info["variation"]["surface_offset"])
    # friction uses the tip velocity; at the end of a settled flat run it is ~0
    assert np.allclose(bound(c[k], R), w[k], atol=1e-6)


def test_friction_drags_the_tip_along_minus_y(robot, short_phantom):
    res = simulate_continuum_run(robot, short_phantom, cspec("III"), noise=False)
    fy, fz = res.columns["true_fy"], res.columns["true_fz"]
    settled = res.columns["t"] > 2.0
    assert np.all(fz[settled] < -0.1)
    assert np.all(fy[settled] < 0)
    # on flat tissue the tangential load is mu times the normal load (tilt aside)
    mu = short_phantom.contact.friction
    assert np.allclose(fy[settled] / fz[settled], mu, rtol=0.05)
    # the rigid probe on flat tissue: exactly Coulomb
    r = simulate_rigid_run(short_phantom, rspec(), noise=False)
    touch = r.columns["true_fz"] < 0
    assert touch.sum() > 50
    assert np.allclose(r.columns["true_fy"][touch], mu * r.columns["true_fz"][touch],
                       rtol=1e-9)


def _peak_y(res):
    fz = np.where(res.status == 0, res.columns["true_fz"], np.nan)
    y_t = res.columns["true_py"] + res.columns["slider_y"]
    k = np.nanargmin(fz)
    return y_t[k], -fz[k], np.nanmedian(-fz[res.columns["t"] > 2.0])


def test_nodule_raises_the_peak_normal_force_over_the_nut(robot, phantom):
    ny, rc = phantom.nodule.centre[1], phantom.nodule.circumradius
    r = simulate_rigid_run(phantom, rspec(8e-4), noise=False)
    y, peak, flat = _peak_y(r)
    assert ny - rc < y < ny + rc
    # the embedded nut, calibrated to the paper's ~+100 % (docs/simulator.md §2.5); the
    # nut fixed on a rigid floor gives more than 3x
    assert 1.7 * flat < peak < 3 * flat
    fixed = modified(phantom, nodule__model="rigid_floor", nodule__interface="bonded",
                     nodule__edge_width=0.0015)
    y1, peak1, flat1 = _peak_y(simulate_rigid_run(fixed, rspec(8e-4), noise=False))
    assert peak1 > 3 * flat1 and peak1 > peak
    # without the nut the peak is the 0.4 mm hump's: 1.2 mm instead of 0.8 mm of
    # indentation of the 30 mm layer, at the top of the hump
    no_nut = modified(phantom, nodule__enabled=False)
    r0 = simulate_rigid_run(no_nut, rspec(8e-4), noise=False, variation=False)
    y0, peak0, flat0 = _peak_y(r0)
    b = phantom.surface.bumps[0]
    assert abs(y0 - b.y_t) < 2e-4
    t, E, rs = phantom.tissue.size[2], phantom.tissue.youngs_modulus, 0.005
    expect = normal_force(1.2e-3, t, rs, E) / normal_force(0.8e-3, t, rs, E)
    assert expect > 1.5**1.5  # Hertz, plus the layer correction growing with chi
    assert peak0 / flat0 == pytest.approx(expect, rel=1e-3)
    # over the nut's centre the force is ~1.65x the plain tissue's there (at 0.8 mm; the
    # map's +100 % peak lies nearer the hump, which alone raises the force as much at its top)
    def at_centre(res):
        y_t = res.columns["true_py"] + res.columns["slider_y"]
        return -res.columns["true_fz"][np.argmin(np.abs(y_t - ny))]
    assert at_centre(r) > 1.5 * at_centre(r0)

    res = simulate_continuum_run(robot, phantom, cspec("III"), noise=False)
    # at most a snap-through of ~0.1 s off the nut's trailing edge (docs/simulator.md §3),
    # marked with the solver's status
    bad = res.status != 0
    assert np.count_nonzero(bad) <= 5
    assert np.all(np.isnan(res.columns["true_fz"][bad]))
    y, peak, flat = _peak_y(res)
    assert ny - rc < y < ny + rc
    assert peak > 1.2 * flat


def test_failed_samples_are_marked_never_written_as_valid(robot, short_phantom):
    # settled pressures of 1.2 atm in every chamber: the section balloons and the
    # shooting fails once the transient passes the limit
    ph = modified(short_phantom, scenarios__X={"pressures_atm": [0.0, 0.0, 0.0],
                                              "settled_pressures_atm": [1.2, 1.2, 1.2]})
    res = simulate_continuum_run(robot, ph, cspec("X"), noise=True)
    bad = res.status != 0
    assert 0 < bad.sum() < len(bad)
    assert res.info["solver_failures"] == bad.sum() == res.info["invalid_samples"]
    assert set(np.unique(res.status[bad])) <= {int(s) for s in Status} - {0, 7}
    for name, col in res.columns.items():
        if name in ("t", "slider_y", "sim_status"):
            assert np.all(np.isfinite(col))
        else:
            assert np.all(np.isnan(col[bad])), name
    assert np.all(np.isfinite(res.columns["base_fz"][~bad]))


def test_saturation_marks_the_sample(robot, short_phantom):
    # a base sensor rated below the appendage's weight (~0.45 N) saturates everywhere
    base = short_phantom.sensors.base.model_dump()
    base["rated"] = [20.0, 20.0, 0.3, 1.0, 1.0, 1.0]
    ph = modified(short_phantom, sensors__base=base)
    # ... until the tissue carries part of it
    res = simulate_continuum_run(robot, ph, cspec("III"), noise=False)
    sat = res.status == int(Status.SATURATED)
    free = res.columns["t"] < res.info["contact_time"]
    assert np.all(sat[free]) and not np.all(sat)
    assert np.array_equal(sat, res.columns["base_fz"] == 0.3)
    assert np.all(np.abs(res.columns["base_fz"]) <= 0.3)
    assert res.info["saturated_samples"] == sat.sum() == res.info["invalid_samples"]


def test_noise_changes_readings_not_truth(robot, short_phantom):
    a = simulate_continuum_run(robot, short_phantom, cspec("III"), noise=False)
    b = simulate_continuum_run(robot, short_phantom, cspec("III"), noise=True)
    for k in ("true_fz", "true_pz", "true_p1"):
        assert np.array_equal(a.columns[k], b.columns[k])
    d = b.columns["base_fz"] - a.columns["base_fz"]
    spec = short_phantom.sensors.base
    assert 0 < np.std(d) < 3 * spec.noise_std[2]
    # quantised to the resolution
    q = b.columns["base_fz"] / spec.resolution[2]
    assert np.allclose(q, np.round(q), atol=1e-6)


def test_repeats_differ_and_runs_are_reproducible(robot, short_phantom):
    r1 = simulate_continuum_run(robot, short_phantom, cspec("III", 1, key=(3, 1, 0, 0)))
    r1b = simulate_continuum_run(robot, short_phantom, cspec("III", 1, key=(3, 1, 0, 0)))
    r2 = simulate_continuum_run(robot, short_phantom, cspec("III", 2, key=(3, 2, 0, 0)))
    for k in r1.columns:
        assert np.array_equal(r1.columns[k], r1b.columns[k], equal_nan=True), k
    assert not np.array_equal(r1.columns["true_fz"], r2.columns["true_fz"])
    assert r1.info["variation"] != r2.info["variation"]


def test_pressures_follow_the_schedule(robot, short_phantom):
    res = simulate_continuum_run(robot, short_phantom, cspec("I"), noise=False,
                                 variation=False)
    sc = short_phantom.scenarios["I"]
    P = np.stack([res.columns[f"true_p{j}"] for j in (1, 2, 3)], axis=1)
    t_c = res.info["contact_time"]
    assert t_c is not None and 0 < t_c < short_phantom.setup.approach_time
    before = res.columns["t"] <= t_c
    assert np.allclose(P[before], np.array(sc.pressures_atm) * ATM)
    tau = short_phantom.setup.settling_time
    k = np.searchsorted(res.columns["t"], t_c + 5 * tau)
    assert np.allclose(P[k], np.array(sc.settled_pressures_atm) * ATM,
                       atol=0.01 * ATM)


def test_true_surface_and_stiffness_columns(robot, phantom):
    r = simulate_rigid_run(phantom, rspec(1.2e-3), noise=False, variation=False)
    c = r.columns
    ok = c["true_fz"] < 0
    h = phantom.setup.surface_height
    assert np.allclose(c["true_kz"][ok], -c["true_fz"][ok] / (c["true_pz"][ok] - h))
    assert np.allclose(c["true_ky"][ok], -c["true_fy"][ok] / (c["true_pz"][ok] - h))
    assert np.all(np.isnan(c["true_kz"][~ok]))
    # the hump before the nodule: the surface rises 0.4 mm (negative depth)
    b = phantom.surface.bumps[0]
    y_t = c["true_py"] + c["slider_y"]
    k = np.argmin(np.abs(y_t - b.y_t))
    assert c["true_surface"][k] == pytest.approx(-b.height, abs=2e-6)
    after = c["t"] >= phantom.setup.approach_time
    assert np.allclose(c["probe_z"][after], h + 1.2e-3, rtol=0, atol=1e-15)
    assert np.all(c["probe_z"][~after] < h + 1.2e-3)  # lowered during the approach


def test_an_approach_too_short_is_reported(robot, short_phantom):
    ph = modified(short_phantom, setup__approach_distance=0.001)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        simulate_continuum_run(robot, ph, cspec("I"), noise=False)
    assert any("approach_distance" in str(x.message) for x in w)


def test_reusing_the_fallbacks_of_failed_samples_changes_nothing(robot, short_phantom,
                                                                  monkeypatch):
    # the ballooning run above, cut short after its first failures: each failed sample
    # is retried in time sub-steps, which reuse its cold start and homotopy (solve's
    # fallback_cache); without the cache every retry repeats them, and the run must
    # come out the same bit for bit
    import palpate.sim.runs as runs_mod

    ph = modified(short_phantom, setup__duration=1.24,
                  scenarios__X={"pressures_atm": [0.0, 0.0, 0.0],
                                "settled_pressures_atm": [1.2, 1.2, 1.2]})
    cached = simulate_continuum_run(robot, ph, cspec("X"), noise=True)
    solve = runs_mod.solve
    seen = []

    def uncached(*args, fallback_cache=None, **kw):
        seen.append(fallback_cache is not None)
        return solve(*args, **kw)

    monkeypatch.setattr(runs_mod, "solve", uncached)
    plain = simulate_continuum_run(robot, ph, cspec("X"), noise=True)
    assert any(seen) and (plain.status != 0).any()
    assert plain.columns.keys() == cached.columns.keys()
    for name, col in plain.columns.items():
        assert np.array_equal(col, cached.columns[name], equal_nan=True), name
    assert repr(plain.info) == repr(cached.info)  # repr: NaN entries compare equal
