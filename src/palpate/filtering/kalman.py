"""Random-walk Kalman filter and Rauch–Tung–Striebel smoother for per-sample estimates.

Model, per sample k with time step ``dt_k`` (docs/uncertainty.md):

    x_k = x_{k-1} + w_k,   w_k ~ N(0, diag(q) dt_k)       (random walk of the true value)
    z_k = x_k + v_k,       v_k ~ N(0, R_k)                (the estimate and its covariance)

``x`` is any D-vector (here the contact point and tip load, D = 9), ``R_k`` the
per-sample covariance of the white input noise propagated through the estimator
(:func:`palpate.rod.uncertainty.estimate_uncertainty`), ``q`` the variance rate of
the truth [unit²/s]. Samples with a non-finite ``z`` are predicted, not updated.
The equations are the textbook ones (Kalman 1960; Rauch, Tung & Striebel 1965,
AIAA J. 3(8)); written here in numpy because they are a dozen lines and vectorise
over the batch axis without an extra dependency (docs/uncertainty.md says more).

Lag. For a scalar random walk the steady-state gain ``K`` solves the Riccati
equation ``q/r = K²/(1-K)`` and the filter follows a ramp ``lag = (1-K)/K``
samples behind; :func:`process_noise_for_lag` inverts that so that the filter can be
set to the lag of a causal moving average, ``(w-1)/2`` for a window of w samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SmoothResult", "kalman_filter", "rts_smoother", "smooth", "steady_state_gain",
           "process_noise_for_lag", "DEFAULT_LAG", "SMOOTHING_METHODS"]

#: default ramp lag of the causal filter [samples]: that of a 25-sample moving average
DEFAULT_LAG = 12.0
#: the ways to smooth a run's estimates over time (``none``, causal ``kalman``, offline ``rts``)
SMOOTHING_METHODS = ("none", "kalman", "rts")


@dataclass(frozen=True)
class SmoothResult:
    """Filtered or smoothed track. x (N, D) estimates; P (N, D, D) their covariance."""

    x: np.ndarray
    P: np.ndarray

    @property
    def std(self) -> np.ndarray:
        """(N, D) standard deviations."""
        return np.sqrt(np.maximum(np.einsum("nii->ni", self.P), 0.0))


def steady_state_gain(q: float, r: float) -> float:
    """Steady-state gain of the scalar random-walk filter, per-step process variance q,
    measurement variance r: the root in (0, 1] of ``K² r = q (1 - K)``."""
    if r <= 0:
        return 1.0
    a = q / r
    return float((-a + np.sqrt(a * a + 4 * a)) / 2)


def process_noise_for_lag(lag: float, r) -> np.ndarray:
    """Per-step process variance q that gives the steady-state ramp lag ``lag`` [samples]
    for measurement variance ``r`` (scalar or per component): ``q = r K²/(1-K)``,
    ``K = 1/(1 + lag)``."""
    if not lag > 0:
        raise ValueError(f"lag must be positive (samples); got {lag}")
    K = 1.0 / (1.0 + lag)
    return np.asarray(r, dtype=float) * K * K / (1.0 - K)


def _inputs(t, z, R, q):
    z = np.asarray(z, dtype=float)
    if z.ndim != 2:
        raise ValueError(f"z must have shape (N, D); got {z.shape}")
    n, d = z.shape
    R = np.asarray(R, dtype=float)
    if R.shape == (d, d):
        R = np.broadcast_to(R, (n, d, d))
    if R.shape != (n, d, d):
        raise ValueError(f"R must have shape (N, D, D) or (D, D) = ({n}, {d}, {d}); got {R.shape}")
    q = np.broadcast_to(np.asarray(q, dtype=float), (d,))
    if np.any(q < 0) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be finite and non-negative; got {q}")
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.shape[0] != n:
        raise ValueError(f"t has {t.shape[0]} samples, z has {n}")
    dt = np.diff(t, prepend=t[0])
    if np.any(dt[1:] <= 0):
        raise ValueError("t must increase strictly")
    return t, z, R, q, dt


def kalman_filter(t, z, R, q) -> tuple[SmoothResult, np.ndarray, np.ndarray]:
    """Causal random-walk Kalman filter.

    Parameters
    ----------
    t : (N,) sample times [s], strictly increasing
    z : (N, D) per-sample estimates; non-finite rows are skipped (prediction only)
    R : (N, D, D) or (D, D) their covariance
    q : (D,) or scalar variance rate of the truth [unit²/s]

    Returns
    -------
    filtered : SmoothResult, x (N, D) and P (N, D, D); before the first valid sample NaN
    x_pred, P_pred : (N, D), (N, D, D) the one-step predictions (for :func:`rts_smoother`)
    """
    t, z, R, q, dt = _inputs(t, z, R, q)
    n, d = z.shape
    x = np.full((n, d), np.nan)
    P = np.full((n, d, d), np.nan)
    xp = np.full((n, d), np.nan)
    Pp = np.full((n, d, d), np.nan)
    ok = np.all(np.isfinite(z), axis=1) & np.all(np.isfinite(R), axis=(1, 2))
    xk = None
    Pk = None
    eye = np.eye(d)
    for k in range(n):
        if xk is None:
            if not ok[k]:
                continue
            # first valid sample: the prior is the measurement itself
            xk, Pk = z[k].copy(), R[k].copy()
            xp[k], Pp[k] = xk, np.diag(np.full(d, np.inf))
        else:
            Pk = Pk + np.diag(q * dt[k])
            xp[k], Pp[k] = xk, Pk
            if ok[k]:
                S = Pk + R[k]
                G = np.linalg.solve(S.T, Pk.T).T  # Pk S⁻¹ (S symmetric)
                xk = xk + G @ (z[k] - xk)
                IG = eye - G
                Pk = IG @ Pk @ IG.T + G @ R[k] @ G.T  # Joseph form: stays symmetric PSD
        x[k], P[k] = xk, Pk
    return SmoothResult(x, P), xp, Pp


def rts_smoother(filtered: SmoothResult, x_pred: np.ndarray, P_pred: np.ndarray) -> SmoothResult:
    """Rauch–Tung–Striebel smoother on the output of :func:`kalman_filter` (offline).

    Returns x (N, D), P (N, D, D) conditioned on all samples.
    """
    x = filtered.x.copy()
    P = filtered.P.copy()
    n = x.shape[0]
    for k in range(n - 2, -1, -1):
        if not np.isfinite(x[k, 0]) or not np.isfinite(x[k + 1, 0]):
            continue
        # random walk: F = I, so G = P_k P_pred_{k+1}⁻¹
        G = np.linalg.solve(P_pred[k + 1].T, filtered.P[k].T).T
        x[k] = filtered.x[k] + G @ (x[k + 1] - x_pred[k + 1])
        P[k] = filtered.P[k] + G @ (P[k + 1] - P_pred[k + 1]) @ G.T
    return SmoothResult(x, P)


def smooth(method: str, t, z, R, q) -> SmoothResult:
    """``method`` = ``"kalman"`` (causal), ``"rts"`` (offline) or ``"none"`` (z, R as given)."""
    if method == "none":
        return SmoothResult(np.asarray(z, dtype=float), np.asarray(R, dtype=float))
    filt, xp, Pp = kalman_filter(t, z, R, q)
    if method == "kalman":
        return filt
    if method == "rts":
        return rts_smoother(filt, xp, Pp)
    raise ValueError(f"smoothing method must be 'kalman', 'rts' or 'none'; got {method!r}")
