"""Calibration recovers a set-up put into a twin recording made with the shooting solver.

The twin: a module with E 30 % below the starting config, chamber channels wired as
p1→pair 1, p2→pair 3, p3→pair 2, the layout turned by 12°, the base sensor tilted, pressure
transducer offsets, base and tip sensors biased at rest, and a tracker with its own
registration and a tip sensor off the axis. Noise-free, so the fit must find the truth to
the stated tolerances (set by the solver tolerances, not by noise).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from palpate.calibration.fit import rest_reading
from palpate.calibration.params import apply_values, values_of
from palpate.calibration.pipeline import calibrate_setup
from palpate.calibration.setup import rotation_from_vector
from palpate.config import robot_from_dict
from palpate.io.recording import Recording
from palpate.rod import solve, tip_sensor_reading

START = {
    "module": {"length": 0.044, "outer_radius": 0.0125, "inner_radius": 0.0045, "cap_length": 0.003,
               "youngs_modulus": 130e3, "density": 1820},
    "chambers": {"radius": 0.0025, "offset": 0.0085, "pair_half_angle": 20.3, "braid_angle": 86.2,
                 "fluid_density": 0.0},
    "tip": {"length": 0.0145, "mass": 0.0135, "com_offset": 0.007, "sensor_offset": 0.0145},
    "environment": {"gravity": [0.0, 0.0, 9.81]},
}
TRUE_E = 100e3
TRUE_LAYOUT = 12.0
TRUE_PAIRS = (1, 3, 2)
TRUE_OFFSETS = np.array([800.0, -500.0, 300.0])
TRUE_MOUNT = np.radians([2.0, -1.5, 0.0])
TRUE_TIP_ROT = np.radians([0.0, 0.0, 25.0])
TRUE_TRK_ROT = np.radians([1.0, 2.0, 30.0])
TRUE_TRK_OFF = np.array([0.012, -0.004, 0.15])
TRUE_TIP_SENSOR = np.array([0.012, 0.003, 0.008])
TRUE_TS_ROT = np.radians([0.0, 170.0, 0.0])


def _truth():
    r = robot_from_dict(START)
    r = apply_values(r, ["youngs_modulus", "layout_angle"], [TRUE_E, TRUE_LAYOUT])
    return r.model_copy(update={"pressure": r.pressure.model_copy(update={"pairs": TRUE_PAIRS})})


def _twin_recording() -> Recording:
    truth = _truth()
    kpa = 1e3
    levels = [(0, 0, 0), (60, 0, 0), (0, 60, 0), (0, 0, 60), (50, 40, 0), (0, 45, 55), (40, 0, 60),
              (80, 0, 0), (0, 70, 0), (0, 30, 80)]
    loads = {7: [0.3, 0.0, -0.2], 8: [0.0, -0.35, -0.1], 9: [-0.25, 0.2, -0.2], 1: [0.0, 0.3, -0.3]}
    pairs = np.array(levels, float) * kpa
    tip = np.zeros((len(levels), 6))
    for k, f in loads.items():
        tip[k, :3] = f
    s = solve(truth, pairs, tip)
    assert s.converged.all()
    hold, dt = 16, 0.1  # the fit takes quasi-static samples: 0.5 s either side without motion
    rep = np.repeat(np.arange(len(levels)), hold)
    t = np.arange(len(rep)) * dt
    # raw channels: channel k carries pair TRUE_PAIRS[k] plus its offset
    raw_p = np.stack([pairs[rep, TRUE_PAIRS[k] - 1] for k in range(3)], axis=1) + TRUE_OFFSETS
    Rm = rotation_from_vector(TRUE_MOUNT)
    rest = rest_reading(truth)
    W = s.base_wrench[rep]
    raw_base = np.concatenate([(W[:, :3] - rest[:3]) @ Rm, (W[:, 3:] - rest[3:]) @ Rm], axis=1)  # R^T w
    reading = tip_sensor_reading(truth, s.contact, s.tip_frame, s.tip_wrench)[rep]
    Rt = rotation_from_vector(TRUE_TIP_ROT)
    raw_tip = np.concatenate([reading[:, :3] @ Rt, reading[:, 3:] @ Rt], axis=1)
    frame = s.tip_frame[rep]
    rho = s.contact[rep] - truth.tip.length * frame[:, :, 2]
    point = rho + frame @ TRUE_TIP_SENSOR
    Rr = rotation_from_vector(TRUE_TRK_ROT)
    x_trk = (point - TRUE_TRK_OFF) @ Rr  # R^T (x - o)
    Q = np.einsum("ji,njk,kl->nil", Rr, frame, rotation_from_vector(TRUE_TS_ROT))
    q = Rotation.from_matrix(Q).as_quat()[:, [3, 0, 1, 2]]
    return Recording(Path("twin.csv"), t, raw_p, raw_base, raw_tip, x_trk, q, None)


@pytest.fixture(scope="module")
def outcome():
    rec = _twin_recording()
    return calibrate_setup(robot_from_dict(START), [rec],
                           extra=["pressure_offset1", "pressure_offset2", "pressure_offset3"], max_evaluations=20)


def test_channel_map_found(outcome):
    assert outcome.pairs == TRUE_PAIRS
    # the wrong-parity maps fit far worse than the right one
    best = min(outcome.pairs_cost.values())
    assert outcome.pairs_cost[(1, 2, 3)] > 10 * best


def test_modulus_and_layout(outcome):
    r = outcome.robot
    assert r.module.youngs_modulus == pytest.approx(TRUE_E, rel=0.01)  # started 30 % high
    assert r.chambers.layout_angle == pytest.approx(TRUE_LAYOUT, abs=0.3)


def test_pressure_offsets(outcome):
    np.testing.assert_allclose(outcome.robot.pressure.offsets, TRUE_OFFSETS, atol=60.0)  # Pa


def test_mount_and_tip_sensor_rotation(outcome):
    r = outcome.robot
    ang = np.degrees(Rotation.from_matrix(np.asarray(r.mount.rotation).T @ rotation_from_vector(TRUE_MOUNT))
                     .magnitude())
    assert ang < 0.3  # deg
    ang_t = np.degrees(Rotation.from_matrix(np.asarray(r.mount.tip_rotation).T @ rotation_from_vector(TRUE_TIP_ROT))
                       .magnitude())
    assert ang_t < 0.5


def test_tracker_registration(outcome):
    reg = outcome.robot.tracker.registration()  # the rig's: the file name plays no part
    ang = np.degrees(Rotation.from_matrix(np.asarray(reg.rotation).T @ rotation_from_vector(TRUE_TRK_ROT))
                     .magnitude())
    assert ang < 0.3
    np.testing.assert_allclose(reg.offset, TRUE_TRK_OFF, atol=3e-4)  # m
    np.testing.assert_allclose(reg.tip_sensor_offset, TRUE_TIP_SENSOR, atol=3e-4)


def test_standard_errors_reported(outcome):
    fit = outcome.fit
    assert len(fit.stderr) == len(fit.names)
    assert np.all(np.isfinite(fit.stderr))
    assert fit.rms["shooting.tracker_position_m"] < 1e-4  # noise-free twin


def test_values_round_trip():
    r = _truth()
    names = ["youngs_modulus", "layout_angle", "tracker_rz@x", "mount_rx"]
    r2 = apply_values(r, names, [90e3, -5.0, 33.0, 1.5])
    np.testing.assert_allclose(values_of(r2, names), [90e3, -5.0, 33.0, 1.5], rtol=1e-9, atol=1e-9)


def test_near_singular_direction_is_named():
    # a longer base connector moves the whole hanging module along z: on tracker data alone
    # it is the same as the tracker's z offset, and the fit must say so by name
    from dataclasses import replace

    from palpate.calibration.fit import blocks_for, calibrate

    rec = _twin_recording()
    rec = replace(rec, base=None, tip=None)
    robot = apply_values(_truth(), ["base_length"], [0.005])
    blocks = blocks_for([rec], shooting_samples=6)
    res = calibrate(robot, [rec], ["base_length", "tracker_oz"], blocks=blocks, max_evaluations=5)
    assert len(res.singular) == 1
    assert "base_length" in res.singular[0] and "tracker_oz" in res.singular[0]
