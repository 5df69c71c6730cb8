"""A noisy twin with a known tip cap, base force-gain matrix and tracker registration:
calibration recovers each within 2 of its own standard errors (issue 19, item 7).

The twin is made with the shooting solver (docs/model.md §5): pressures and point pushes at
the tip give the true base wrench, shape and tip frame. The base sensor reads the force
through K⁻¹ (so that ``F_b = K f_s``), biased at rest; the tip sensor reads the contact force
plus the weight of a 4 g cap beyond it, turned by its mount rotation, biased at rest; the
tracker sees the tip sensor through its registration. Gaussian noise of known size (seed 0,
frozen before the first run) on every channel.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from palpate.calibration.fit import rest_reading
from palpate.calibration.params import GAIN_NAMES
from palpate.calibration.pipeline import calibrate_setup
from palpate.calibration.setup import rotation_from_vector
from palpate.config import robot_from_dict
from palpate.io.recording import Recording
from palpate.rod import solve, tip_sensor_reading

START = {
    "module": {"length": 0.044, "outer_radius": 0.0125, "inner_radius": 0.0045, "cap_length": 0.003,
               "youngs_modulus": 110e3, "density": 1820},
    "chambers": {"radius": 0.0025, "offset": 0.0085, "pair_half_angle": 20.3, "braid_angle": 86.2,
                 "fluid_density": 0.0},
    "tip": {"length": 0.0145, "mass": 0.0135, "com_offset": 0.007, "sensor_offset": 0.0145},
    "environment": {"gravity": [0.0, 0.0, 9.81]},
}
TRUE_E = 100e3
TRUE_K = np.array([[1.05, -0.08, 0.04], [0.06, 0.92, 0.05], [0.15, 0.30, 0.80]])
CAP_MASS = 0.004  # kg beyond the tip sensor
CAP_COM = np.array([0.0005, -0.0003, 0.003])  # m, tip-frame axes from the sensor origin
TIP_ROT = np.radians([2.0, -3.0, 5.0])
TRK_ROT = np.radians([1.0, -8.0, 20.0])
TRK_OFF = np.array([-0.012, -0.003, 0.14])
TIP_SENSOR = np.array([0.012, 0.002, 0.007])
TS_ROT = np.radians([-60.0, 160.0, -5.0])
NOISE = {"base_f": 0.004, "base_m": 4e-5, "tip_f": 0.003, "tip_m": 3e-5, "trk": 5e-5}


def _twin(seed: int = 0) -> Recording:
    rng = np.random.default_rng(seed)
    truth = robot_from_dict({**START, "module": {**START["module"], "youngs_modulus": TRUE_E}})
    kpa = 1e3
    levels = [(0, 0, 0), (60, 0, 0), (0, 60, 0), (0, 0, 60), (50, 40, 0), (0, 45, 55), (40, 0, 60), (80, 0, 0),
              (0, 70, 0), (0, 30, 80), (30, 30, 0), (0, 0, 40)]
    pushes = {1: [0.3, 0.0, -0.2], 4: [-0.2, 0.3, -0.3], 7: [0.0, -0.35, -0.1], 8: [-0.25, 0.2, -0.2],
              9: [0.3, 0.25, -0.4], 11: [0.0, 0.0, -0.5]}
    pairs = np.array(levels, float) * kpa
    tipload = np.zeros((len(levels), 6))
    for k, f in pushes.items():
        tipload[k, :3] = f
    s = solve(truth, pairs, tipload)
    assert s.converged.all()
    hold, dt = 20, 0.1
    rep = np.repeat(np.arange(len(levels)), hold)
    n = len(rep)
    t = np.arange(n) * dt
    rest = rest_reading(truth)
    W = s.base_wrench[rep] - rest  # biased at rest
    raw_base = np.concatenate([W[:, :3] @ np.linalg.inv(TRUE_K).T, W[:, 3:]], axis=1)
    raw_base += rng.normal(0, 1, (n, 6)) * np.r_[[NOISE["base_f"]] * 3, [NOISE["base_m"]] * 3]
    frame = s.tip_frame[rep]
    contact = tip_sensor_reading(truth, s.contact, s.tip_frame, s.tip_wrench)[rep]
    g = np.array([0.0, 0.0, 9.81])
    fcap = CAP_MASS * np.einsum("nji,j->ni", frame, g)
    reading = contact + np.concatenate([fcap, np.cross(CAP_COM, fcap)], axis=1)
    reading -= reading[:hold].mean(0)  # biased at rest (the first level: no pressure, no push)
    T = rotation_from_vector(TIP_ROT)
    raw_tip = np.concatenate([reading[:, :3] @ T, reading[:, 3:] @ T], axis=1)  # T^T reading
    raw_tip += rng.normal(0, 1, (n, 6)) * np.r_[[NOISE["tip_f"]] * 3, [NOISE["tip_m"]] * 3]
    rho = s.contact[rep] - truth.tip.length * frame[:, :, 2]
    point = rho + frame @ TIP_SENSOR
    Rr = rotation_from_vector(TRK_ROT)
    x_trk = (point - TRK_OFF) @ Rr + rng.normal(0, NOISE["trk"], (n, 3))
    Q = np.einsum("ji,njk,kl->nil", Rr, frame, rotation_from_vector(TS_ROT))
    q = Rotation.from_matrix(Q).as_quat()[:, [3, 0, 1, 2]]
    return Recording(Path("rig-day1.csv"), t, pairs[rep], raw_base, raw_tip, x_trk, q, None)


@pytest.fixture(scope="module")
def outcome():
    return calibrate_setup(robot_from_dict(START), [_twin()], extra=GAIN_NAMES,
                           max_evaluations=30)


def _z(outcome, name, truth):
    f = outcome.fit
    k = f.names.index(name)
    return (f.values[k] - truth) / f.stderr[k]


def test_base_gain_matrix_within_two_standard_errors(outcome):
    z = np.array([_z(outcome, f"base_gain_{a}{b}", TRUE_K["xyz".index(a), "xyz".index(b)])
                  for a in "xyz" for b in "xyz"])
    assert np.all(np.isfinite(z))
    assert np.all(np.abs(z) <= 2.0), z


def test_tip_cap_within_two_standard_errors(outcome):
    tip = outcome.tip_sensor
    assert abs(tip.mass - CAP_MASS) <= 2 * tip.mass_se, (tip.mass, tip.mass_se)


def test_tip_cap_centre_and_rotation_within_three_standard_errors(outcome):
    # beyond the quantities the issue names: six more components; at 2 se each, 22 checks
    # of a perfect estimator would all pass only a third of the time, so these get 3 se
    tip = outcome.tip_sensor
    assert np.all(np.abs(tip.com - CAP_COM) <= 3 * tip.com_se), (tip.com, tip.com_se)
    err = Rotation.from_matrix(rotation_from_vector(TIP_ROT).T @ tip.rotation).as_rotvec(degrees=True)
    assert np.all(np.abs(err) <= 3 * tip.rotation_se_deg), (err, tip.rotation_se_deg)


def test_rig_registration_within_two_standard_errors(outcome):
    # the recording's file name plays no part: the fit fills the rig's [tracker]
    reg = outcome.robot.tracker.registration()
    assert outcome.robot.tracker.calibrated and not outcome.robot.tracker.recordings
    for k, a in enumerate("xyz"):
        assert abs(_z(outcome, f"tracker_o{a}", TRK_OFF[k])) <= 2.0
        assert abs(_z(outcome, f"tracker_s{a}", TIP_SENSOR[k])) <= 2.0
    np.testing.assert_allclose(reg.offset, TRK_OFF, atol=1e-3)
