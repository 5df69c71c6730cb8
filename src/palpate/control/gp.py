"""A Gaussian-process model of the log tangent stiffness over the surface (docs/control.md §10).

The measured ``y = ln k*`` at a surface point ``x`` (base frame (x, y) [m]) is modelled as

    y(x) = b + g(x) + ε,   b ~ N(m_b, σ_b²),   g ~ GP(0, σ_f² exp(-|x - x'|² / 2ℓ²)),   ε ~ N(0, σ_n²)

``b`` is the tissue's unknown baseline (one value for the block), ``g`` the local contrast
(a nodule raises it), ``ε`` the measurement's noise. The hyperparameters are fixed
(:class:`GPPrior`), not refitted to each handful of data: with ≤ 30 presses a
marginal-likelihood fit of ℓ and σ_n is unstable, and the stopping rule reads the
posterior σ. Rasmussen & Williams, *Gaussian Processes for Machine Learning* (2006),
Alg. 2.1 (the Cholesky form) and §2.7 (a constant mean with a Gaussian prior = a
constant added to the kernel). Pure numpy: with n ≤ 50 points a fit is one (n × n)
Cholesky.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular

__all__ = ["GPPrior", "GPPosterior", "fit_gp", "se_kernel"]


@dataclass(frozen=True)
class GPPrior:
    """The model's fixed hyperparameters (units of ``y``: ln(N/m); lengths [m])."""

    length_scale: float = 0.004    #: ℓ [m] of the contrast g
    signal_std: float = 0.3        #: σ_f of g (ln units: 0.3 ≈ ±35 %)
    noise_std: float = 0.05        #: σ_n of one measurement of ln k*
    baseline_mean: float = 6.0     #: m_b = ln k_b [ln(N/m)]
    baseline_std: float = 0.5      #: σ_b

    def __post_init__(self):
        for k in ("length_scale", "signal_std", "noise_std", "baseline_std"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"GPPrior.{k}: must be positive and finite, got {v}")
        if not np.isfinite(self.baseline_mean):
            raise ValueError(f"GPPrior.baseline_mean: must be finite, got {self.baseline_mean}")


def se_kernel(a, b, length_scale: float, signal_std: float) -> np.ndarray:
    """Squared-exponential covariance ``σ_f² exp(-|a_i - b_j|²/2ℓ²)``: a (n, 2), b (m, 2) [m] -> (n, m)."""
    a = np.asarray(a, float).reshape(-1, 2)
    b = np.asarray(b, float).reshape(-1, 2)
    a, b = a / length_scale, b / length_scale
    d2 = np.maximum((a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :] - 2.0 * (a @ b.T), 0.0)
    return signal_std ** 2 * np.exp(-0.5 * d2)


@dataclass(frozen=True)
class GPPosterior:
    """The posterior of the latent ``f = b + g`` given ``X`` (n, 2) [m] and ``y`` (n,).

    Differences ``f(x₁) - f(x₂)`` do not carry the baseline's uncertainty: the contrast
    between two spots is read from :meth:`predict` and :meth:`cov` together."""

    prior: GPPrior
    X: np.ndarray
    y: np.ndarray
    chol: np.ndarray    #: (n, n) lower Cholesky factor of K_y = K_g + σ_b² + σ_n² I
    alpha: np.ndarray   #: (n,) K_y⁻¹ (y - m_b)

    def _kf(self, A, B) -> np.ndarray:
        p = self.prior
        return se_kernel(A, B, p.length_scale, p.signal_std) + p.baseline_std ** 2

    def _v(self, Xs) -> np.ndarray:
        return _tri(self.chol, self._kf(self.X, Xs))

    def predict(self, Xs) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation of f at ``Xs`` (m, 2) [m]: (m,), (m,) [ln(N/m)]."""
        Xs = np.asarray(Xs, float).reshape(-1, 2)
        p = self.prior
        var0 = p.signal_std ** 2 + p.baseline_std ** 2
        if self.X.shape[0] == 0:
            return np.full(len(Xs), p.baseline_mean), np.full(len(Xs), np.sqrt(var0))
        v = self._v(Xs)
        mean = p.baseline_mean + self._kf(Xs, self.X) @ self.alpha
        return mean, np.sqrt(np.maximum(var0 - np.sum(v * v, axis=0), 0.0))

    def cov(self, A, B) -> np.ndarray:
        """Posterior covariance of f between ``A`` (m, 2) and ``B`` (q, 2) [m]: (m, q)."""
        A = np.asarray(A, float).reshape(-1, 2)
        B = np.asarray(B, float).reshape(-1, 2)
        k = self._kf(A, B)
        if self.X.shape[0] == 0:
            return k
        return k - self._v(A).T @ self._v(B)

    def baseline(self) -> tuple[float, float]:
        """Posterior mean and standard deviation of the baseline ``b`` [ln(N/m)]."""
        p = self.prior
        if self.X.shape[0] == 0:
            return p.baseline_mean, p.baseline_std
        kb = np.full(self.X.shape[0], p.baseline_std ** 2)
        v = _tri(self.chol, kb)
        return (float(p.baseline_mean + kb @ self.alpha),
                float(np.sqrt(max(p.baseline_std ** 2 - v @ v, 0.0))))


def _tri(L, B, trans: bool = False):
    """Solve L x = B (or Lᵀ x = B) for lower-triangular L."""
    return solve_triangular(L, B, lower=True, trans=1 if trans else 0, check_finite=False)


def fit_gp(X, y, prior: GPPrior | None = None) -> GPPosterior:
    """The posterior given measurements ``y`` (n,) at ``X`` (n, 2) [m] (n may be 0).

    Raises ValueError on shapes that do not match or non-finite data (a failed
    measurement is left out by the caller, never passed as NaN).
    """
    p = prior or GPPrior()
    X = np.asarray(X, float).reshape(-1, 2)
    y = np.asarray(y, float).reshape(-1)
    if X.shape[0] != y.shape[0]:
        raise ValueError(f"fit_gp: {X.shape[0]} points but {y.shape[0]} values")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
        raise ValueError("fit_gp: non-finite points or values")
    K = se_kernel(X, X, p.length_scale, p.signal_std) + p.baseline_std ** 2
    K[np.diag_indices_from(K)] += p.noise_std ** 2
    L = np.linalg.cholesky(K) if len(y) else np.zeros((0, 0))
    alpha = _tri(L, _tri(L, y - p.baseline_mean), trans=True) if len(y) else np.zeros(0)
    return GPPosterior(p, X, y, L, alpha)
