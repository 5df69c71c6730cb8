"""Phantom config validation, sensor models and ground-truth maps."""

import math

import numpy as np
import pytest
from simtest_util import modified

from palpate.config import ConfigError, validate_config
from palpate.sim.contact import normal_force
from palpate.sim.experiment import plan_runs
from palpate.sim.phantom import PhantomConfig, load_phantom
from palpate.sim.runs import RunSpec, simulate_rigid_run
from palpate.sim.sensors import ft_sensor, pressure_transmitter, quantise
from palpate.sim.truth import probe_maps, secant_stiffness

PH = load_phantom()


# ---------------------------------------------------------------- config

def test_builtin_phantom_is_the_paper_setup():
    assert PH.tissue.size == (0.080, 0.140, 0.030)
    assert PH.nodule.across_corners == 0.0144 and PH.nodule.thickness == 0.0072
    assert PH.nodule.depth == 0.002
    assert PH.setup.surface_height == 0.089 and PH.setup.slider_speed == 0.007
    assert PH.setup.sample_rate == 50.0
    assert PH.scenarios["I"].pressures_atm == (0.25, 0.42, 0.5)
    assert PH.scenarios["III"].settled_pressures_atm == (-0.1, 0.0, 0.05)
    assert len(PH.rigid_probe.indentations) == 4
    assert max(PH.rigid_probe.indentations) <= PH.rigid_probe.stroke == 0.006
    # the nodule sits at the block centre, the hump just before it (smaller y_t)
    assert PH.nodule.centre == PH.tissue.centre
    assert PH.surface.bumps[0].y_t < PH.nodule.centre[1] - PH.nodule.circumradius


@pytest.mark.parametrize("changes, key", [
    ({"nodule__centre": [0.0, 0.165]}, "nodule.centre"),
    ({"nodule__centre": [0.037, 0.1]}, "nodule.centre"),
    ({"tissue__youngs_modulus": -5e3}, "tissue.youngs_modulus"),
    ({"nodule__depth": 0.025}, "nodule.depth"),
    ({"rigid_probe__indentations": [0.007]}, "rigid_probe.indentations"),
    ({"contact__friction": -0.1}, "contact.friction"),
    ({"setup__approach_time": 30.0}, "setup"),
    ({"scenarios__IV": {"pressures_atm": [0, 0, 0], "settled_pressures_atm": [0, 0, 0]}},
     "scenarios.IV"),
    ({"tissue__size": [0.08, 0.0, 0.03]}, "tissue"),
    ({"contact__frictoin": 0.2}, "contact.frictoin"),
])
def test_impossible_phantoms_are_rejected_naming_the_key(changes, key):
    with pytest.raises(ConfigError) as err:
        modified(PH, **changes)
    assert key in str(err.value)


@pytest.mark.parametrize("changes, key", [
    ({"tissue__youngs_modulus": float("inf")}, "tissue.youngs_modulus"),
    ({"nodule__depth": float("nan")}, "nodule.depth"),
    ({"rigid_probe__sensor_offset": float("inf")}, "rigid_probe.sensor_offset"),
    ({"setup__slider_speed": float("inf")}, "setup.slider_speed"),
])
def test_phantom_refuses_inf_and_nan_naming_the_key(changes, key):
    with pytest.raises(ConfigError) as err:
        modified(PH, **changes)
    assert key in str(err.value) and "finite" in str(err.value)


def test_rigid_probe_reaching_the_nodule_is_refused_only_when_scenario_iv_is_planned():
    # nodule 2 mm deep, one indentation 2.5 mm: fine for the continuum scenarios
    ph = modified(PH, rigid_probe__indentations=[0.001, 0.0025])
    assert len(plan_runs(ph, ("I", "II", "III"), repeats=1)) == 3
    with pytest.raises(ConfigError, match=r"\[rigid_probe.indentations\] \[0.0025\] m reach nodule.depth"):
        plan_runs(ph, ("I", "IV"), repeats=1)
    # without a nodule there is nothing to cut into
    assert len(plan_runs(modified(ph, nodule__enabled=False), ("IV",), repeats=1)) == 2
    # a single rigid run is checked against its own indentation
    spec = RunSpec("IV-r1-d2.5.csv", "IV", 1, "rigid", ph.nodule.centre[0], (9, 1, 0, 2), 0.0025)
    with pytest.raises(ValueError, match=r"IV-r1-d2.5.csv: indentation 0.0025 m reaches nodule.depth"):
        simulate_rigid_run(ph, spec, noise=False)


def test_phantom_file_errors_name_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[tissue\nsize = 1\n")
    with pytest.raises(ConfigError, match="bad.toml: not valid TOML"):
        load_phantom(p)
    with pytest.raises(ConfigError, match="not found"):
        load_phantom(tmp_path / "missing.toml")
    p.write_text("[tissue]\nyoungs_modulus = 0.0\n")
    with pytest.raises(ConfigError, match=r"bad.toml: \[tissue.youngs_modulus\]"):
        load_phantom(p)


def test_phantom_round_trips_through_its_dict():
    assert validate_config(PhantomConfig, PH.to_dict()) == PH


# ---------------------------------------------------------------- sensors

def test_ideal_sensor_is_the_identity_except_saturation():
    rng = np.random.default_rng(0)
    true = rng.standard_normal((50, 6)) * 0.1
    t = np.arange(50) * 0.02
    x, sat = ft_sensor(true, PH.sensors.base, None, t, ideal=True)
    assert np.array_equal(x, true) and not sat.any()
    true[3, 2] = 100.0  # beyond Fz 60 N
    x, sat = ft_sensor(true, PH.sensors.base, None, t, ideal=True)
    assert sat[3] and sat.sum() == 1 and x[3, 2] == 60.0


def test_noisy_ft_sensor_statistics_and_quantisation():
    spec = PH.sensors.tip
    n = 20000
    t = np.arange(n) * 0.02
    true = np.full((n, 6), 0.01234)
    x, sat = ft_sensor(true, spec, np.random.default_rng(1), t)
    assert not sat.any()
    res = np.asarray(spec.resolution)
    assert np.allclose(x / res, np.round(x / res), atol=1e-6)
    d = x - true
    # white noise (sigma = one count) on top of quantisation (uniform, step^2/12)
    expect = np.sqrt(np.asarray(spec.noise_std) ** 2 + res**2 / 12)
    assert np.allclose(d.std(axis=0), expect, rtol=0.05)
    # the bias is constant over the run: the mean offset is one draw, bounded by ~4 sigma
    assert np.all(np.abs(d.mean(axis=0)) < 4 * np.asarray(spec.bias_std) + 3 * res)


def test_drift_is_linear_in_time():
    spec = PH.sensors.base.model_copy(update={"drift_std": (1e-3,) * 6,
                                              "noise_std": (0.0,) * 6})
    t = np.arange(5000) * 0.02
    x, _ = ft_sensor(np.zeros((5000, 6)), spec, np.random.default_rng(2), t)
    for j in range(6):
        slope = np.polyfit(t, x[:, j], 1)[0]
        assert abs(slope) > 0
        resid = x[:, j] - np.polyval(np.polyfit(t, x[:, j], 1), t)
        assert np.abs(resid).max() <= spec.resolution[j]  # quantisation only


def test_pressure_transmitter_range_and_accuracy():
    spec = PH.sensors.pressure
    true = np.tile([[0.0, 50e3, -0.1 * 101325]], (4000, 1))
    true[10] = [2e5, 0.0, 0.0]  # beyond +1.5 bar
    x, sat = pressure_transmitter(true, spec, np.random.default_rng(3))
    assert sat[10] and sat.sum() == 1 and x[10, 0] == spec.range_max
    ok = ~sat
    err = (x - true)[ok].mean(axis=0)
    assert np.all(np.abs(err) < 2 * spec.accuracy * spec.span)
    assert np.allclose(x / spec.quantum, np.round(x / spec.quantum), atol=1e-6)


def test_same_generator_same_readings():
    t = np.arange(100) * 0.02
    true = np.zeros((100, 6))
    a, _ = ft_sensor(true, PH.sensors.base, np.random.default_rng(5), t)
    b, _ = ft_sensor(true, PH.sensors.base, np.random.default_rng(5), t)
    c, _ = ft_sensor(true, PH.sensors.base, np.random.default_rng(6), t)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_quantise_keeps_nan():
    q = quantise(np.array([0.0124, np.nan]), 0.005)
    assert q[0] == 0.01 and np.isnan(q[1])


# ---------------------------------------------------------------- ground truth

def test_probe_maps_from_the_same_law():
    ny = PH.nodule.centre[1]
    x, y = np.meshgrid([0.0, 0.02], [0.03, ny])
    m = probe_maps(PH, x, y, 1e-3)
    E, t = PH.tissue.youngs_modulus, PH.tissue.size[2]
    fn = normal_force(1e-3, t, 0.005, E)
    # flat tissue: k_z = F_n/d, k_y = mu F_n/d, tangent stiffness dF_n/d delta
    assert m["kz"][0, 0] == pytest.approx(fn / 1e-3, rel=1e-12)
    assert m["ky"][0, 0] == pytest.approx(PH.contact.friction * fn / 1e-3, rel=1e-9)
    assert m["kz_tangent"][0, 0] > m["kz"][0, 0]  # F ~ d^1.5: tangent = 1.5 x secant
    assert m["kz_tangent"][0, 0] == pytest.approx(1.5 * m["kz"][0, 0], rel=0.05)
    # over the nut the stiffness about doubles (the paper's ~+100 %, docs/simulator.md §2.5)
    assert 1.7 * m["kz"][0, 0] < m["kz"][1, 0] < 3 * m["kz"][0, 0]
    # x = 20 mm: off the nut but for the blend's tanh tail, exp(-2 (20 - 6.2) / 2) ~ 1e-6
    ell = PH.nodule.edge_width
    tail = math.exp(-2 * (0.02 - PH.nodule.inradius) / ell)
    assert m["kz"][1, 1] == pytest.approx(m["kz"][0, 0], rel=10 * tail)
    assert m["surface"].shape == (2, 2)
    with pytest.raises(ValueError, match="depth"):
        probe_maps(PH, x, y, 0.0)


def test_secant_stiffness_is_model_md_9():
    c = np.array([[0, 0, 0.090], [0, 0, 0.0895], [0, 0, 0.089]])
    w = np.array([[0, -0.1, -0.5, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, -0.1, -0.2, 0, 0, 0]])
    kz, ky = secant_stiffness(c, w, 0.089)
    assert kz[0] == pytest.approx(500.0) and ky[0] == pytest.approx(100.0)
    assert np.isnan(kz[1]) and np.isnan(kz[2])  # no contact; d = 0


def test_quantiser_is_numpys_round_column_by_column():
    """The streaming plant's :class:`Quantiser` (its digits worked out once, the columns of
    equal digits rounded together) gives the bits of the definition: ``np.round`` of each
    column to 8 digits below its step; NaN stays NaN, -0.0 becomes 0.0."""
    from palpate.sim.sensors import Quantiser

    rng = np.random.default_rng(7)
    step = np.array([0.005, 0.005, 0.01, 0.000125, 0.000125, 1.5625e-05])
    x = rng.standard_normal((2000, 6)) * 10.0 ** rng.uniform(-6, 2, (2000, 6))
    x[0, 0], x[1, 3], x[2, 5] = np.nan, -0.0, -1e-9
    q = np.round(x / step) * step
    want = np.column_stack([np.round(q[:, j], int(max(0, 8 - np.floor(np.log10(step[j])))))
                            for j in range(6)]) + 0.0
    got = Quantiser(step)(x)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    assert np.array_equal(Quantiser(step)(x[5]), want[5]) and np.isnan(got[0, 0]) and got[2, 5] == 0.0
    assert not np.signbit(got[1, 3]) and not np.signbit(got[2, 5])
    s = Quantiser(0.5)(x[:, 0])
    np.testing.assert_array_equal(s, np.round(np.round(x[:, 0] / 0.5) * 0.5, 9) + 0.0)
