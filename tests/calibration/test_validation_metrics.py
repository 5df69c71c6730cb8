"""validate's metrics on constructed cases, and bad input naming what is missing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from palpate.calibration.fit import CalibrationError, blocks_for
from palpate.calibration.validation import ValidationResult, error_metrics, nearest_samples, stats, validate_recording
from palpate.config import robot_from_dict
from palpate.estimation import estimate_samples
from palpate.io.errors import RunFileError
from palpate.io.recording import Recording, read_recording


def _case():
    t = np.arange(5) * 0.1
    pos_m = np.zeros((5, 3))
    # position errors 1, 2, 3, 4, 10 mm along x
    pos_e = np.array([[1e-3, 0, 0], [0, 2e-3, 0], [0, 0, 3e-3], [4e-3, 0, 0], [1e-2, 0, 0]])
    f_m = np.array([[0, 0, 0.05], [0, 0, 0.2], [0.5, 0, 0], [0, 1.0, 0], [0, 0, 0.0]])
    f_e = f_m + np.array([[0.01, 0, 0], [0, 0.02, 0], [0, 0, 0.03], [0.04, 0, 0], [0, 0, 0.05]])
    ang = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    return ValidationResult("forward", t, np.zeros(5, int), pos_e, pos_m, f_e, f_m, ang)


def test_metrics_exact():
    m = error_metrics(_case())
    assert m["mode"] == "forward" and m["samples"] == 5 and m["failed"] == 0
    p = m["tip_position_error_mm"]
    assert p["mean"] == pytest.approx(4.0) and p["median"] == pytest.approx(3.0) and p["max"] == pytest.approx(10.0)
    assert p["p95"] == pytest.approx(np.percentile([1, 2, 3, 4, 10], 95))
    # loaded (> 0.1 N): samples 1, 2, 3 with errors 0.02, 0.03, 0.04
    f = m["tip_force_error_N"]
    assert f["mean"] == pytest.approx(0.03) and f["max"] == pytest.approx(0.04)
    assert m["tip_force_error_N_all"]["mean"] == pytest.approx(0.03)  # (0.01+…+0.05)/5
    assert m["tip_force_error_pct"]["mean"] == pytest.approx(3.0)  # 0.03 N of a 1.0 N peak
    assert m["tip_orientation_error_deg"]["median"] == pytest.approx(3.0)


def test_metrics_at_instants_and_failed_samples():
    res = _case()
    res = ValidationResult(res.mode, res.t, np.array([0, 0, 1, 0, 0]), *[getattr(res, k) for k in
                           ("position_est", "position_meas", "force_est", "force_meas", "angle_err")])
    idx = nearest_samples(res.t, [0.21, 0.29, 0.0])
    assert list(idx) == [2, 3, 0]
    m = error_metrics(res, idx)
    assert m["samples"] == 3 and m["failed"] == 1
    assert m["tip_position_error_mm"]["mean"] == pytest.approx(2.5)  # samples 3 and 0


def test_unmeasured_is_null():
    res = ValidationResult("shooting", np.arange(3.0), np.zeros(3, int), np.zeros((3, 3)), np.zeros((3, 3)),
                           None, None, None)
    m = error_metrics(res)
    assert m["tip_force_error_N"] is None and m["tip_force_error_N_all"] is None
    assert m["tip_force_error_pct"] is None and m["tip_orientation_error_deg"] is None
    assert stats([]) is None


ROBOT = {"module": {"length": 0.05, "outer_radius": 0.0125, "youngs_modulus": 1e5},
         "environment": {"gravity": [0, 0, 9.81]}}


def test_no_usable_columns():
    rec = Recording(Path("p.csv"), np.arange(3.0), np.zeros((3, 3)))
    with pytest.raises(CalibrationError, match="no usable column set.*p: pressures only"):
        blocks_for([rec])
    with pytest.raises(CalibrationError, match="neither tracker columns"):
        validate_recording(robot_from_dict(ROBOT), rec, estimate=estimate_samples)


def test_mismatched_lengths():
    with pytest.raises(ValueError, match="base has 2 rows but t has 3"):
        Recording(Path("p.csv"), np.arange(3.0), np.zeros((3, 3)), base=np.zeros((2, 6)))


def test_partial_column_set(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("t,p1,p2,p3,em_tip_x,em_tip_y\n0,0,0,0,0,0\n")
    with pytest.raises(RunFileError, match="r.csv.*tracker columns come as a set.*missing em_tip_z"):
        read_recording(p)


def test_missing_pressures(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("t,p1,p2\n0,0,0\n")
    with pytest.raises(RunFileError, match="missing required column 'p3'"):
        read_recording(p)


def test_bad_cell_named(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("t,p1,p2,p3\n0,0,0,0\n0.1,0,x,0\n")
    with pytest.raises(RunFileError, match="line 3.*p2"):
        read_recording(p)


def test_forward_mode_needs_base():
    rec = Recording(Path("p.csv"), np.arange(3.0), np.zeros((3, 3)), tracker_tip=np.zeros((3, 3)))
    with pytest.raises(CalibrationError, match="forward mode needs the base F/T columns"):
        validate_recording(robot_from_dict(ROBOT), rec, "forward", estimate=estimate_samples)
