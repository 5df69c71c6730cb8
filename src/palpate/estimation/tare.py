"""The tare: a sensor's bias from the samples before the contact onset (ours; the paper
does not say how it zeroed its sensors)."""

from __future__ import annotations

import math

import numpy as np

from .onset import detect_contact
from .settings import EstimationSettings

__all__ = ["free_air", "tare", "free_reading"]


def free_air(t, force_signal, pressures, valid, s: EstimationSettings):
    """(mask of the valid samples before the contact onset, onset time [s]) or (None, nan)."""
    fs = np.where(valid[:, None], force_signal, np.nan)
    p = None if pressures is None else np.where(valid[:, None], pressures, np.nan)
    w = detect_contact(t, fs, p, baseline_s=s.baseline_s, sigma=s.onset_sigma,
                       force_floor=s.onset_force_floor, pressure_floor=s.onset_pressure_floor,
                       persist_s=s.onset_persist_s)
    if w.onset is None:
        return None, math.nan
    return valid & (t < t[w.onset] - s.tare_margin_s), float(t[w.onset])


def tare(t, reading, pressures, valid, s: EstimationSettings, predicted=None,
         force_signal=None):
    """Bias of a sensor from the samples before the contact onset.

    Parameters
    ----------
    t : (N,) s
    reading : (N, 6) the sensor's reading [N, N·m]
    pressures : (N, 3) Pa or None
    valid : (N,) bool, samples that may be used
    predicted : callable(pre-contact mean pressures (3,) or None) -> (6,) reading the
        sensor should show without contact, with NaN for components it cannot predict
    force_signal : (N, 3) the signal whose rise marks contact (default reading[:, :3])

    Returns
    -------
    (bias (6,) or None, note)
    """
    pre, onset = free_air(t, reading[:, :3] if force_signal is None else force_signal,
                          pressures, valid, s)
    if pre is None:
        return None, "no tare: no contact onset found, so no pre-contact samples"
    npre = int(pre.sum())
    if npre < s.tare_min_samples:
        return None, (f"no tare: only {npre} pre-contact samples (< {s.tare_min_samples}) before "
                      f"the onset at t = {onset:.2f} s")
    meas = np.nanmean(reading[pre], axis=0)
    pm = None if pressures is None else np.nanmean(pressures[pre], axis=0)
    pred = np.asarray(predicted(pm), float) if predicted is not None else np.zeros(6)
    bias = np.where(np.isfinite(pred), meas - pred, 0.0)
    note = (f"tared on {npre} samples before t = {onset:.2f} s: bias F = "
            f"[{', '.join(f'{1e3 * v:.1f}' for v in bias[:3])}] mN, M = "
            f"[{', '.join(f'{1e3 * v:.3f}' for v in bias[3:])}] mN·m")
    return bias, note


def free_reading(robot, mode: str, warns: list[str], name: str, solve=None):
    """Predicted base reading (6,) of the free-hanging appendage (no tip load), as a
    function of the pressures (3,) [Pa]; ``mode`` ``"force"``: the weight only (moments
    NaN: not tared). ``solve`` is :func:`palpate.rod.solve` (default)."""
    g = np.asarray(robot.environment.gravity, float)
    weight = robot.total_mass * g  # base force = the whole weight (docs/model.md §6-§7)

    def force_only(_p):
        return np.concatenate([weight, np.full(3, np.nan)])

    if mode == "force":
        return force_only
    if solve is None:
        from ..rod import solve

    def full(p):
        try:
            res = solve(robot, p, tip_wrench=np.zeros(6))
            if res.converged:  # one case: scalars (rod.solve)
                return np.asarray(res.base_wrench, dtype=float)
        except Exception as err:  # noqa: BLE001 - fall back, and say so
            warns.append(f"{name}: free-hanging solve failed ({err}); tared forces only")
            return force_only(p)
        warns.append(f"{name}: free-hanging solve did not converge; tared forces only")
        return force_only(p)

    return full
