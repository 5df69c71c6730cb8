"""Contact onset and transient of a probing run (paper §III, Fig. 4), and the NaN-skipping
moving average it smooths with.

Pure functions over arrays. The estimation stage uses the onset to find the free-air
stretch before contact (tare, pressure offsets); the imaging uses the whole window to
trim the approach and the transient.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["moving_average", "ContactWindow", "detect_contact"]


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0 that skips NaN, like Matlab ``smooth``.

    As in Matlab's ``smooth(x, span)`` (the paper's filter): an even ``window`` is reduced
    by one so the window is centred; near the ends the window shrinks symmetrically
    (1, 3, 5, ... samples), so there is no lag and no padding. NaN samples are left out
    of every average; a point whose window holds no finite sample stays NaN.

    Parameters
    ----------
    x : (N,) or (N, C) array
    window : int, samples (>= 1)

    Returns
    -------
    (N,) or (N, C) array, same shape as ``x``.
    """
    a = np.asarray(x, dtype=float)
    if window < 1:
        raise ValueError(f"window must be >= 1 (got {window})")
    n = a.shape[0]
    if n == 0 or window == 1:
        return a.copy()
    flat = a.reshape(n, -1)
    half = (window - 1) // 2 if window % 2 else (window - 2) // 2
    i = np.arange(n)
    h = np.minimum(np.minimum(i, n - 1 - i), half)  # symmetric shrink at the ends
    lo, hi = i - h, i + h + 1
    finite = np.isfinite(flat)
    vals = np.where(finite, flat, 0.0)
    cs = np.vstack([np.zeros((1, flat.shape[1])), np.cumsum(vals, axis=0)])
    cn = np.vstack([np.zeros((1, flat.shape[1])), np.cumsum(finite, axis=0)])
    s = cs[hi] - cs[lo]
    c = cn[hi] - cn[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    return out.reshape(a.shape)


@dataclass(frozen=True)
class ContactWindow:
    """Where a run is in steady contact: samples ``start <= i < stop`` are kept.

    Attributes
    ----------
    onset : int or None
        First sample of contact (None: no onset found, the run is taken as in contact
        from its start).
    settled : int
        First sample after the onset transient.
    start, stop : int
        Kept samples, ``start = settled`` plus the extra margin.
    method : str
        What detected the onset (``pressure``, ``force``, ``manual``, ``none``).
    note : str
        Human-readable explanation (times in s), for the report.
    """

    onset: int | None
    settled: int
    start: int
    stop: int
    method: str
    note: str


def _baseline_stats(sig: np.ndarray, nb: int) -> tuple[np.ndarray, np.ndarray]:
    base = sig[:nb]
    with warnings.catch_warnings():  # an all-NaN baseline gives NaN: no departure found
        warnings.simplefilter("ignore", RuntimeWarning)
        mu = np.nanmedian(base, axis=0)
        # robust sigma (MAD), floored by the plain std so quantised signals are not 0
        mad = 1.4826 * np.nanmedian(np.abs(base - mu), axis=0)
        sd = np.nanstd(base, axis=0)
    return mu, np.maximum(mad, 0.5 * sd)


def _first_persistent(flag: np.ndarray, persist: int, start: int = 0) -> int | None:
    """First index i >= start with flag[i:i+persist] all true."""
    if persist <= 1:
        hits = np.flatnonzero(flag[start:])
        return int(hits[0]) + start if hits.size else None
    f = flag.astype(np.int64)
    cs = np.concatenate([[0], np.cumsum(f)])
    n = len(flag)
    if n - persist + 1 <= start:
        return None
    run = cs[persist:] - cs[:-persist]  # run[i] = sum flag[i:i+persist]
    hits = np.flatnonzero(run[start:] == persist)
    return int(hits[0]) + start if hits.size else None


def detect_contact(
    t: np.ndarray,
    force: np.ndarray,
    pressures: np.ndarray | None = None,
    *,
    baseline_s: float = 0.3,
    sigma: float = 6.0,
    force_floor: float = 0.01,
    pressure_floor: float = 500.0,
    persist_s: float = 0.2,
    settle_window_s: float = 0.5,
    settle_pressure_tol: float = 300.0,
    settle_force_tol: float = 0.01,
    transient_min_s: float = 0.5,
    transient_extra_s: float = 0.0,
    trim_end_s: float = 0.0,
) -> ContactWindow:
    """Find the contact onset and the end of its transient (paper §III, Fig. 4).

    The onset is the first sample where the pressures or the tip force leave their
    no-contact baseline (the first ``baseline_s``) by more than
    ``max(floor, sigma * baseline std)`` for at least ``persist_s``. (The paper watched
    the pressure readings jump; the force also rises at contact, and is all a rigid
    probe has.) The transient ends when, at least ``transient_min_s`` after the onset,
    the smoothed pressures (or, without pressures, the force) change by less than
    the settle tolerance over ``settle_window_s``. The end of the run is trimmed at the
    last persistent contact sample, minus ``trim_end_s``.

    Parameters
    ----------
    t : (N,) s, increasing
    force : (N,) or (N, 3) N, tip force (any frame); NaN = excluded sample
    pressures : (N, 3) Pa gauge, or None (rigid probe)

    Returns
    -------
    ContactWindow
    """
    t = np.asarray(t, float)
    n = len(t)
    if n < 3:
        return ContactWindow(None, 0, 0, n, "none", "run too short for contact detection")
    dt = float(np.nanmedian(np.diff(t)))
    f = np.asarray(force, float).reshape(n, -1)
    p = None if pressures is None else np.asarray(pressures, float).reshape(n, -1)
    nb = max(5, int(round(baseline_s / dt)))
    persist = max(1, int(round(persist_s / dt)))
    win = max(1, int(round(settle_window_s / dt)))
    short = max(1, persist // 2) | 1  # light smoothing before thresholding

    def departs(sig: np.ndarray, floor: float) -> np.ndarray:
        mu, sd = _baseline_stats(sig, nb)
        s = moving_average(sig, short)
        thr = np.maximum(floor, sigma * sd)
        with np.errstate(invalid="ignore"):
            return np.any(np.abs(s - mu) > thr, axis=1)

    if nb * 2 > n:
        return ContactWindow(None, 0, 0, n, "none",
                             f"run too short ({n} samples) for a {baseline_s:g} s baseline; "
                             "no trimming")
    # a departure right at the end of the baseline means contact began inside it:
    # shrink the baseline until the onset lies clearly after it
    while True:
        fl_f = departs(f, force_floor)
        on_f = _first_persistent(fl_f, persist, nb)
        on_p = None
        if p is not None and np.isfinite(p).any():
            on_p = _first_persistent(departs(p, pressure_floor), persist, nb)
        first_on = min((i for i in (on_f, on_p) if i is not None), default=None)
        if first_on is None or first_on > nb + 1 or nb <= 6:
            break
        nb = max(6, nb // 2)
    cands = [(i, m) for i, m in ((on_p, "pressure"), (on_f, "force")) if i is not None]
    if not cands:
        return ContactWindow(None, 0, 0, n, "none",
                             "no contact onset found (no pressure jump or force rise after "
                             f"the first {baseline_s:g} s): the run is used whole")
    onset, method = min(cands, key=lambda c: c[0])  # a tie goes to the pressure (paper)
    # end of the transient: the settle signal stops changing
    sig, tol = (p, settle_pressure_tol) if on_p is not None else (f, settle_force_tol)
    s = moving_average(sig, win)
    first = min(n - 1, onset + int(round(transient_min_s / dt)))
    settled = None
    if first + win < n:
        with np.errstate(invalid="ignore"):
            change = np.nanmax(np.abs(s[win:] - s[:-win]), axis=1)  # change[i]: s[i+win]-s[i]
        ok = change <= tol
        idx = np.flatnonzero(ok[first:])
        settled = int(idx[0]) + first if idx.size else None
    note_settle = ""
    if settled is None:
        settled = first
        note_settle = (" (the signal never settled within tolerance; trimmed the minimum "
                       f"{transient_min_s:g} s only)")
    start = min(n, settled + int(round(transient_extra_s / dt)))
    # contact end: the last sample of persistent departure
    last = np.flatnonzero(fl_f[onset:])
    stop = n if not last.size else min(n, onset + int(last[-1]) + 1)
    if stop >= n - persist:
        stop = n  # in contact to the end (a short dip at the very end is noise)
    stop = max(start, stop - int(round(trim_end_s / dt)))
    note = (f"onset at t = {t[onset]:.2f} s (from the {method}), transient until "
            f"t = {t[settled]:.2f} s{note_settle}; kept t = {t[start] if start < n else t[-1]:.2f}"
            f"–{t[stop - 1] if stop > 0 else t[0]:.2f} s")
    return ContactWindow(onset, settled, start, stop, method, note)
