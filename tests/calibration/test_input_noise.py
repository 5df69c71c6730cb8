"""The input noise ``palpate calibrate --input-noise`` measures (errors in variables): white
noise of known size on a twin recording comes back from its quiet samples."""

from __future__ import annotations

import numpy as np
import pytest

from palpate.calibration.pipeline import input_noise
from palpate.config import load_robot
from palpate.sim import load_phantom
from palpate.sim.reality import RealityConfig
from palpate.sim.rig_recording import TRACKER_NOISE, rig_recording

EXTRA = (0.02, 0.015, 0.03, 0.0, 0.0, 0.0)
P_EXTRA = (300.0, 200.0, 400.0)


@pytest.fixture(scope="module")
def noisy():
    sensors = load_phantom("phantom").sensors
    real = RealityConfig(base_noise_std=EXTRA, pressure_noise_std=P_EXTRA)
    rec, _ = rig_recording(load_robot("stiff-flop"), real, sensors, 8)
    return rec, sensors


def test_white_noise_of_every_channel_comes_back(noisy):
    rec, sensors = noisy
    sb, sp, (tip, pos, ang) = input_noise(rec)
    # the truth: the reality's extra noise on top of the datasheet's (independent, in quadrature)
    true_b = np.hypot(EXTRA, sensors.base.noise_std)
    true_p = np.hypot(P_EXTRA, sensors.pressure.noise_std)
    np.testing.assert_allclose(sb[:3], true_b[:3], rtol=0.15)  # ~350 pairs: MAD's 1-sigma ~ 5 %
    np.testing.assert_allclose(sp, true_p, rtol=0.15)
    assert tip == pytest.approx(np.mean(sensors.tip.noise_std[:3]), rel=0.25)  # quantised at 1/320 N
    assert pos == pytest.approx(TRACKER_NOISE[0], rel=0.15)
    assert ang == pytest.approx(TRACKER_NOISE[1], rel=0.15)


def test_too_few_quiet_samples_is_an_error(noisy):
    from palpate.calibration.fit import CalibrationError

    rec, _ = noisy
    with pytest.raises(CalibrationError, match="consecutive quiet samples"):
        input_noise(rec, np.arange(0, 40, 2))  # no two consecutive
