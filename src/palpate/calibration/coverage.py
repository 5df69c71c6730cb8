"""Coverage of the per-sample σ on a recording with a tip sensor (docs/uncertainty.md).

The tip sensor is an independent measurement of the tip force: the fraction of samples
whose measured force lies within 1σ / 2σ of the estimate, per component, says whether the
propagated input noise accounts for the estimate's error on real data.
"""

from __future__ import annotations

import numpy as np

from ..config import RobotConfig
from ..io.recording import Recording
from ..noise import NoiseConfig, noise_from_rest
from ..rod import estimate
from ..rod.uncertainty import UncertaintyFlag, estimate_uncertainty
from .fit import CalibrationError
from .setup import base_reading, pair_pressures, registration_of, tip_reading, tracked_tip
from .validation import LOADED_FORCE

__all__ = ["rest_noise", "tip_force_coverage", "model_error_covariance"]


def rest_noise(robot: RobotConfig, rec: Recording, t_end: float) -> NoiseConfig:
    """The white ``[noise]`` of the estimator's inputs (base frame, after the mount and
    moment scale of ``robot``) from the samples before ``t_end`` [s], a rest segment."""
    if rec.base is None:
        raise CalibrationError(f"{rec.path}: a rest segment needs the base F/T columns (base_fx … base_mz)")
    rest = np.flatnonzero(rec.t < t_end)
    return noise_from_rest(base_reading(robot, rec.base[rest]), pair_pressures(robot, rec.pressures[rest]))


def tip_force_coverage(robot: RobotConfig, rec: Recording, noise: NoiseConfig | None = None, *,
                       index=None, include_model: bool = True, registration: str | None = None) -> dict:
    """Per-component 1σ / 2σ coverage of the tip force, all samples and pushed ones.

    The tip-sensor force (the cap's weight removed) is put into the base frame with the
    tracked tip frame (the estimated one without a tracker orientation) and compared with the
    estimated tip force and its σ (white plus bias, plus the ``[noise]`` model-error term
    unless ``include_model`` is False). Samples whose estimate or Jacobian failed are left
    out and counted in ``failed``.

    Returns
    -------
    dict with ``samples``, ``failed``, ``pushed`` (corrected tip force > LOADED_FORCE), and for
    ``all`` and ``pushed_part``: ``cover1``, ``cover2`` (3,) fractions for fx, fy, fz,
    ``sigma_median_N`` (3,), ``error_rms_N`` (3,); plus the arrays ``sigma`` (N, 3),
    ``error`` (N, 3) and ``pushed_mask`` (N,) over the samples used.
    """
    if rec.base is None or rec.tip is None:
        raise CalibrationError(f"{rec.path}: coverage needs base F/T columns and tip F/T columns")
    idx = np.arange(len(rec)) if index is None else np.asarray(index, dtype=int)
    w = base_reading(robot, rec.base[idx])
    p = pair_pressures(robot, rec.pressures[idx])
    u = estimate_uncertainty(robot, w, p, noise, include_model=include_model)
    e = estimate(robot, w, p)
    ok = (u.flag != UncertaintyFlag.FAILED) & (u.status == 0) & e.ok & np.isfinite(u.std[:, 3:6]).all(axis=1)
    frame = np.where(ok[:, None, None], e.tip_frame, np.eye(3))
    if rec.tracker_quat is not None and robot.tracker is not None:
        _, frame = tracked_tip(registration_of(robot, registration), rec.tracker_tip[idx], rec.tracker_quat[idx])
    reading = tip_reading(robot, rec.tip[idx], frame)
    f_meas = np.einsum("nij,nj->ni", frame, reading[:, :3])
    sigma = u.std[ok, 3:6]
    err = u.values[ok, 3:6] - f_meas[ok]
    pushed = np.linalg.norm(reading[ok, :3], axis=1) > LOADED_FORCE

    def part(m):
        if not m.any():
            return None
        z = np.abs(err[m]) / sigma[m]
        return {"samples": int(m.sum()), "cover1": (z <= 1).mean(axis=0), "cover2": (z <= 2).mean(axis=0),
                "sigma_median_N": np.median(sigma[m], axis=0), "error_rms_N": np.sqrt((err[m] ** 2).mean(axis=0))}

    return {"samples": int(len(idx)), "failed": int((~ok).sum()), "pushed": int(pushed.sum()),
            "all": part(np.ones(len(sigma), bool)), "pushed_part": part(pushed),
            "sigma": sigma, "error": err, "pushed_mask": pushed, "ok_index": idx[ok]}


def model_error_covariance(errors: np.ndarray) -> np.ndarray:
    """The model-error term (3, 3) of ``[noise]`` from cross-validated residuals (n, 3):
    their covariance about zero (a bias the fit left counts as error), symmetric."""
    e = np.asarray(errors, dtype=float)
    e = e[np.all(np.isfinite(e), axis=1)]
    if len(e) < 3:
        raise CalibrationError(f"a model-error covariance needs at least 3 residuals; got {len(e)}")
    c = e.T @ e / len(e)
    return 0.5 * (c + c.T)
