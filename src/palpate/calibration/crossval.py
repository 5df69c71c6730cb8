"""Cross-validation of a calibration by leaving one push out, and the model-error term it gives.

A push is a run of samples whose tip-sensor force (the cap's weight removed) exceeds
LOADED_FORCE; its window adds ``margin`` seconds either side. Fold k fits the whole
calibration (:func:`palpate.calibration.pipeline.calibrate_setup`) on every sample outside
window k and scores window k: each scored sample was never seen by the fit that scores it.
The pooled held-out tip-force residuals (base frame) give the ``[noise]`` model-error
covariance (:func:`palpate.calibration.coverage.model_error_covariance`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..config import RobotConfig
from ..io.recording import Recording
from .coverage import model_error_covariance
from .fit import CalibrationError
from .pipeline import calibrate_setup, free_mask
from .validation import LOADED_FORCE, SampleEstimator, error_metrics, validate_recording

__all__ = ["push_windows", "Fold", "CrossValidation", "leave_one_push_out", "pooled"]


def push_windows(robot: RobotConfig, rec: Recording, *, registration: str | None = None, margin: float = 1.5,
                 gap: float = 0.25) -> list[np.ndarray]:
    """Index arrays of each push's window: loaded samples (corrected tip force above LOADED_FORCE)
    closer than ``gap`` [s] joined into one push, widened by ``margin`` [s] either side."""
    loaded = np.flatnonzero(~free_mask(robot, rec, registration, LOADED_FORCE))
    if len(loaded) == 0:
        return []
    dt = float(np.median(np.diff(rec.t)))
    groups = np.split(loaded, np.flatnonzero(np.diff(loaded) > max(1, int(round(gap / dt)))) + 1)
    return [np.flatnonzero((rec.t >= rec.t[g[0]] - margin) & (rec.t <= rec.t[g[-1]] + margin)) for g in groups]


@dataclass(frozen=True)
class Fold:
    """One fold: the held-out window (indices into the recording), its metrics
    (:func:`error_metrics`, percentages of the fold's own peak), its base-frame tip-force
    residuals (n, 3) [N] and loaded mask (n,), and the fit's time [s]."""

    window: np.ndarray
    metrics: dict
    residual_base: np.ndarray
    loaded: np.ndarray
    seconds: float
    robot: RobotConfig


@dataclass(frozen=True)
class CrossValidation:
    """Folds and the model-error covariance (3, 3) [N², base frame] of their pooled residuals."""

    folds: list[Fold]
    model_tip_force_cov: np.ndarray


def leave_one_push_out(robot: RobotConfig, recordings: Sequence[Recording], scored: str, *,
                       remounts: dict[str, str] | None = None, extra: Sequence[str] = (),
                       windows: list[np.ndarray] | None = None, within: np.ndarray | None = None,
                       progress: Callable[[int, int], None] | None = None,
                       estimate: SampleEstimator, **kw) -> CrossValidation:
    """Leave one push of the recording named ``scored`` out at a time (module docstring).

    ``robot``: the starting config (each fold calibrates from it); ``windows``: the pushes'
    windows (default :func:`push_windows` with ``robot``, which must then know the tip sensor:
    pass the calibrated config's windows otherwise); ``within``: fit only on these samples of
    ``scored`` (a held-out split keeps its test part out of every fold); ``kw`` go to
    :func:`calibrate_setup`; ``estimate`` scores each fold (the estimation stage,
    :data:`~palpate.calibration.validation.SampleEstimator`).
    """
    import time

    rec = next((r for r in recordings if r.name == scored), None)
    if rec is None:
        raise CalibrationError(f"no recording named {scored!r} to cross-validate")
    if windows is None:
        windows = push_windows(robot, rec, registration=(remounts or {}).get(scored))
    if len(windows) < 2:
        raise CalibrationError(f"{rec.path}: leaving one push out needs at least 2 pushes; found {len(windows)}")
    base = np.arange(len(rec)) if within is None else np.asarray(within, dtype=int)
    folds = []
    for k, win in enumerate(windows):
        if progress is not None:
            progress(k, len(windows))
        t0 = time.time()
        fit_idx = np.setdiff1d(base, win)
        out = calibrate_setup(robot, recordings, extra=extra, remounts=remounts, index={scored: fit_idx}, **kw)
        res = validate_recording(out.robot, rec, registration=(remounts or {}).get(scored), index=win,
                                 estimate=estimate)
        m = error_metrics(res, win)
        resid = res.force_est_base[win] - res.force_meas_base[win]
        folds.append(Fold(win, m, resid, res.loaded[win] & (res.status[win] == 0), time.time() - t0, out.robot))
    allres = np.concatenate([f.residual_base for f in folds])
    return CrossValidation(folds, model_error_covariance(allres))


def pooled(folds: Sequence[Fold], key: str, weight: str = "loaded_samples") -> float:
    """Mean of ``metrics[key]["mean"]`` over folds, weighted by each fold's sample count
    (``loaded_samples`` or ``scored`` = samples − failed); every sample scored once."""
    num = den = 0.0
    for f in folds:
        m = f.metrics
        if m.get(key) is None:
            continue
        w = m["samples"] - m["failed"] if weight == "scored" else m[weight]
        num += m[key]["mean"] * w
        den += w
    return num / den if den else float("nan")
