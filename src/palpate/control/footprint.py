"""The detected nodule's footprint: a stiff disc fitted to the presses (docs/control.md §10).

Over a nodule the log tangent stiffness rises from the block's ``b`` by ``A`` across an
edge of width ``w`` at the radius ``R`` from the centre ``c``:

    ln k*(x) = b + A / (1 + exp((|x - c| - R) / w))

(a hexagonal nut's footprint is symmetric about its centre, so the best disc shares it).
The six parameters ``θ = (b, A, c_x, c_y, R, w)`` are fitted to ``ln k*`` by bounded
least squares; the centre's covariance is the Gauss–Newton one, ``s² (JᵀJ)⁻¹`` (its
(c_x, c_y) block), ``s²`` the larger of the prior noise variance and the residual's.
A press at ``x`` would shrink it by ``P j jᵀ P / (jᵀ P j + σ²)`` (``j = ∂ln k*(x)/∂θ``):
:func:`centre_gain` is that reduction's trace. Pure functions; SI units, base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

__all__ = ["FootprintFit", "footprint_model", "fit_footprint", "centre_gain"]

#: bounds of (b, A, c_x, c_y, R, w): ln(N/m), ln units, m, m, m, m
_LO = np.array([3.0, 0.0, -0.05, -0.05, 0.002, 0.0003])
_HI = np.array([9.0, 2.0, 0.05, 0.05, 0.012, 0.003])
N_PARAMS = 6


def footprint_model(theta, X) -> np.ndarray:
    """ln k* (n,) at ``X`` (n, 2) [m] for ``θ`` = (b, A, c_x, c_y, R, w)."""
    b, A, cx, cy, R, w = theta
    X = np.asarray(X, float).reshape(-1, 2)
    r = np.hypot(X[:, 0] - cx, X[:, 1] - cy)
    return b + A / (1.0 + np.exp(np.clip((r - R) / w, -50.0, 50.0)))


def _jac(theta, X) -> np.ndarray:
    """∂ln k*/∂θ (n, 6), analytic."""
    b, A, cx, cy, R, w = theta
    X = np.asarray(X, float).reshape(-1, 2)
    dx, dy = X[:, 0] - cx, X[:, 1] - cy
    r = np.maximum(np.hypot(dx, dy), 1e-9)
    u = np.clip((r - R) / w, -50.0, 50.0)
    s = 1.0 / (1.0 + np.exp(u))
    ds = -s * (1.0 - s)  # ds/du
    J = np.empty((len(X), N_PARAMS))
    J[:, 0] = 1.0
    J[:, 1] = s
    J[:, 2] = A * ds * (-dx / r) / w
    J[:, 3] = A * ds * (-dy / r) / w
    J[:, 4] = A * ds * (-1.0 / w)
    J[:, 5] = A * ds * (-u / w)
    return J


@dataclass(frozen=True)
class FootprintFit:
    """The fitted disc: ``theta`` (6,), ``cov`` (6, 6) its Gauss–Newton covariance,
    ``centre`` (2,) [m], ``centre_sigma`` [m] (the centre block's largest principal
    axis; inf when the presses do not pin it), ``rms`` the residual [ln units]."""

    theta: np.ndarray
    cov: np.ndarray
    centre: tuple[float, float]
    centre_sigma: float
    rms: float
    n: int


def fit_footprint(X, y, centre0, baseline0: float, noise_std: float) -> FootprintFit | None:
    """Fit the disc to ``y`` = ln k* (n,) at ``X`` (n, 2) [m], from the centre guess
    ``centre0`` (2,) [m] and the block's ``baseline0`` [ln(N/m)]. None with fewer than
    8 presses (6 parameters and a residual)."""
    X = np.asarray(X, float).reshape(-1, 2)
    y = np.asarray(y, float)
    n = len(y)
    if n < N_PARAMS + 2:
        return None
    A0 = max(float(y.max() - baseline0), 0.05)
    best = None
    for R0 in (0.004, 0.007):
        x0 = np.clip([baseline0, A0, centre0[0], centre0[1], R0, 0.001], _LO + 1e-9, _HI - 1e-9)
        r = least_squares(lambda th: footprint_model(th, X) - y, x0, jac=lambda th: _jac(th, X),
                          bounds=(_LO, _HI), method="trf", max_nfev=200)
        if best is None or r.cost < best.cost:
            best = r
    th = best.x
    res = footprint_model(th, X) - y
    s2 = max(noise_std ** 2, float(res @ res) / (n - N_PARAMS))
    J = _jac(th, X)
    JtJ = J.T @ J
    try:
        cov = s2 * np.linalg.inv(JtJ + 1e-12 * np.trace(JtJ) * np.eye(N_PARAMS))
        ev = np.linalg.eigvalsh(cov[2:4, 2:4])
        csig = float(math.sqrt(max(ev.max(), 0.0))) if np.all(np.isfinite(ev)) else math.inf
    except np.linalg.LinAlgError:
        cov, csig = np.full((N_PARAMS, N_PARAMS), np.inf), math.inf
    return FootprintFit(th, cov, (float(th[2]), float(th[3])), csig, float(np.sqrt(np.mean(res ** 2))), n)


def centre_gain(fit: FootprintFit, Xs, noise_std: float) -> np.ndarray:
    """Reduction (m,) [m²] of the centre covariance's trace by one press at each of ``Xs``
    (m, 2) [m], the linearised update ``P j jᵀ P / (jᵀ P j + σ²)``."""
    P = fit.cov
    if not np.all(np.isfinite(P)):
        return np.zeros(len(np.asarray(Xs).reshape(-1, 2)))
    J = _jac(fit.theta, Xs)             # (m, 6)
    PJ = J @ P                          # (m, 6): rows P j
    denom = np.sum(PJ * J, axis=1) + noise_std ** 2
    return np.sum(PJ[:, 2:4] ** 2, axis=1) / denom
