"""The twin calibration recording (palpate.sim.rig_recording): statics, the reality's effects,
the tracker, and the file road through palpate calibrate's one reader."""

from __future__ import annotations

import json

import numpy as np
import pytest

from palpate.calibration.setup import model_tracker_point, tracked_tip
from palpate.config import TrackerRegistration, load_robot
from palpate.io.recording import read_recording
from palpate.rod import solve
from palpate.sim import load_phantom
from palpate.sim.reality import REALITY_NONE, RealityConfig
from palpate.sim.rig_recording import LOAD1_SCHEDULE, rig_recording, schedule_inputs

G = ((0.92, -0.02, 0.03), (0.25, 0.84, -0.33), (-0.24, -0.08, 1.31))


@pytest.fixture(scope="module")
def setup():
    return load_robot("stiff-flop"), load_phantom("phantom").sensors


@pytest.fixture(scope="module")
def ideal(setup):
    robot, sensors = setup
    return rig_recording(robot, REALITY_NONE, sensors, 3, noise=False)


def test_schedule_is_load1_like():
    t, P, W = schedule_inputs(LOAD1_SCHEDULE)
    assert len(t) == 1110 and np.allclose(np.diff(t), 0.05)  # 55.5 s at 20 Hz, as Load1 (55.4 s)
    assert np.all(P[t < 6.5] == 0) and np.all(W[t < 6.5] == 0)  # the rest segment
    pushed = np.linalg.norm(W[:, :3], axis=1) > 0.1
    starts = np.flatnonzero(np.diff(pushed.astype(int)) == 1)
    assert len(starts) == 4  # four pushes, each while bent
    assert np.all(P[pushed].max(axis=1) > 40e3)


def test_tared_at_rest_and_statics(ideal):
    rec, _ = ideal
    t, _, W = schedule_inputs(LOAD1_SCHEDULE)
    rest = rec.t < 1.0
    assert np.abs(rec.base[rest]).max() < 1e-12 and np.abs(rec.tip[rest]).max() < 1e-12
    # the base sensor (no reality, aligned) reads the push's lateral force as it is: statics
    # (weights act along z); the vertical part also sees the chambers' water as they stretch
    np.testing.assert_allclose(rec.base[:, :2], W[:, :2], atol=1e-12)


def test_tracker_sees_the_model_tip_through_its_registration(ideal, setup):
    robot, _ = setup
    rec, truth = ideal
    t, P, W = schedule_inputs(LOAD1_SCHEDULE)
    s = solve(truth.robot, P, W)
    reg = TrackerRegistration(rotation=tuple(map(tuple, truth.tracker_rotation)),
                              offset=tuple(truth.tracker_offset),
                              tip_sensor_offset=tuple(truth.tip_sensor_offset),
                              tip_sensor_rotation=tuple(map(tuple, truth.tip_sensor_rotation)))
    x, frame = tracked_tip(reg, rec.tracker_tip, rec.tracker_quat)
    np.testing.assert_allclose(x, model_tracker_point(robot, reg, s.contact, s.tip_frame), atol=1e-12)
    np.testing.assert_allclose(frame, s.tip_frame, atol=1e-9)


def test_gain_acts_on_the_change_since_the_tare(ideal, setup):
    robot, sensors = setup
    rec0, _ = ideal
    rec, truth = rig_recording(robot, RealityConfig(base_force_gain=G), sensors, 3, noise=False)
    np.testing.assert_allclose(truth.run.base_force_gain, G)
    np.testing.assert_allclose(rec.base[:, :3], rec0.base[:, :3] @ np.asarray(G).T, atol=1e-12)
    np.testing.assert_allclose(rec.base[:, 3:], rec0.base[:, 3:], atol=1e-15)


def test_tip_mass_beyond_the_sensor_shows_in_free_air(ideal, setup):
    robot, sensors = setup
    rec0, _ = ideal
    m = 0.004
    rec, truth = rig_recording(robot, RealityConfig(tip_mass=m), sensors, 3, noise=False)
    assert truth.draw.tip_mass == m
    # free air, the tip turned by the pressures: the Nano17 reads the weight's change, up to m g
    free = (np.linalg.norm(schedule_inputs(LOAD1_SCHEDULE)[2], axis=1) == 0)
    d = np.linalg.norm(rec.tip[free, :3] - rec0.tip[free, :3], axis=1)
    assert 0.3 * m * 9.81 < d.max() <= 2 * m * 9.81 + 1e-9
    # the base carries the weight: tared away, so the reading's change stays at 0 at rest
    assert np.abs(rec.base[rec.t < 1]).max() < 1e-12


def test_noise_is_seeded_and_recorded_once(setup):
    robot, sensors = setup
    real = RealityConfig(base_noise_std=(0.01, 0.01, 0.02, 0, 0, 0))
    a, ta = rig_recording(robot, real, sensors, 4)
    b, _ = rig_recording(robot, real, sensors, 4)
    c, _ = rig_recording(robot, real, sensors, 5)
    np.testing.assert_array_equal(a.base, b.base)
    assert not np.array_equal(a.base, c.base)
    # what the tare left of the noise is recorded: the tare window's mean, a few mN at most
    assert 0 < np.abs(ta.base_tare_noise[:3]).max() < 0.01


def test_cli_writes_what_calibrate_reads(tmp_path, setup, capsys):
    from palpate.app.cli.main import main

    robot, sensors = setup
    out = tmp_path / "rig"
    assert main(["simulate-rig", "-o", str(out), "--seed", "6", "--reality", "tmtdyn", "-q"]) == 0
    rec = read_recording(out / "rig.csv")  # palpate calibrate's one reader
    from palpate.sim.reality import load_reality

    mem, truth = rig_recording(robot, load_reality("tmtdyn"), sensors, 6)
    for name in ("t", "pressures", "base", "tip", "tracker_tip", "tracker_quat"):
        np.testing.assert_array_equal(getattr(rec, name), getattr(mem, name), err_msg=name)
    assert rec.tracker_base is None
    doc = json.loads((out / "truth.json").read_text())
    assert doc["seed"] == 6 and doc["reality"]["name"] == "tmtdyn"
    np.testing.assert_allclose(doc["run"]["base_force_gain"], truth.run.base_force_gain)
    before = (out / "rig.csv").read_bytes()
    rc = main(["simulate-rig", "-o", str(out), "--seed", "7", "-q"])
    assert rc == 1 and "exists" in capsys.readouterr().err  # never overwrites without --force
    assert (out / "rig.csv").read_bytes() == before
