"""Pre-processing of probing runs, as in the paper (§III): smoothing and resampling onto a
common ``y_t`` grid (the contact onset and transient: :mod:`palpate.estimation.onset`).

Pure functions over arrays. Missing or excluded samples are NaN throughout: they are
skipped by the smoothing and the resampling, never filled in silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..estimation.onset import moving_average
from ..notices import Notice, NoticeKind, Notices

__all__ = [
    "smooth",
    "resample",
    "common_grid",
    "GridChoice",
]


def smooth(x: np.ndarray, window: int, method: str = "moving_average",
           order: int = 2) -> np.ndarray:
    """Smooth along axis 0 with ``method`` in ``moving_average | savgol | none``.

    ``savgol`` (Savitzky-Golay, polynomial ``order``) keeps peaks better than a moving
    average of the same width; NaN samples are bridged by linear interpolation for the
    filter and put back as NaN afterwards.
    """
    a = np.asarray(x, dtype=float)
    if method == "none" or window <= 1:
        return a.copy()
    if method == "moving_average":
        return moving_average(a, window)
    if method != "savgol":
        raise ValueError(f"unknown smoothing method {method!r}")
    from scipy.signal import savgol_filter

    n = a.shape[0]
    w = window if window % 2 else window - 1
    w = min(w, n if n % 2 else n - 1)
    if w <= order:
        return a.copy()
    flat = a.reshape(n, -1).copy()
    out = np.full_like(flat, np.nan)
    idx = np.arange(n)
    for j in range(flat.shape[1]):
        m = np.isfinite(flat[:, j])
        if m.sum() <= order + 1:
            continue
        filled = np.interp(idx, idx[m], flat[m, j])
        out[:, j] = np.where(m, savgol_filter(filled, w, order, mode="interp"), np.nan)
    return out.reshape(a.shape)


def resample(y: np.ndarray, values: np.ndarray, grid: np.ndarray,
             max_gap: float = np.inf) -> np.ndarray:
    """Linear interpolation of ``values(y)`` onto ``grid`` (paper: Matlab ``interp1``).

    Samples with non-finite ``y`` or value are skipped per channel. Grid points outside
    the range of the finite samples, or farther than ``max_gap`` from the nearest finite
    sample, are NaN (no extrapolation, no bridging of long gaps). ``y`` need not be
    sorted (it is stably sorted first).

    Parameters
    ----------
    y : (N,) m, sample positions (``y_t``)
    values : (N,) or (N, C)
    grid : (G,) m, increasing
    max_gap : m

    Returns
    -------
    (G,) or (G, C) array
    """
    y = np.asarray(y, float)
    v = np.asarray(values, float)
    g = np.asarray(grid, float)
    if len(y) == 0:  # a run with no sample in its window: nothing to interpolate
        return np.full((len(g),) + v.shape[1:], np.nan)
    flat = v.reshape(len(y), -1)
    out = np.full((len(g), flat.shape[1]), np.nan)
    order = np.argsort(y, kind="stable")
    ys, vs = y[order], flat[order]
    for j in range(flat.shape[1]):
        m = np.isfinite(ys) & np.isfinite(vs[:, j])
        if m.sum() < 2:
            continue
        yy, vv = ys[m], vs[m, j]
        r = np.interp(g, yy, vv)
        out[:, j] = np.where(_covered(g, yy, max_gap), r, np.nan)
    return out.reshape((len(g),) + v.shape[1:])


def _covered(g: np.ndarray, yy: np.ndarray, max_gap: float) -> np.ndarray:
    """(G,) bool: grid points inside the sorted samples' range ``yy`` and, with a finite
    ``max_gap`` [m], no farther than it from the nearest sample."""
    inside = (g >= yy[0]) & (g <= yy[-1])
    if np.isfinite(max_gap):
        k = np.clip(np.searchsorted(yy, g), 1, len(yy) - 1)
        near = np.minimum(np.abs(g - yy[k - 1]), np.abs(yy[k] - g))
        inside &= near <= max_gap
    return inside


def spatial_mean(y: np.ndarray, values: np.ndarray, grid: np.ndarray, length: float,
                 max_gap: float = np.inf) -> np.ndarray:
    """Smoothing along ``y`` with every position weighted alike (a force-controlled
    sweep's samples are uneven in ``y``: the tip sticks, then slips).

    The finite samples in each grid cell (the grid step wide, centred on its point) are
    averaged, then the cells' running mean over ``length`` (NaN cells left out, the
    window cut at the ends; an even number of cells uses one fewer, centred). Grid
    points farther than ``max_gap`` from any finite sample, or outside their range, are
    NaN. On a lane swept at several forces the same ``y``
    window then averages every run over the same tissue, whatever their speeds.

    Parameters
    ----------
    y : (N,) m;  values : (N,) or (N, C);  grid : (G,) m, evenly spaced, increasing
    length : m, the running mean's window (at least one cell)
    max_gap : m

    Returns
    -------
    (G,) or (G, C) array
    """
    y = np.asarray(y, float)
    v = np.asarray(values, float)
    g = np.asarray(grid, float)
    G = len(g)
    flat = v.reshape(len(y), -1)
    out = np.full((G, flat.shape[1]), np.nan)
    if G == 0 or len(y) == 0:
        return out.reshape((G,) + v.shape[1:])
    step = float(np.median(np.diff(g))) if G > 1 else 1.0
    w = max(1, int(round(length / step)))
    w -= 1 - w % 2  # centred: an even window uses window - 1 cells (as :func:`smooth`)
    h = w // 2
    cell = np.rint((y - g[0]) / step)
    for j in range(flat.shape[1]):
        m = np.isfinite(y) & np.isfinite(flat[:, j]) & (cell >= 0) & (cell < G)
        if m.sum() < 2:
            continue
        c = cell[m].astype(np.int64)
        n = np.bincount(c, minlength=G).astype(float)
        mean = np.where(n > 0, np.bincount(c, flat[m, j], minlength=G) / np.maximum(n, 1), np.nan)
        fin = np.isfinite(mean)
        cs = np.concatenate([[0.0], np.cumsum(np.where(fin, mean, 0.0))])
        cn = np.concatenate([[0], np.cumsum(fin)])
        lo, hi = np.clip(np.arange(G) - h, 0, G), np.clip(np.arange(G) + h + 1, 0, G)
        cnt = cn[hi] - cn[lo]
        r = np.where(cnt > 0, (cs[hi] - cs[lo]) / np.maximum(cnt, 1), np.nan)
        out[:, j] = np.where(_covered(g, np.sort(y[m]), max_gap), r, np.nan)
    return out.reshape((G,) + v.shape[1:])


@dataclass(frozen=True)
class GridChoice:
    """The common ``y_t`` grid and which runs it could not use."""

    grid: np.ndarray
    excluded: tuple[int, ...]
    notes: Notices


def common_grid(ranges: list[tuple[float, float]], step: float, mode: str = "intersection",
                min_overlap: float = 0.01,
                y_range: tuple[float, float] | None = None,
                names: list[str] | None = None) -> GridChoice:
    """Choose the common ``y_t`` grid of several runs.

    ``intersection`` (paper-like: compare runs only where all have data): runs that do
    not overlap the typical range (median start to median end) by ``min_overlap`` are
    excluded with a note, then the grid spans the overlap of the rest. If that is shorter
    than ``min_overlap``, the union is used instead, with a note. ``union``: the whole
    covered range; runs are NaN where they have no data.

    Parameters
    ----------
    ranges : list of (lo, hi) m, per run (NaN for a run with no data)
    step : m
    """
    names = names or [f"run {i}" for i in range(len(ranges))]
    r = np.array(ranges, float).reshape(-1, 2)
    ok = np.isfinite(r).all(axis=1) & (r[:, 1] > r[:, 0])
    excluded = [int(i) for i in np.flatnonzero(~ok)]
    notes = Notices(Notice(NoticeKind.RUN_SKIPPED, f"{names[i]}: no valid y_t samples after trimming; "
                           "not used", names[i]) for i in excluded)
    if y_range is not None:
        lo, hi = y_range
        grid = np.arange(lo, hi + step / 2, step)
        return GridChoice(grid, tuple(excluded), notes + Notices.one(
            NoticeKind.GRID, f"y_t grid set by y_range: {lo * 1e3:.1f}–{hi * 1e3:.1f} mm"))
    if not ok.any():
        return GridChoice(np.zeros(0), tuple(excluded), notes)
    if mode == "intersection":
        core_lo, core_hi = np.median(r[ok, 0]), np.median(r[ok, 1])
        keep = ok.copy()
        drop_notes = Notices()
        for i in np.flatnonzero(ok):
            ov = min(r[i, 1], core_hi) - max(r[i, 0], core_lo)
            if ov < min_overlap:
                keep[i] = False
                drop_notes += Notices.one(
                    NoticeKind.RUN_SKIPPED,
                    f"{names[i]}: y_t range {r[i, 0] * 1e3:.1f}–{r[i, 1] * 1e3:.1f} mm overlaps "
                    f"the other runs ({core_lo * 1e3:.1f}–{core_hi * 1e3:.1f} mm) by less than "
                    f"{min_overlap * 1e3:.1f} mm; not used", run=names[i])
        if keep.any():
            lo, hi = r[keep, 0].max(), r[keep, 1].min()
            if hi - lo >= min_overlap:
                grid = np.arange(np.ceil(lo / step - 1e-9) * step, hi + 1e-12, step)
                dropped = [int(i) for i in np.flatnonzero(ok & ~keep)]
                return GridChoice(grid, tuple(excluded + dropped), notes + drop_notes)
        notes += Notices.one(NoticeKind.GRID, f"the runs have no common y_t overlap of {min_overlap * 1e3:.1f} "
                             "mm (intersection empty); used the union of their ranges, NaN where a run has "
                             "no data")
    lo, hi = r[ok, 0].min(), r[ok, 1].max()
    grid = np.arange(np.ceil(lo / step - 1e-9) * step, hi + 1e-12, step)
    return GridChoice(grid, tuple(excluded), notes)
