"""How well a sweep was controlled: force and path errors over the tracking phases, and
the control step's compute time (docs/control.md §6). Pure functions over arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .controller import Phase

__all__ = ["TrackingMetrics", "tracking_metrics"]


@dataclass(frozen=True)
class TrackingMetrics:
    """Figures of one sweep (NaN where there was no tracking sample).

    force_rms_error_pct : RMS over the tracking samples of (F_n - F*)/F* [%]
    force_mean_error_pct : mean of the same [%] (a bias)
    path_error_mean_mm, path_error_p95_mm : distance (x, y) of the contact point from
        its set-point [mm]
    tracking_samples : how many samples the figures are over
    probing_time_s : the whole sweep's time [s] (moves, approaches, lift-offs included)
    step_median_us, step_p99_us : the controller's compute time per sample [µs]
    """

    force_rms_error_pct: float
    force_mean_error_pct: float
    path_error_mean_mm: float
    path_error_p95_mm: float
    tracking_samples: int
    probing_time_s: float
    step_median_us: float
    step_p99_us: float


def tracking_metrics(t, phase, set_xy, set_force, contact_xy, force, step_ns) -> TrackingMetrics:
    """Figures of a sweep from its per-sample arrays (N rows).

    Parameters
    ----------
    t (N,) [s]; phase (N,) :class:`~palpate.control.controller.Phase` values;
    set_xy (N, 2) the contact point's set-point [m]; set_force (N,) the force set-point [N];
    contact_xy (N, 2) and force (N,): the contact point [m] and normal force [N] scored
    (the twin's truth, never the controller's own estimate); step_ns (N,) compute time
    per sample [ns], 0 where none ran.
    """
    phase = np.asarray(phase)
    trk = (phase == int(Phase.TRACK)) & np.isfinite(np.asarray(force, float))
    n = int(trk.sum())
    ns = np.asarray(step_ns, float)
    ns = ns[ns > 0]
    med = float(np.median(ns)) / 1e3 if ns.size else float("nan")
    p99 = float(np.percentile(ns, 99)) / 1e3 if ns.size else float("nan")
    T = float(np.asarray(t)[-1]) if len(t) else 0.0
    if n == 0:
        nan = float("nan")
        return TrackingMetrics(nan, nan, nan, nan, 0, T, med, p99)
    F = np.asarray(force, float)[trk]
    Fs = np.asarray(set_force, float)[trk]
    rel = (F - Fs) / Fs
    d = np.hypot(*(np.asarray(contact_xy, float)[trk] - np.asarray(set_xy, float)[trk]).T)
    return TrackingMetrics(float(100 * np.sqrt(np.mean(rel ** 2))), float(100 * np.mean(rel)),
                           float(1e3 * np.mean(d)), float(1e3 * np.percentile(d, 95)), n, T, med, p99)
