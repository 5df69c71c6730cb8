"""The twin's ``[reality]`` (docs/simulator.md §7): ``none`` changes nothing, and each effect
alone moves the base (or pressure) reading the way its physics says."""

import hashlib
import math
from dataclasses import replace

import numpy as np
import pytest
from simtest_util import modified

from palpate.config import ConfigError
from palpate.rod import solve
from palpate.sim import run_experiment
from palpate.sim.reality import (
    REALITY_NONE,
    RealityConfig,
    RealityDraw,
    RunReality,
    base_sensor_reality,
    builtin_reality_names,
    distal_mass_load,
    draw_reality,
    draw_run_reality,
    load_reality,
    pressure_reality,
    true_robot,
)

G = 9.81


def _run(cfg: RealityConfig, **kw) -> tuple[RealityDraw, RunReality]:
    d = draw_reality(cfg, 0)
    r = draw_run_reality(cfg, d, 0, (1, 1, 0, 0))
    return d, replace(r, **kw)


def _wrench(n=5, seed=0):
    rng = np.random.default_rng(seed)
    W = rng.normal(size=(n, 6)) * [0.3, 0.3, 0.5, 0.01, 0.01, 0.01]
    W[:, 2] += 0.5
    return W


# ------------------------------------------------------------------------ none

def _digest(exp) -> str:
    h = hashlib.sha256()
    for r in exp.runs:
        for k, v in r.columns.items():
            h.update(k.encode())
            h.update(np.ascontiguousarray(v).tobytes())
    return h.hexdigest()


def test_none_is_the_default_and_bit_identical(phantom, monkeypatch):
    """`none` runs the code path of the tree before [reality], untouched: no reality
    function is called, and the runs equal the default phantom's bit for bit. (When the
    table was added, commit d45b20f, these runs also matched the tree before it, commit
    f26fe7d, bit for bit; later kernel work elsewhere moves the last bits of both alike.)"""
    import palpate.sim.runs as runs

    def boom(*a, **k):
        raise AssertionError("a reality function ran under `none`")

    for name in ("apply_run_reality", "draw_reality", "true_robot"):
        monkeypatch.setattr(runs, name, boom)
    ph = modified(phantom, setup__duration=2.5)
    a = run_experiment(scenarios=("III", "IV"), repeats=1, seed=3, phantom=ph)
    b = run_experiment(scenarios=("III", "IV"), repeats=1, seed=3, phantom=ph, reality="none")
    assert _digest(a) == _digest(b)
    assert a.manifest == b.manifest
    assert a.manifest.reality is None and all(r.reality is None for r in a.manifest.runs)
    assert "reality" not in ph.to_dict()
    assert all("reality" not in r.info for r in a.runs)


def test_none_preset_and_is_none():
    assert load_reality("none") is REALITY_NONE and REALITY_NONE.is_none
    assert not load_reality("tmtdyn").is_none
    assert set(builtin_reality_names()) >= {"none", "tmtdyn"}
    assert RealityConfig(name="mine").is_none  # the name alone changes nothing


# ------------------------------------------------------------------------ loading

def test_unknown_preset_names_the_presets():
    with pytest.raises(ConfigError, match="unknown preset 'tmtdin'.*tmtdyn"):
        load_reality("tmtdin")


def test_reality_file_errors_name_file_and_key(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text("[reality]\nname = 'x'\ntip_mas = 0.01\n")
    with pytest.raises(ConfigError, match=r"r\.toml.*tip_mas"):
        load_reality(str(p))
    p.write_text("tip_mass = 0.01\n")
    with pytest.raises(ConfigError, match=r"no \[reality\] table"):
        load_reality(str(p))
    p.write_text("[reality]\ntip_mass = -0.01\n")
    with pytest.raises(ConfigError, match="tip_mass"):
        load_reality(str(p))
    p.write_text("[reality]\nbase_force_gain = [[1, 0, 0], [0, 1, 0], [0, 0, 0]]\n")
    with pytest.raises(ConfigError, match="base_force_gain.*det"):
        load_reality(str(p))
    p.write_text("[reality]\ntip_mass = 0.002\n")
    assert load_reality(str(p)).tip_mass == 0.002


# ------------------------------------------------------------------------ draws

def test_draws_seeded_per_phantom_and_per_run():
    cfg = load_reality("tmtdyn")
    a, b, c = draw_reality(cfg, 1), draw_reality(cfg, 1), draw_reality(cfg, 2)
    assert a.youngs_modulus_scale == b.youngs_modulus_scale
    assert a.youngs_modulus_scale != c.youngs_modulus_scale
    np.testing.assert_array_equal(a.mount_rotation, b.mount_rotation)
    r1 = draw_run_reality(cfg, a, 1, (5, 1, 0, 0))
    r2 = draw_run_reality(cfg, a, 1, (5, 2, 0, 0))
    assert r1.base_moment_gain != r2.base_moment_gain
    assert r1.to_dict() == draw_run_reality(cfg, a, 1, (5, 1, 0, 0)).to_dict()
    assert abs(r1.sync_lag) <= cfg.sync_lag_max
    R = a.mount_rotation
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)


# ------------------------------------------------------------------------ each effect

def test_tip_mass_adds_its_weight_along_gravity(robot):
    """Statics: an extra tip mass m adds m g to the base force, whatever the shape."""
    m = 0.004
    d = draw_reality(RealityConfig(tip_mass=m), 0)
    tr = true_robot(robot, d)
    assert tr.tip.mass == pytest.approx(robot.tip.mass + m)
    p = np.array([30e3, 0.0, 0.0])  # bent
    w0 = solve(robot, p, tip_wrench=np.zeros(6)).base_wrench
    w1 = solve(tr, p, tip_wrench=np.zeros(6)).base_wrench
    np.testing.assert_allclose(w1[:3] - w0[:3], [0.0, 0.0, m * G], atol=1e-9)


def test_distal_mass_is_read_by_the_tip_sensor(robot):
    m = 0.0038
    d = draw_reality(RealityConfig(tip_mass=m), 0)
    L = distal_mass_load(robot, d, np.eye(3)[None])
    np.testing.assert_allclose(L[0, :3], [0.0, 0.0, m * G])
    np.testing.assert_allclose(L[0, 3:], 0.0, atol=1e-15)  # hanging straight: no lever
    # turned 90 deg about x: the weight now has a lever (l_x - l_t) d3 about the contact
    Rx = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    L = distal_mass_load(robot, d, Rx[None])
    lever = 0.5 * (robot.tip.sensor_offset + robot.tip.length) - robot.tip.length
    np.testing.assert_allclose(L[0, 3:], np.cross(lever * Rx[:, 2], [0, 0, m * G]))


def test_softer_module_bends_more(robot):
    """E x 0.9: the pressure's bending moment over a 10 % smaller E I: the free tip
    deflects about 1/0.9 as far (gravity and the tip body change it a little)."""
    p = np.array([20e3, 0.0, 0.0])
    x0 = solve(robot, np.zeros(3), tip_wrench=np.zeros(6)).contact
    a = solve(robot, p, tip_wrench=np.zeros(6)).contact - x0
    d = draw_reality(RealityConfig(youngs_modulus_scale=0.9), 0)
    b = solve(true_robot(robot, d), p, tip_wrench=np.zeros(6)).contact - x0
    ratio = np.linalg.norm(b[:2]) / np.linalg.norm(a[:2])
    assert 1.05 < ratio < 1.2
    assert true_robot(robot, d).module.youngs_modulus == pytest.approx(0.9 * robot.module.youngs_modulus)


def test_stiffening_stretches_less(robot):
    """beta > 0 stiffens the stretched module: all pairs pressurised, the tip (hanging
    along +z) goes down less."""
    p = np.full(3, 30e3)  # the §4 law of the nominal config balloons higher up
    z0 = solve(robot, np.zeros(3), tip_wrench=np.zeros(6)).contact[2]
    za = solve(robot, p, tip_wrench=np.zeros(6)).contact[2] - z0
    tr = true_robot(robot, draw_reality(RealityConfig(stiffening=2.4), 0))
    zb = solve(tr, p, tip_wrench=np.zeros(6)).contact[2] - z0
    assert za > 0 and 0 < zb < za


def test_force_gain_multiplies_the_change_since_the_tare():
    Gm = np.array([[1.1, 0.0, 0.0], [0.2, 0.8, 0.0], [0.0, 0.3, 1.25]])
    d, r = _run(RealityConfig(), base_force_gain=Gm)
    rest = np.array([0.0, 0.0, 0.45, 0.0, 0.0, 0.0])
    d = replace(d, rest=rest)
    W = _wrench()
    out = base_sensor_reality(W, np.zeros((5, 3)), np.arange(5.0), d, r, None)
    np.testing.assert_allclose(out[:, :3] - rest[:3], (W[:, :3] - rest[:3]) @ Gm.T, atol=1e-14)
    np.testing.assert_allclose(out[:, 3:], W[:, 3:], atol=1e-15)
    # the free-hanging tare point itself reads true
    np.testing.assert_allclose(base_sensor_reality(rest[None], np.zeros((1, 3)), [0.0], d, r, None),
                               rest[None], atol=1e-15)


def test_moment_gain_scales_the_moments():
    d, r = _run(RealityConfig(), base_moment_gain=0.8)
    W = _wrench()
    out = base_sensor_reality(W, np.zeros((5, 3)), np.arange(5.0), d, r, None)
    np.testing.assert_allclose(out[:, 3:], 0.8 * W[:, 3:], atol=1e-15)
    np.testing.assert_allclose(out[:, :3], W[:, :3], atol=1e-15)


def test_bias_and_drift_add_linearly_in_time():
    b = np.array([0.01, -0.02, 0.03, 1e-4, 0.0, -1e-4])
    dr = np.array([0.001, 0.0, -0.002, 0.0, 1e-5, 0.0])
    d, r = _run(RealityConfig(), base_bias=b, base_drift=dr)
    W = _wrench()
    t = 10.0 + np.arange(5.0)
    out = base_sensor_reality(W, np.zeros((5, 3)), t, d, r, None)
    np.testing.assert_allclose(out - W, b + (t - t[0])[:, None] * dr, atol=1e-15)


def test_lines_pull_the_base_down_with_the_pressures():
    k = (3e-7, 4e-7, 3.5e-7)
    d, r = _run(RealityConfig(line_force=k))
    W = _wrench()
    P = np.array([[0.0, 0.0, 0.0], [1e5, 0.0, 0.0], [0.0, 1e5, 1e5], [5e4, 5e4, 5e4], [0, 0, 0]])
    out = base_sensor_reality(W, P, np.arange(5.0), d, r, None)
    np.testing.assert_allclose(out[:, 2] - W[:, 2], [0.0, 0.03, 0.075, 0.0525, 0.0], atol=1e-15)
    np.testing.assert_allclose(np.delete(out - W, 2, axis=1), 0.0, atol=1e-15)


def test_mount_tilt_turns_the_reading():
    """A sensor tilted by theta about x reads a pure +z force F as (0, F sin theta, F cos theta)."""
    th = math.radians(2.0)
    d, r = _run(RealityConfig())
    c, s = math.cos(th), math.sin(th)
    d = replace(d, mount_rotation=np.array([[1, 0, 0], [0, c, -s], [0, s, c]]))
    W = np.array([[0.0, 0.0, 0.5, 0.0, 0.0, 0.01]])
    out = base_sensor_reality(W, np.zeros((1, 3)), [0.0], d, r, None)
    np.testing.assert_allclose(out[0], [0, 0.5 * s, 0.5 * c, 0, 0.01 * s, 0.01 * c], atol=1e-15)


def test_pressure_gain_offset_and_lag():
    d, r = _run(RealityConfig(), pressure_offset=np.array([100.0, -200.0, 0.0]), sync_lag=0.02)
    d = replace(d, pressure_gain=np.array([1.01, 1.0, 0.98]))
    t = np.arange(0.0, 1.0, 0.02)
    P = np.stack([1e4 * t, 2e4 * t, 5e3 + 0 * t], 1)
    out = pressure_reality(P, t, d, r, None)
    # a ramp read 20 ms late: a pressure change of -slope * lag, then gain and offset
    i = slice(1, None)
    np.testing.assert_allclose(out[i, 0], 1.01 * 1e4 * (t[i] - 0.02) + 100.0, atol=1e-9)
    np.testing.assert_allclose(out[i, 1], 2e4 * (t[i] - 0.02) - 200.0, atol=1e-9)
    np.testing.assert_allclose(out[:, 2], 0.98 * 5e3, atol=1e-9)


def test_pressure_offset_moves_the_estimate_as_a_pressure_change(robot):
    """A reading offset o on channel 1: the estimate from (base, p + o) is the estimate of
    an appendage at p + o, so the estimated tip moves toward where p + o bends it."""
    from palpate.rod import estimate

    p = np.array([20e3, 0.0, 0.0])
    w = solve(robot, p, tip_wrench=np.zeros(6)).base_wrench
    d, r = _run(RealityConfig(), pressure_offset=np.array([3e3, 0.0, 0.0]))
    pr = pressure_reality(p[None], np.zeros(1), d, r, None)
    e0, e1 = estimate(robot, w, p[None]), estimate(robot, w, pr)
    c2 = solve(robot, p + [3e3, 0, 0], tip_wrench=np.zeros(6)).contact
    c0 = e0.contact[0]
    move = e1.contact[0] - c0
    assert np.dot(move, c2 - c0) > 0  # same direction as the true pressure change
    assert np.linalg.norm(e0.tip_wrench[0, :3]) < 1e-8  # the right pressure explains the base


def test_extra_noise_has_its_spread():
    cfg = RealityConfig(base_noise_std=(0.01, 0.02, 0.03, 0.0, 0.0, 0.0),
                        pressure_noise_std=(200.0, 0.0, 100.0))
    d, r = _run(cfg)
    n = 20000
    W = np.zeros((n, 6))
    out = base_sensor_reality(W, np.zeros((n, 3)), np.arange(n) * 0.02, d, r, np.random.default_rng(1))
    np.testing.assert_allclose(out.std(0)[:3], [0.01, 0.02, 0.03], rtol=0.03)
    assert np.all(out[:, 3:] == 0.0)
    pr = pressure_reality(np.zeros((n, 3)), np.arange(n) * 0.02, d, r, np.random.default_rng(2))
    np.testing.assert_allclose(pr.std(0), [200.0, 0.0, 100.0], rtol=0.03)


# ------------------------------------------------------------------------ a run

def test_tmtdyn_run_records_its_draws(short_phantom):
    ph = modified(short_phantom, setup__duration=2.0)
    a = run_experiment(scenarios=("III",), repeats=1, seed=1, phantom=ph, reality="tmtdyn")
    b = run_experiment(scenarios=("III",), repeats=1, seed=1, phantom=ph)
    m = a.manifest
    assert m.reality["config"]["name"] == "tmtdyn"
    drawn = m.reality["drawn"]
    assert drawn["youngs_modulus_scale"] == pytest.approx(0.925, rel=0.05)
    assert m.reality["true_robot"]["module"]["stiffening"] == pytest.approx(drawn["stiffening"])
    assert m.robot["module"]["stiffening"] == 0.0  # the estimator gets the nominal config
    assert set(m.runs[0].reality) >= {"base_force_gain", "base_moment_gain", "sync_lag"}
    assert m.phantom["reality"]["name"] == "tmtdyn"
    ca, cb = a.runs[0].columns, b.runs[0].columns
    assert not np.allclose(ca["base_fz"], cb["base_fz"], equal_nan=True)
    np.testing.assert_array_equal(ca["t"], cb["t"])
    again = run_experiment(scenarios=("III",), repeats=1, seed=1, phantom=ph, reality="tmtdyn")
    assert _digest(again) == _digest(a)


# ------------------------------------------------------------------------ command line

def test_reality_option_of_simulate_study_demo():
    from palpate.app.cli.main import build_parser

    p = build_parser()
    for cmd in (["simulate", "--out", "x"], ["study", "--phantoms", "1", "-o", "x"], ["demo"]):
        assert p.parse_args(cmd + ["--reality", "tmtdyn"]).reality == "tmtdyn"
        assert p.parse_args(cmd).reality is None


def test_simulate_cli_refuses_an_unknown_reality(tmp_path, capsys):
    from palpate.app.cli.main import main

    rc = main(["simulate", "--out", str(tmp_path / "o"), "--scenarios", "III", "--repeats", "1",
               "--reality", "tmtdin", "--quiet"])
    assert rc != 0
    assert "unknown preset 'tmtdin'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_study_phantoms_carry_the_reality_and_draw_their_own(phantom, robot):
    """`palpate study --reality`: the drawn phantoms keep the table (it is part of the
    study's hashed settings) and each draws its rig from its own twin seed."""
    from palpate.app.study import base_phantom
    from palpate.study import load_study_config
    from palpate.study.draw import build_phantom, draw_phantom
    from palpate.study.run import twin_seed

    base = base_phantom(phantom, "tmtdyn")
    assert base.to_dict()["reality"]["name"] == "tmtdyn"
    assert base_phantom(phantom, None) is phantom
    cfg = load_study_config("study")
    ph = build_phantom(base, draw_phantom(cfg, 0, 0, base.tissue.youngs_modulus))
    assert ph.reality == base.reality
    a = draw_reality(ph.reality, twin_seed(0, 0))
    b = draw_reality(ph.reality, twin_seed(0, 1))
    assert a.youngs_modulus_scale != b.youngs_modulus_scale


def test_oracle_inverse_round_trip():
    """invert_reality undoes every deterministic effect exactly (noise and lag aside)."""
    from palpate.sim.reality import invert_reality

    cfg = load_reality("tmtdyn").model_copy(update={"sync_lag_max": 0.0})
    d = replace(draw_reality(cfg, 4), rest=np.array([0.01, -0.02, 0.47, 1e-4, -2e-4, 0.0]))
    r = replace(draw_run_reality(cfg, d, 4, (1, 2, 0, 0)), base_bias=np.arange(6) * 1e-3,
                base_drift=np.ones(6) * 1e-4, pressure_offset=np.array([300.0, -200.0, 50.0]))
    W = _wrench(7)
    t = np.arange(7) * 0.02
    P = np.random.default_rng(3).uniform(-1e4, 7e4, size=(7, 3))
    back_w, back_p = invert_reality(base_sensor_reality(W, P, t, d, r, None),
                                    pressure_reality(P, t, d, r, None), t, d, r)
    np.testing.assert_allclose(back_p, P, rtol=1e-12, atol=1e-8)
    np.testing.assert_allclose(back_w, W, atol=1e-13)
