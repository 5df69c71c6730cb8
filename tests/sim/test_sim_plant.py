"""The twin without the slider (sim/plant.py): pump, equilibrium, friction, sensors, files."""

import numpy as np
import pytest

from palpate.config import PumpConfig
from palpate.io.columns import CONTINUUM_COLUMNS
from palpate.rod import estimate, solve
from palpate.sim.plant import FixedPhantomPlant, PlantSetup
from palpate.units import ATM


@pytest.fixture()
def plant(robot, phantom):
    return FixedPhantomPlant(robot, phantom, seed=3, noise=False)


def test_vented_start_is_the_free_appendage_above_the_surface(plant, robot):
    free = solve(robot, np.zeros(3), tip_wrench=np.zeros(6))
    t, b, p = plant.step(np.zeros(3), 1e-3)
    np.testing.assert_allclose(b, free.base_wrench, atol=1e-12)
    assert plant.true_contact[-1, 2] < PlantSetup().surface_height  # venting lifts the probe off
    assert plant.normal_force[-1] == 0.0


def test_pressures_follow_the_pump_model(plant):
    pump = PumpConfig()
    cmd = np.array([3e4, 1e4, 0.0])
    p = np.zeros(3)
    for _ in range(20):
        _, _, meas = plant.step(cmd, 1e-3)
        p = pump.step(p, cmd, 1e-3)
    np.testing.assert_allclose(meas, p, atol=1e-9)  # ideal transmitters read the pump's pressures


def _press(plant, cmd, n=400):
    for _ in range(n):
        out = plant.step(cmd, 1e-3)
    return out


def test_in_contact_the_base_reading_gives_back_the_true_tip_load(plant, robot):
    """Quasi-static equilibrium: the estimator on the (ideal) base reading returns the load
    the shooting solution carries (a round trip through docs/model.md §8)."""
    t, b, p = _press(plant, np.full(3, 0.3 * ATM))
    assert plant.normal_force[-1] > 0.1
    e = estimate(robot, b, p)
    cols = plant.columns()
    true = np.array([cols[f"true_{k}"][-1] for k in ("fx", "fy", "fz")])
    np.testing.assert_allclose(e.tip_wrench[0, :3], true, atol=1e-6)
    np.testing.assert_allclose(e.contact[0], plant.true_contact[-1], atol=1e-8)


def test_still_friction_is_a_spring_then_coulomb(robot, phantom):
    """The still contact's friction: -k_t s for a small stretch s (Mindlin's k_t), saturating
    smoothly below μ F_n, acting at the contact spot (moment about c = arm × F)."""
    from palpate.sim.contact import ContactLaw
    from palpate.sim.plant import _StillFriction

    setup = PlantSetup()
    law = ContactLaw.from_phantom(phantom, robot.tip.sphere_radius, setup.surface_height)
    bound = law.at(slider_y=0.05, pass_x=0.0, tissue_velocity=(0.0, 0.0, 0.0))  # off the nut
    c = np.array([0.0, 0.0, setup.surface_height + 1.5e-3])
    R = np.eye(3)
    ev = bound.evaluate(c, R)
    mu, G = phantom.contact.friction, phantom.tissue.youngs_modulus / 3.0
    k_t = 16.0 / 3.0 * G * np.sqrt(robot.tip.sphere_radius * ev.indentation)
    for s_mag, want in ((1e-7, k_t * 1e-7), (1.0, mu * ev.normal_force)):
        fr = _StillFriction(bound, mu, G, robot.tip.sphere_radius, ev.spot[:2] - np.array([0.0, s_mag]))
        w = fr(c, R)
        f = w[:3] - ev.wrench[:3]
        assert f[1] == pytest.approx(-want, rel=1e-6)  # against the stretch (+y here)
        assert abs(f[1]) <= mu * ev.normal_force * (1 + 1e-12)
        np.testing.assert_allclose(w[3:] - ev.wrench[3:], np.cross(ev.spot - c, f), atol=1e-15)
    # no anchor (not yet touching): the phantom's elastic law only
    np.testing.assert_array_equal(_StillFriction(bound, mu, G, 0.005, None)(c, R), ev.wrench)


def test_a_lateral_push_sticks_first(plant, phantom):
    mu = phantom.contact.friction
    _press(plant, np.full(3, 0.3 * ATM))
    anchor = plant._anchor.copy()
    ratios = []
    for k in range(150):  # push the tip along +y: more pressure on pairs 2 and 3, less on 1
        plant.step(np.array([0.3 - k * 4e-4, 0.3 + k * 4e-4, 0.3 + k * 4e-4]) * ATM, 1e-3)
        cols = plant.columns()
        ratios.append(np.hypot(cols["true_fx"][-1], cols["true_fy"][-1]) / plant.normal_force[-1])
    assert np.all(np.array(ratios) <= mu)  # never beyond Coulomb
    assert ratios[-1] > 10 * ratios[0]  # the spring takes up the push
    np.testing.assert_array_equal(plant._anchor, anchor)  # stuck: the anchor never slid


def test_columns_are_todays_plus_the_commands(plant):
    _press(plant, np.full(3, 0.1 * ATM), n=5)
    cols = plant.columns()
    assert tuple(cols)[:len(CONTINUUM_COLUMNS)] == CONTINUUM_COLUMNS
    assert [k for k in cols if k.startswith("cmd_")] == ["cmd_p1", "cmd_p2", "cmd_p3"]
    np.testing.assert_allclose(cols["cmd_p2"], 0.1 * ATM)
    assert np.all(cols["slider_y"] == PlantSetup().origin[1])  # the phantom does not move


def test_under_a_reality_the_plant_simulates_the_true_rig(robot, phantom):
    """``reality=`` (docs/simulator.md §7): the appendage simulated is the drawn true one
    and its base reading goes through the drawn sensor (mount, gains about the rest
    wrench, the lines' pull); the pressures through the channel gains, read
    ``sync_lag`` late. Ideal datasheet sensors (noise=False: no extra bias, drift, noise)."""
    from palpate.sim.plant import SWEEP_RUN_KEY
    from palpate.sim.reality import (
        base_sensor_reality,
        draw_reality,
        draw_run_reality,
        load_reality,
        true_robot,
    )

    cfg = load_reality("tmtdyn")
    plant = FixedPhantomPlant(robot, phantom, seed=3, noise=False, reality="tmtdyn")
    draw = draw_reality(cfg, 3, robot)
    run = draw_run_reality(cfg, draw, 3, SWEEP_RUN_KEY)
    t, b, p = plant.step(np.zeros(3), 1e-3)
    free = solve(true_robot(robot, draw), np.zeros(3), tip_wrench=np.zeros(6))
    np.testing.assert_allclose(free.base_wrench, draw.rest, atol=1e-12)  # the tare point
    run0 = type(run)(run.base_force_gain, run.base_moment_gain, np.zeros(6), np.zeros(6),
                     run.pressure_offset, run.sync_lag)
    want = base_sensor_reality(free.base_wrench[None], np.zeros((1, 3)), np.array([t]), draw, run0, None)[0]
    np.testing.assert_allclose(b, want, atol=1e-12)
    nominal = solve(robot, np.zeros(3), tip_wrench=np.zeros(6)).base_wrench
    assert abs(b[2] - nominal[2]) > 0.03  # the 3.8 g cap beyond the tip sensor, unknown to the config
    # a pressure step is read sync_lag late (or at once for a negative lag) times the gains
    cmd = np.array([2e4, 0.0, 0.0])
    true_p = []
    for _ in range(60):
        t, b, p = plant.step(cmd, 1e-3)
        true_p.append(plant.columns()["true_p1"][-1])
    lag = max(run.sync_lag, 0.0)
    ts = np.arange(2, 62) * 1e-3
    seen = np.interp(t - lag, np.concatenate([[1e-3], ts]), np.concatenate([[0.0], true_p]))
    np.testing.assert_allclose(p[0], seen * draw.pressure_gain[0] + run.pressure_offset[0], rtol=1e-9, atol=1e-6)


def test_the_still_law_runs_compiled_to_the_python_newtons_answer(robot, phantom):
    """The plant's law has a compiled form (the shooting's Newton loop runs compiled,
    sim/still_friction.py); the same law called from Python (no ``c_law``: the Python
    Newton, the same algorithm) converges to the same equilibrium, friction included."""
    from palpate.rod.tip_law import CLaw
    from palpate.sim.contact import ContactLaw
    from palpate.sim.plant import _StillFriction

    setup = PlantSetup()
    law = ContactLaw.from_phantom(phantom, robot.tip.sphere_radius, setup.surface_height)
    bound = law.at(slider_y=0.05, pass_x=0.0, tissue_velocity=(0.0, 0.0, 0.0))  # off the nut
    mu, G, r_s = phantom.contact.friction, phantom.tissue.youngs_modulus / 3.0, robot.tip.sphere_radius
    p = np.full(3, 0.3 * ATM)
    free = solve(robot, p, contact_law=_StillFriction(bound, mu, G, r_s, None))
    spot = bound.evaluate(free.contact, free.tip_frame).spot
    fr = _StillFriction(bound, mu, G, r_s, spot[:2] + np.array([0.0, 2e-4]))  # anchored 0.2 mm along +y
    assert isinstance(fr.c_law, CLaw)
    compiled = solve(robot, p, contact_law=fr, x0=free.base_wrench)
    python = solve(robot, p, contact_law=lambda c, R: fr(c, R), x0=free.base_wrench)
    assert compiled.converged and python.converged
    # the spring pulls the tip towards +y (measured: 5.2e-5 N, the tip 0.2 mm over)
    assert compiled.tip_wrench[1] > 1e-5 and compiled.contact[1] > free.contact[1] + 1e-4
    # the same root (measured: 8e-17 m, 3e-14 N apart), each within the residual tolerance
    np.testing.assert_allclose(compiled.contact, python.contact, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled.tip_wrench, python.tip_wrench, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fr(compiled.contact, compiled.tip_frame), compiled.tip_wrench, rtol=0, atol=1e-9)
