"""The pieces of leave-one-push-out cross-validation and of the model-error term."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from palpate.calibration.coverage import model_error_covariance
from palpate.calibration.crossval import Fold, pooled, push_windows
from palpate.calibration.fit import CalibrationError
from palpate.config import robot_from_dict
from palpate.io.recording import Recording

ROBOT = {"module": {"length": 0.05, "outer_radius": 0.0125, "youngs_modulus": 1e5},
         "environment": {"gravity": [0, 0, 9.81]}}


def test_push_windows_join_and_widen():
    t = np.arange(100) * 0.1
    tip = np.zeros((100, 6))
    tip[20:30, 1] = 0.5  # push 1, 2.0-2.9 s
    tip[31:33, 1] = 0.5  # a 0.1 s dip below threshold joins it
    tip[60:70, 2] = -0.3  # push 2
    rec = Recording(Path("r.csv"), t, np.zeros((100, 3)), tip=tip)
    w = push_windows(robot_from_dict(ROBOT), rec, margin=0.5)
    assert len(w) == 2
    np.testing.assert_allclose([t[w[0][0]], t[w[0][-1]]], [1.5, 3.7], atol=1e-9)
    np.testing.assert_allclose([t[w[1][0]], t[w[1][-1]]], [5.5, 7.4], atol=1e-9)


def test_model_error_covariance_about_zero():
    rng = np.random.default_rng(0)
    e = rng.normal(0.0, [0.03, 0.02, 0.05], (20000, 3)) + [0.01, 0.0, 0.0]
    c = model_error_covariance(e)
    # a bias the fit left counts as error: 0.03² + 0.01² on x
    np.testing.assert_allclose(np.diag(c), [0.03**2 + 0.01**2, 0.02**2, 0.05**2], rtol=0.03)
    np.testing.assert_array_equal(c, c.T)
    with pytest.raises(CalibrationError, match="at least 3 residuals"):
        model_error_covariance(np.full((5, 3), np.nan))


def test_pooled_weights_every_sample_once():
    def fold(mean, n):
        return Fold(np.arange(n), {"tip_force_error_N": {"mean": mean}, "loaded_samples": n, "samples": n,
                                   "failed": 0}, np.zeros((n, 3)), np.ones(n, bool), 0.0, None)

    assert pooled([fold(0.1, 10), fold(0.04, 30)], "tip_force_error_N") == pytest.approx(0.055)
