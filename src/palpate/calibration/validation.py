"""Estimates of a recording against every independent measurement it carries.

Pure functions: :func:`validate_recording` runs the model on a recording and
:func:`error_metrics` turns the paired arrays into the figures ``palpate validate`` reports.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config import RobotConfig
from ..io.recording import Recording
from ..rod import estimate as forward_shape
from ..rod import solve, tip_sensor_reading, tip_wrench_from_sensor
from .fit import CalibrationError
from .setup import (
    model_tracker_point,
    pair_pressures,
    registration_of,
    rotation_angle_deg,
    tip_reading,
    tracked_tip,
)

__all__ = ["ValidationResult", "validate_recording", "error_metrics", "stats", "nearest_samples",
           "LOADED_FORCE", "SampleEstimator"]

#: ``f(robot, base_raw (N,6), pressures_raw (N,3), *, shape_points=0)`` -> an object with
#: ``contact (N,3)``, ``tip_wrench (N,6)``, ``tip_frame (N,3,3)``, ``status (N,)`` and
#: ``shape (N,M,3)`` or None: the estimation stage's batch road from the raw channels
#: (:func:`palpate.estimation.estimate_samples`, which this layer may not import: it is
#: passed in)
SampleEstimator = Callable

#: a tip sensor reading above this [N] counts as loaded
LOADED_FORCE = 0.1


def stats(err) -> dict | None:
    """{mean, median, p95, max} of the finite entries of ``err``, or None when there are none."""
    e = np.asarray(err, dtype=float)
    e = e[np.isfinite(e)]
    if e.size == 0:
        return None
    return {"mean": float(e.mean()), "median": float(np.median(e)), "p95": float(np.percentile(e, 95)),
            "max": float(e.max())}


def nearest_samples(t, instants) -> np.ndarray:
    """Indices of the samples nearest each instant [s]."""
    t = np.asarray(t, dtype=float)
    return np.array([int(np.argmin(np.abs(t - x))) for x in instants], dtype=int)


@dataclass(frozen=True)
class ValidationResult:
    """Paired estimate and measurement arrays of one recording (base frame, SI), NaN where absent.

    ``position_est`` / ``position_meas`` (N, 3): tracker point; ``force_est`` / ``force_meas``
    (N, 3): tip-sensor force in the model's tip-frame axes (measured: the cap's weight removed);
    ``angle_err`` (N,) [deg]: model tip frame vs tracked tip frame; ``status`` (N,) int,
    0 = the model gave a solution; ``shape`` (N, M, 3) backbone or None;
    ``force_est_base`` / ``force_meas_base`` (N, 3): the tip force in the base frame (measured:
    turned by the tracked tip frame where there is one, else by the model's).
    """

    mode: str
    t: np.ndarray
    status: np.ndarray
    position_est: np.ndarray | None
    position_meas: np.ndarray | None
    force_est: np.ndarray | None
    force_meas: np.ndarray | None
    angle_err: np.ndarray | None
    shape: np.ndarray | None = None
    force_est_base: np.ndarray | None = None
    force_meas_base: np.ndarray | None = None

    @property
    def loaded(self) -> np.ndarray:
        """(N,) bool: the (corrected) tip-sensor force above LOADED_FORCE; all False without one."""
        if self.force_meas is None:
            return np.zeros(len(self.t), bool)
        return np.linalg.norm(self.force_meas, axis=1) > LOADED_FORCE


def _along_across(err: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|error| along the measured force's direction and across it (n,), [N]."""
    n = np.linalg.norm(ref, axis=1, keepdims=True)
    d = ref / np.where(n > 0, n, 1.0)
    along = np.sum(err * d, axis=1)
    across = np.linalg.norm(err - along[:, None] * d, axis=1)
    return np.abs(along), across


def error_metrics(res: ValidationResult, index=None) -> dict:
    """The figures of a validation: the keys ``palpate validate --json`` prints.

    ``index`` restricts them to those samples (``--at``, a fold); percentages are of the
    peak force within them. Errors of samples the model could not solve are not averaged;
    their number is ``failed``. ``*_loaded`` keys: samples whose corrected tip-sensor force
    exceeds LOADED_FORCE (pushed).
    """
    n = len(res.t)
    idx = np.arange(n) if index is None else np.asarray(index, dtype=int)
    ok = res.status[idx] == 0
    out: dict = {"mode": res.mode, "samples": int(len(idx)), "failed": int(np.count_nonzero(~ok))}
    pos = force = force_all = pct = ang = None
    loaded = ok & res.loaded[idx]
    pe = None
    if res.position_est is not None and res.position_meas is not None:
        pe = np.linalg.norm(res.position_est[idx] - res.position_meas[idx], axis=1) * 1e3
        pos = stats(pe[ok])
    if res.force_est is not None and res.force_meas is not None:
        e = res.force_est[idx] - res.force_meas[idx]
        en = np.linalg.norm(e, axis=1)
        force = stats(en[loaded])
        force_all = stats(en[ok])
        peak = float(np.nanmax(np.linalg.norm(res.force_meas[idx], axis=1)))
        if force is not None and peak > 0:
            pct = {k: 100.0 * v / peak for k, v in force.items()}
        out["tip_force_peak_N"] = peak
        out["loaded_samples"] = int(np.count_nonzero(loaded))
        if pe is not None:
            out["tip_position_error_mm_loaded"] = stats(pe[loaded])
        along, across = _along_across(e[loaded], res.force_meas[idx][loaded])
        out["tip_force_error_along_N_loaded"] = stats(along)
        out["tip_force_error_across_N_loaded"] = stats(across)
        if res.force_est_base is not None and res.force_meas_base is not None:
            eb = np.linalg.norm(res.force_est_base[idx] - res.force_meas_base[idx], axis=1)
            out["tip_force_error_base_frame_N_loaded"] = stats(eb[loaded])
        if res.angle_err is not None:
            out["tip_orientation_error_deg_loaded"] = stats(res.angle_err[idx][loaded])
    if res.angle_err is not None:
        ang = stats(res.angle_err[idx][ok])
    out.update(tip_position_error_mm=pos, tip_force_error_N=force, tip_force_error_N_all=force_all,
               tip_force_error_pct=pct, tip_orientation_error_deg=ang)
    return out


def validate_recording(robot: RobotConfig, rec: Recording, mode: str | None = None, *,
                       estimate: SampleEstimator, shape_points: int = 0, index=None,
                       registration: str | None = None) -> ValidationResult:
    """Run the model on a recording in ``mode`` (``forward`` when base readings exist, else
    ``shooting``) and pair its outputs with the recording's measurements.

    ``estimate`` is the estimation stage (:data:`SampleEstimator`,
    :func:`palpate.estimation.estimate_samples`): the forward mode estimates the raw
    channels through it, as ``palpate estimate`` does.

    ``registration``: None scores the tracker against the rig's ``[tracker]``; a name, against
    the remount ``[tracker.recordings.NAME]``. A recording with tracker columns and a config
    whose tracker was never calibrated raises :class:`palpate.config.UncalibratedTrackerError`
    before any model runs. Shooting uses the measured tip load when the recording has a tip
    sensor (its frame taken from a first solve with zero load, then solved again), else zero
    tip load. ``index`` runs only those samples (the rest are NaN with status -1).
    """
    if mode is None:
        mode = "forward" if rec.base is not None else "shooting"
    if mode not in ("forward", "shooting"):
        raise CalibrationError(f"mode must be 'forward' or 'shooting'; got {mode!r}")
    if mode == "forward" and rec.base is None:
        raise CalibrationError(f"{rec.path}: forward mode needs the base F/T columns (base_fx … base_mz)")
    if rec.tracker_tip is None and rec.tip is None:
        raise CalibrationError(f"{rec.path}: nothing to validate against: the recording has neither tracker "
                               "columns (em_tip_x, em_tip_y, em_tip_z) nor tip F/T columns (tip_fx … tip_mz)")
    reg = registration_of(robot, registration) if rec.tracker_tip is not None else None
    mframe = x = None
    if reg is not None:
        x, mframe = tracked_tip(reg, rec.tracker_tip, rec.tracker_quat)
    n = len(rec)
    idx = np.arange(n) if index is None else np.asarray(index, dtype=int)
    shape = None
    if mode == "forward":
        e = estimate(robot, rec.base[idx], rec.pressures[idx], shape_points=shape_points)
        contact, frame, wrench, ok = e.contact, e.tip_frame, e.tip_wrench, np.asarray(e.status) == 0
        shape = e.shape
    else:
        p = pair_pressures(robot, rec.pressures[idx])
        s = solve(robot, p, np.zeros((len(idx), 6)))
        if rec.tip is not None:
            # the measured force is in the tip frame, which the solve itself moves: a few
            # fixed-point rounds; a point push, so the moment about the contact point is zero
            for _ in range(3):
                frame0 = np.where(s.converged[:, None, None], s.tip_frame, np.eye(3))
                reading = tip_reading(robot, rec.tip[idx], mframe[idx] if mframe is not None else frame0)
                reading[:, 3:] = 0.0
                load = tip_wrench_from_sensor(robot, frame0, reading)
                load[:, 3:] = 0.0
                s = solve(robot, p, load)
        contact, frame, wrench, ok = s.contact, s.tip_frame, s.tip_wrench, s.converged
        if shape_points:
            # the backbone of the solved state (its base reading is already in the model's
            # frame: not a recording's raw channels, so not through the stage)
            shape = forward_shape(robot, s.base_wrench, p, shape_points=shape_points).shape
    status_sub = np.where(ok, 0, 1)

    def full(a):
        out = np.full((n, *a.shape[1:]), np.nan)
        out[idx] = a
        return out

    status = np.full(n, -1)
    status[idx] = status_sub
    pos_est = pos_meas = f_est = f_meas = ang = fb_est = fb_meas = None
    if reg is not None:
        pos_est = full(model_tracker_point(robot, reg, contact, frame))
        pos_meas = x
        if mframe is not None:
            ang = np.full(n, np.nan)
            ang[idx] = rotation_angle_deg(mframe[idx], frame)
    if rec.tip is not None:
        model_frame = full(np.where(ok[:, None, None], frame, np.nan))
        ref = mframe if mframe is not None else model_frame
        f_meas = tip_reading(robot, rec.tip, np.where(np.isfinite(ref), ref, np.eye(3)))[:, :3]
        f_meas = np.where(np.isfinite(ref).all(axis=(1, 2))[:, None], f_meas, np.nan)
        f_est = full(tip_sensor_reading(robot, contact, frame, wrench)[:, :3])
        fb_est = full(wrench[:, :3])
        fb_meas = np.einsum("nij,nj->ni", ref, f_meas)
    if shape is not None:
        shape = full(shape)
    return ValidationResult(mode, rec.t, status, pos_est, pos_meas, f_est, f_meas, ang, shape, fb_est, fb_meas)
