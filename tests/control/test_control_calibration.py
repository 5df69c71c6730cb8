"""The controller applies a calibrated config's set-up tables (docs/control.md §2).

A spring surface (the model's own tissue, closed form) seen through a base sensor with a
known force-gain matrix and pressure transmitters with known offsets: the nominal config
holds the *estimate* at the set-point and so presses too hard; the config that carries the
inverse gain and the offsets (what ``palpate calibrate`` writes into ``[mount]`` and
``[pressure]``) holds the true force. And the free-air fit on the first move finds the
offsets by itself.
"""

from __future__ import annotations

import numpy as np
import pytest
from controltest_util import SpringPlant, SpringSurface

from palpate.control.controller import HybridController, Phase
from palpate.control.loop import run_loop
from palpate.control.settings import ControlSettings, Lane, SweepPlan
from palpate.estimation.inputs import RigInputs

H, K, F_SET = 0.0935, 500.0, 0.4
#: the sensor's true gain (reading = G x true force): z reads 20 % low, with cross-talk
GAIN = np.array([[1.0, 0.0, 0.05], [0.0, 1.0, 0.0], [0.05, 0.03, 0.8]])
P_OFFSETS = np.array([700.0, -500.0, 400.0])  # [Pa] reading = true + offset


class SensorPlant(SpringPlant):
    """The spring plant read through a biased base sensor (gain ``GAIN`` on the forces) and
    offset pressure transmitters."""

    def __init__(self, robot, surface, gain=GAIN, offsets=(0.0, 0.0, 0.0), line=0.0):
        super().__init__(robot, surface)
        self.gain, self.offsets = np.asarray(gain, float), np.asarray(offsets, float)
        self.line = float(line)  # [N/Pa] the lines' pull on fz per Pa of the summed pressures
        self.pressure_sum = []

    def step(self, command, dt):
        t, b, p = super().step(command, dt)
        b = b.copy()
        b[:3] = self.gain @ b[:3]
        b[2] += self.line * float(np.sum(p))
        self.pressure_sum.append(float(np.sum(p)))
        return t, b, p + self.offsets


def _calibrated(robot, gain=GAIN, offsets=(0.0, 0.0, 0.0)):
    K_inv = tuple(tuple(float(v) for v in row) for row in np.linalg.inv(gain))
    return robot.model_copy(update={
        "mount": robot.mount.model_copy(update={"force_gain": K_inv}),
        "pressure": robot.pressure.model_copy(update={"offsets": tuple(float(v) for v in offsets)})})


def _track_force(ctl_robot, plant_robot, offsets=(0.0, 0.0, 0.0), pressure_tare=False, gain=GAIN, line=0.0,
                 pressures=False):
    plant = SensorPlant(plant_robot, SpringSurface(H, K), gain=gain, offsets=offsets, line=line)
    plan = SweepPlan((Lane((0.0, -0.001), (0.0, 0.001), F_SET),), H)
    # short strokes and a 500 Hz loop: a second of probing, the test's cost
    s = ControlSettings(tissue_stiffness=K, pressure_tare=pressure_tare, start_clearance=0.0005,
                        lift_height=0.0005, force_ramp_time=0.15, settle_time=0.1)
    ctl = HybridController(ctl_robot, plan, s)
    tr = run_loop(ctl, plant, dt=2e-3, max_time=3.0)
    assert ctl.phase == Phase.DONE and not tr.vented
    track = tr.phase == int(Phase.TRACK)
    assert track.sum() > 100
    if pressures:
        return ctl, np.asarray(plant.force)[track], np.asarray(plant.pressure_sum)[track]
    return ctl, np.asarray(plant.force)[track]


def test_rig_inputs_are_the_stages_map(robot):
    """The per-sample affine map equals raw_to_model (the estimation stage's) on any sample,
    and a config without set-up tables passes the channels through bit for bit."""
    from palpate.calibration.setup import raw_to_model, rotation_from_vector

    R = rotation_from_vector([0.02, -0.015, 0.3])
    rob = robot.model_copy(update={
        "mount": robot.mount.model_copy(update={
            "rotation": tuple(map(tuple, R)), "force_gain": tuple(map(tuple, GAIN)), "force_scale": 1.02,
            "moment_scale": 0.3, "offset": (0.001, -0.002, 0.0005)}),
        "bias": robot.bias.model_copy(update={"base": (0.01, -0.02, 0.03, 1e-4, -2e-4, 3e-5)}),
        "pressure": robot.pressure.model_copy(update={"offsets": (100.0, -200.0, 300.0), "pairs": (2, 3, 1)})})
    m = RigInputs(rob)
    assert m.maps_base and m.maps_pressure
    rng = np.random.default_rng(3)
    b, p = rng.normal(size=(20, 6)), rng.uniform(0, 8e4, size=(20, 3))
    bw, pr = raw_to_model(rob, b, p)
    for k in range(20):
        np.testing.assert_allclose(m.base(b[k]), bw[k], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(m.pressures(p[k]), pr[k], rtol=1e-12, atol=1e-9)
    plain = RigInputs(robot)
    assert not plain.maps_base and not plain.maps_pressure
    np.testing.assert_array_equal(plain.base(b[0]), b[0])
    np.testing.assert_array_equal(plain.pressures(p[0]), p[0])


def _rms(f):
    return float(np.sqrt(np.mean((f - F_SET) ** 2))) / F_SET


def test_calibrated_gain_holds_the_true_force(robot):
    """Nominal: the estimate reads z 20 % low, so the true force overshoots by ≈ 1/0.8; the
    config with the inverse gain (``[mount] force_gain``) holds it within 2 % RMS."""
    _, f_nom = _track_force(robot, robot)
    _, f_cal = _track_force(_calibrated(robot), robot)
    assert np.mean(f_nom) / F_SET > 1.15
    assert _rms(f_nom) > 0.15
    assert _rms(f_cal) < 0.02


def test_pressure_offsets_by_the_table_or_by_the_tare(robot):
    """Transmitter offsets of 400-700 Pa: a calibrated config's ``[pressure] offsets`` take
    them off; or the tare at the vent reads them (to 1 Pa on these ideal sensors)."""
    _, f_tab = _track_force(_calibrated(robot, offsets=P_OFFSETS), robot, offsets=P_OFFSETS)
    assert _rms(f_tab) < 0.02
    ctl, f_tare = _track_force(_calibrated(robot), robot, offsets=P_OFFSETS, pressure_tare=True)
    np.testing.assert_allclose(ctl.pressure_offsets, P_OFFSETS, atol=1.0)
    assert _rms(f_tare) < 0.02


def test_lines_pull_taken_off_by_mount_line_force(robot):
    """Pressure lines pulling on the base fz by 1e-6 N/Pa of the summed pressures (about 3x the
    tmtdyn preset's): tared at the vent, the nominal config reads the pull as less tip force and
    presses harder by about c·Σp; ``[mount] line_force`` takes it off per sample (the
    controller passes the raw pressures to RigInputs), and the force is held within 2 % RMS."""
    c, eye = 1e-6, np.eye(3)
    _, f_nom, ps = _track_force(robot, robot, gain=eye, line=c, pressures=True)
    over = c * float(np.mean(ps)) / F_SET
    assert over > 0.05
    assert np.mean(f_nom) / F_SET - 1 == pytest.approx(over, rel=0.3)
    rob = robot.model_copy(update={"mount": robot.mount.model_copy(update={"line_force": (0.0, 0.0, c)})})
    _, f_cal = _track_force(rob, robot, gain=eye, line=c)
    assert _rms(f_cal) < 0.02


def test_controller_refuses_a_channel_permutation(robot):
    rob = robot.model_copy(update={"pressure": robot.pressure.model_copy(update={"pairs": (2, 1, 3)})})
    plan = SweepPlan((Lane((0.0, 0.0), (0.0, 0.001), F_SET),), H)
    with pytest.raises(ValueError, match="pairs"):
        HybridController(rob, plan)
