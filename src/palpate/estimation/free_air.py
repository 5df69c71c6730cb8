"""Pressure-sensor offsets from the free-air stretch of a run (docs/model.md §9.1).

Before contact the tip carries no load, so the estimator must return a zero tip wrench
there (six equations per sample). The three pressure transmitters' offsets ``δp`` that
make it so are fitted per run by least squares (Gauss–Newton, Jacobian by finite
differences) and applied to the whole run.

What one free-air stretch can separate:

* the base *force* bias is separable at any pressure: the estimated tip force is the
  base force minus the appendage's weight, whatever its shape (docs/model.md §2, §7), so
  it does not depend on the pressures; the caller tares it against the weight;
* the base *moment* bias and the pressure offsets both act on the tip moment; at one
  constant pressure they cannot be told apart, so the moment bias is fitted with the
  offsets only when the stretch spans several pressures (``span_min``), and left alone
  otherwise (what it leaves shows as the residual).

Every fit reports its offsets, their standard errors (from ``s² (JᵀJ)⁻¹``), the residual
before and after, and whether it was determined well enough to apply.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["PressureOffsetFit", "fit_pressure_offsets"]

#: length that puts tip moments on the scale of tip forces in the residual [m]
MOMENT_SCALE = 0.05
_DP = 200.0      # [Pa] finite-difference step of the pressure offsets
_DM = 1e-4       # [N·m] finite-difference step of the moment bias


@dataclass(frozen=True)
class PressureOffsetFit:
    """Result of :func:`fit_pressure_offsets` (SI units).

    Attributes
    ----------
    applied : the offsets were fitted and applied to the run
    offsets_pa : (3,) fitted offsets δp [Pa] (reading = true + δp), or zeros
    sigma_pa : (3,) their standard errors [Pa] (NaN when not fitted)
    moment_bias : (3,) fitted base-moment bias [N·m], or None when not separable
    duration_s : length of the free-air stretch [s]; n_samples : samples in it
    pressure_span_pa : largest range of a pressure over the stretch [Pa]
    rms_force_n, rms_moment_nm : (before, after) RMS of the estimated tip force [N] and
        tip moment [N·m] over the stretch
    note : one sentence for the report
    """

    applied: bool
    offsets_pa: tuple[float, float, float]
    sigma_pa: tuple[float, float, float]
    moment_bias: tuple[float, float, float] | None
    duration_s: float
    n_samples: int
    pressure_span_pa: float
    rms_force_n: tuple[float, float]
    rms_moment_nm: tuple[float, float]
    note: str

    def to_dict(self) -> dict:
        def f(v):
            return None if v is None or not math.isfinite(v) else float(v)
        return {"applied": self.applied, "offsets_pa": [f(v) for v in self.offsets_pa],
                "sigma_pa": [f(v) for v in self.sigma_pa],
                "moment_bias_nm": None if self.moment_bias is None
                else [f(v) for v in self.moment_bias],
                "duration_s": f(self.duration_s), "n_samples": self.n_samples,
                "pressure_span_pa": f(self.pressure_span_pa),
                "rms_force_n": [f(v) for v in self.rms_force_n],
                "rms_moment_nm": [f(v) for v in self.rms_moment_nm], "note": self.note}


def _skip(note: str, duration: float = 0.0, n: int = 0, span: float = math.nan
          ) -> PressureOffsetFit:
    nan = math.nan
    return PressureOffsetFit(False, (0.0, 0.0, 0.0), (nan, nan, nan), None, duration, n, span,
                             (nan, nan), (nan, nan), note)


def _blocks(a: np.ndarray, k: int) -> np.ndarray:
    """Means of ``k`` consecutive blocks of the rows of ``a``."""
    return np.stack([b.mean(0) for b in np.array_split(a, k) if len(b)])


def fit_pressure_offsets(estimate: Callable, robot, t: np.ndarray, base_wrench: np.ndarray,
                         pressures: np.ndarray, free: np.ndarray, *, min_duration: float = 0.5,
                         blocks: int = 8, span_min: float = 2000.0, iterations: int = 4,
                         max_sigma: float = 2000.0) -> PressureOffsetFit:
    """Fit the pressure offsets (and, where separable, the base-moment bias) of one run.

    Parameters
    ----------
    estimate : ``f(robot, base_wrench (N,6), pressures (N,3))`` -> object with
        ``tip_wrench (N,6)`` and ``status (N,)`` (:func:`palpate.rod.estimate`)
    robot : the robot configuration
    t : (N,) s;  base_wrench : (N,6) base readings [N, N·m], force bias already removed
    pressures : (N,3) Pa, as read
    free : (N,) bool, the free-air samples (before contact, valid)
    min_duration : [s] shortest stretch that is fitted (docs/model.md §9.1: 0.5 s)
    blocks : the stretch is averaged in this many consecutive blocks, one least-squares
        "sample" each (the noise averages; the cost stays small)
    span_min : [Pa] a pressure range over the stretch above which the moment bias is
        fitted as well
    iterations : Gauss–Newton steps
    max_sigma : [Pa] offsets with a larger standard error are not applied

    Returns
    -------
    :class:`PressureOffsetFit`. Never raises for bad data: a stretch too short, a failed
    estimate or an ill-determined fit is reported and nothing is applied.
    """
    free = np.asarray(free, bool) & np.isfinite(base_wrench).all(1) & np.isfinite(pressures).all(1)
    n = int(free.sum())
    if n < 2:
        return _skip("no free-air samples before contact: pressure offsets not fitted", 0.0, n)
    tf = np.asarray(t, float)[free]
    duration = float(tf[-1] - tf[0])
    P = np.asarray(pressures, float)[free]
    span = float((P.max(0) - P.min(0)).max())
    if duration < min_duration:
        return _skip(f"free air {duration:.2f} s < {min_duration:g} s: pressure offsets not "
                     "fitted", duration, n, span)
    k = max(1, min(blocks, n))
    W = _blocks(np.asarray(base_wrench, float)[free], k)
    Pb = _blocks(P, k)
    with_bias = span >= span_min
    nu = 6 if with_bias else 3

    def residual(theta: np.ndarray) -> np.ndarray | None:
        w = W.copy()
        if with_bias:
            w[:, 3:] -= theta[3:]
        try:
            est = estimate(robot, w, Pb - theta[:3])
        except Exception:  # noqa: BLE001 - a failed estimate is reported, not raised
            return None
        tw = np.asarray(est.tip_wrench, float)
        if (np.asarray(est.status) != 0).any() or not np.isfinite(tw).all():
            return None
        return np.concatenate([tw[:, :3].ravel(), tw[:, 3:].ravel() / MOMENT_SCALE])

    theta = np.zeros(nu)
    r0 = residual(theta)
    if r0 is None:
        return _skip("the estimator failed on the free-air stretch: pressure offsets not "
                     "fitted", duration, n, span)
    r = r0
    steps = np.array([_DP] * 3 + [_DM] * (nu - 3))
    J = np.zeros((r.size, nu))
    keep = np.ones(nu, bool)
    S = np.ones(nu)
    Vt = np.eye(nu)
    s2 = 0.0
    for _ in range(iterations):
        for j in range(nu):
            th = theta.copy()
            th[j] += steps[j]
            rj = residual(th)
            if rj is None:
                return _skip("the estimator failed while fitting the pressure offsets: not "
                             "fitted", duration, n, span)
            J[:, j] = (rj - r) / steps[j]
        # truncated SVD in scaled unknowns (one unit = one finite-difference step): a
        # combination the stretch does not determine (σ above max_sigma) is not moved
        Js = J * steps
        U, S, Vt = np.linalg.svd(Js, full_matrices=False)
        s2 = float(r @ r) / max(r.size - nu, 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            keep = (S > 1e-12 * max(S.max(), 1e-300)) & (np.sqrt(s2) / np.where(S > 0, S, 1.0)
                                                        <= max_sigma / _DP)
        if not keep.any():
            break
        delta = steps * (Vt[keep].T @ ((U[:, keep].T @ -r) / S[keep]))
        trial = residual(theta + delta)
        if trial is None or trial @ trial > r @ r:
            break
        theta, r = theta + delta, trial
        if np.all(np.abs(delta[:3]) < 5.0):
            break
    s2 = float(r @ r) / max(r.size - nu, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cov = (Vt.T * np.where(keep, s2 / S**2, 0.0)) @ Vt
        sig = steps * np.sqrt(np.clip(np.diag(cov), 0, None))
    # an undetermined combination leaves its offsets unknown, not zero-error
    undetermined = (~keep).sum()
    if undetermined:
        proj = (Vt[~keep][:, :3] ** 2).sum(0)
        sig = np.where(np.concatenate([proj, np.zeros(nu - 3)]) > 1e-3, math.inf, sig)

    def rms(v: np.ndarray) -> tuple[float, float]:
        m = v.size // 2
        return (float(np.sqrt(np.mean(v[:m] ** 2))),
                float(np.sqrt(np.mean((v[m:] * MOMENT_SCALE) ** 2))))

    (f0, m0), (f1, m1) = rms(r0), rms(r)
    sp = tuple(float(v) for v in sig[:3])
    ok = bool(np.all(np.isfinite(sig[:3])) and max(sp) <= max_sigma)
    rank = f"{int(keep.sum())} of {nu} combinations determined"
    off = tuple(float(v) for v in theta[:3])
    bias = tuple(float(v) for v in theta[3:]) if with_bias else None
    what = ("offsets and base-moment bias" if with_bias else
            "offsets (one constant pressure: base-moment bias not separable, not fitted)")
    note = (f"free air {duration:.2f} s: pressure {what} δp = "
            f"[{', '.join(f'{v:+.0f}' for v in off)}] ± [{', '.join(f'{v:.0f}' for v in sp)}] Pa; "
            f"({rank}); tip moment RMS {1e3 * m0:.2f} → {1e3 * m1:.2f} mN·m"
            + ("" if ok else f"; not applied (σ above {max_sigma:g} Pa: ill-determined)"))
    if not ok:
        off = (0.0, 0.0, 0.0)
        bias = None
    return PressureOffsetFit(ok, off, sp, bias, duration, n, span, (f0, f1), (m0, m1), note)
