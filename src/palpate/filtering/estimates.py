"""Smoothing of estimates with their per-sample covariance (``palpate estimate --smooth``).

The filter runs on the white part of the covariance (``cov_white``): only that part is
independent from sample to sample. The per-recording bias part passes through any
average unchanged, so it is added back to the smoothed covariance (docs/uncertainty.md).
"""

from __future__ import annotations

import numpy as np

from ..rod.uncertainty import Uncertainty
from .kalman import DEFAULT_LAG, SMOOTHING_METHODS, process_noise_for_lag, smooth

__all__ = ["smooth_estimates", "DEFAULT_LAG", "SMOOTHING_METHODS"]



def smooth_estimates(t, unc: Uncertainty, method: str, lag: float = DEFAULT_LAG
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Kalman-filter (causal) or RTS-smooth (offline) a run's estimates.

    Parameters
    ----------
    t : (N,) sample times [s]
    unc : per-sample estimates and covariances (:func:`palpate.rod.uncertainty.estimate_uncertainty`)
    method : ``"kalman"``, ``"rts"`` or ``"none"``
    lag : [samples] the longest steady-state ramp lag of the causal filter: the random
        walk's variance rate per component is the larger of the one that gives this lag
        for the run's median white variance (:func:`process_noise_for_lag`) and the one
        the run's sample-to-sample increments show

    Returns
    -------
    values : (N, 9) smoothed [c, F_t, M_t]; NaN where no valid sample came before (kalman)
    cov : (N, 9, 9) their covariance, bias part included
    """
    if method not in SMOOTHING_METHODS:
        raise ValueError(f"smoothing method must be one of {', '.join(SMOOTHING_METHODS)}; got {method!r}")
    if method == "none":
        return unc.values, unc.cov
    t = np.asarray(t, dtype=float)
    ok = np.all(np.isfinite(unc.values), axis=1)
    if not ok.any():
        return unc.values, unc.cov
    r = np.median(np.einsum("nii->ni", unc.cov_white[ok]), axis=0)
    if not np.all(r > 0):
        raise ValueError("smoothing needs a noise model with nonzero white noise on every output")
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    # variance rate: the larger of the one the lag allows and the one the run's increments
    # show (E[Δz²] = q + 2r for a random walk seen through white noise), so a component
    # whose truth moves fast against its noise is not smoothed into a lag
    vz = unc.values[ok]
    q_data = np.maximum(np.mean(np.diff(vz, axis=0) ** 2, axis=0) - 2 * r, 0.0) if vz.shape[0] > 2 else 0.0
    q = np.maximum(process_noise_for_lag(lag, r), q_data) / dt
    z = np.where(ok[:, None], unc.values, np.nan)
    R = np.where(ok[:, None, None], unc.cov_white, 0.0)
    res = smooth(method, t, z, R, q)
    bias = unc.cov - unc.cov_white
    return res.x, res.P + np.nan_to_num(bias)
