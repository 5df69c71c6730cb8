"""A hump-proof stiffness channel: the local Hertz contact coefficient ``C`` and surface
``e`` from every continuum scenario and repeat (issue 17).

On Hertzian tissue a sphere of radius r_s pressed to the depth ``δ`` below the real
surface carries ``F = C δ^{3/2}`` with ``C = (4/3) E* √r_s`` (Johnson, *Contact
Mechanics*, 1985, eq. 4.22). Below the nominal plane the probe's indentation is
``d = δ + e`` (``e`` = how far the real surface lies below the plane; a hump has
``e < 0``), so

    F = C (d − e)^{3/2}                                           (docs/model.md §9.1)

and, raised to 2/3, ``F^{2/3} = a d − a e`` with ``a = C^{2/3}``: a straight line in
``d``. The scenarios indent to different depths at the same place, so a weighted
least-squares line through every run's ``(d, F^{2/3})`` in a map cell gives ``C`` and
``e`` at once. A surface hump moves ``e`` and leaves ``C`` alone; a stiffer inclusion
raises ``C``. Unlike the two-run ``k*`` the fit needs no same-point pairs: every sample
lands in the cell of its own estimated tip position ``(x_t, y_t)`` (not the commanded
line), whichever run it came from.

The standard error of ``C`` comes from the repeats: the same fit on each repeat's runs
alone gives ``C_r``; their spread about the cell's mean, pooled robustly along each
map row (a median of χ² variables, scaled), is the noise of one repeat, divided by
√R for the mean (the standard error of the mean, SEM), and scaled per cell by the
fit's own precision there (cells with fewer runs or a narrower spread of depths are
noisier). The map's structure (a nodule, level steps between rows) does not enter it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .maps import _bin_of, x_bins
from .types import RunProfile, Source

__all__ = ["CoefMap", "fit_cells", "coef_map", "colocated", "running_median"]

#: 2/3: the linearising power of the Hertz law (F^{2/3} is linear in d)
_P = 2.0 / 3.0


@dataclass(frozen=True)
class CoefMap:
    """The contact-coefficient maps over (x_t, y_t) (rows: x_t bins, columns: y_t grid).

    Attributes
    ----------
    x : (P,) m, centre of each x_t bin;  y : (G,) m, the y_t grid
    C : (P, G) N/m^1.5, the Hertz coefficient of ``F = C (d − e)^1.5`` (NaN: no fit)
    e : (P, G) m, the surface below the nominal plane from the same fit
    sigma : (P, G) N/m^1.5, standard error of ``C`` (from the repeats)
    x_cell : (P, G) m, mean estimated x_t of the samples in each cell
    runs : (P, G) int, samples (run grid points) in each cell
    repeats : number of repeats behind the map
    sigma_one : N/m^1.5, the pooled noise of one repeat's C (median over rows)
    source : the load source (B, T)
    step : m, the x_t bin width
    """

    x: np.ndarray
    y: np.ndarray
    C: np.ndarray
    e: np.ndarray
    sigma: np.ndarray
    x_cell: np.ndarray
    runs: np.ndarray
    repeats: int
    sigma_one: float
    source: Source
    step: float


def fit_cells(cell: np.ndarray, d: np.ndarray, F: np.ndarray, n_cells: int,
              min_samples: int = 3, min_spread: float = 3e-4
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Weighted least squares of ``F^{2/3} = a (d − e)`` per cell (vectorised).

    Parameters
    ----------
    cell : (N,) int, the cell of each sample (−1: none)
    d : (N,) m, indentation below the nominal plane;  F : (N,) N, normal load (> 0)
    n_cells : number of cells
    min_samples : fewest samples a cell needs
    min_spread : [m] smallest range of ``d`` in a cell (the line's lever arm)

    Returns
    -------
    C (n_cells,) N/m^1.5, e (n_cells,) m, n (n_cells,) samples used, prec (n_cells,)
    the relative precision of ``C``, 1/se² up to a common factor (NaN where no fit).
    The weights are ``F^{2/3}``: with a constant noise in ``F`` the variance of
    ``F^{2/3}`` scales as ``F^{−2/3}``.
    """
    ok = (cell >= 0) & np.isfinite(d) & np.isfinite(F) & (F > 0)
    c, dd, z = cell[ok], d[ok], F[ok] ** _P
    w = z.copy()

    def s(v):
        return np.bincount(c, v, minlength=n_cells)

    Sw, Sd, Sz = s(w), s(w * dd), s(w * z)
    Sdd, Sdz = s(w * dd * dd), s(w * dd * z)
    n = np.bincount(c, minlength=n_cells)
    dmin = np.full(n_cells, np.inf)
    dmax = np.full(n_cells, -np.inf)
    np.minimum.at(dmin, c, dd)
    np.maximum.at(dmax, c, dd)
    with np.errstate(invalid="ignore", divide="ignore"):
        Sxx = Sdd - Sd * Sd / Sw  # weighted spread of d about its mean
        a = (Sdz - Sd * Sz / Sw) / Sxx
        b = (Sz - a * Sd) / Sw
        good = (n >= min_samples) & (dmax - dmin >= min_spread) & (Sxx > 0) & (a > 0)
        C = np.where(good, a ** 1.5, np.nan)
        e = np.where(good, -b / a, np.nan)
        # se(a)^2 ∝ 1/Sxx (unit residual variance); C = a^1.5 -> se(C) = 1.5 a^0.5 se(a)
        prec = np.where(good, Sxx / (2.25 * np.abs(a)), np.nan)
    return C, e, n, prec


def fit_by_pass(cell: np.ndarray, pas: np.ndarray, d: np.ndarray, F: np.ndarray, n_cells: int,
                min_samples: int = 3, min_spread: float = 3e-4
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`fit_cells` with each pass's samples fitted apart within a cell, then the
    passes' fits combined by their precision (inverse-variance weights).

    ``pas`` (N,) int is each sample's pass (its commanded line). Within one pass the
    scenarios' tips slid over the same strip of surface; a tip pushed into the next
    pass's bin (off a hump's flank, or a nut's edge) rides on another strip whose surface
    height differs, and one line through both strips would read that step as ``C``.
    """
    pas = np.asarray(pas)
    NP = int(pas.max()) + 1 if pas.size else 1
    sub = np.where(cell >= 0, cell * NP + pas, -1)
    C, e, n, prec = fit_cells(sub, d, F, n_cells * NP, min_samples, min_spread)
    C, e, n, prec = (v.reshape(n_cells, NP) for v in (C, e, n, prec))
    ok = np.isfinite(C) & np.isfinite(prec) & (prec > 0)
    w = np.where(ok, prec, 0.0)
    W = w.sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        Cc = np.where(W > 0, (w * np.where(ok, C, 0.0)).sum(1) / W, np.nan)
        ec = np.where(W > 0, (w * np.where(ok, e, 0.0)).sum(1) / W, np.nan)
    nc = np.where(ok, n, 0).sum(1)
    return Cc, ec, nc, np.where(W > 0, W, np.nan)


def colocated(cell: np.ndarray, x: np.ndarray, half: float) -> np.ndarray:
    """``cell`` with −1 for every sample farther than ``half`` from its cell's median
    x_t (or with no x_t): a cell then compares tips that were at one place."""
    cell = np.asarray(cell).copy()
    ok = (cell >= 0) & np.isfinite(x)
    cell[~ok] = -1
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return cell
    order = idx[np.argsort(cell[idx], kind="stable")]
    cs = cell[order]
    cut = np.flatnonzero(np.diff(cs)) + 1
    for grp in np.split(order, cut):
        m = np.median(x[grp])
        far = grp[np.abs(x[grp] - m) > half]
        cell[far] = -1
    return cell


def running_median(V: np.ndarray, w: int) -> np.ndarray:
    """Centred running median of each row of ``V`` (P, G) over ``w`` cells, NaN-aware
    (a cell with no finite neighbour in its window is NaN; the window is cut at the ends)."""
    V = np.asarray(V, float)
    P, G = V.shape
    h = w // 2
    pad = np.pad(V, ((0, 0), (h, h)), constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * h + 1, axis=1)  # (P, G, w)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows
        return np.nanmedian(win, axis=2)


def _chi2_median_ratio(k: int) -> float:
    """median(χ²_k)/k, to turn a median of variance estimates into a variance."""
    from scipy.stats import chi2

    return float(chi2.median(k) / k)


def coef_map(profiles: list[RunProfile], passes: np.ndarray, grid: np.ndarray, *,
             src: Source = Source.B, x_step: float | None = None, min_samples: int = 3,
             min_spread: float = 3e-4, min_indentation: float = 0.0,
             scenarios: tuple[str, ...] | None = None, background: float = 0.04,
             max_dx: float | None = None, by_pass: bool = True) -> CoefMap | None:
    """The C, e and σ maps of the continuum runs' channels (module docstring).

    Parameters
    ----------
    profiles : the runs on the common y_t grid (channels ``x`` = x_t [m], ``d`` [m],
        ``fz_<src>`` [N], the tip force's z in the base frame; compression < 0)
    passes : (P0,) m, the pass lines (bins are centred on them)
    grid : (G,) m, the y_t grid
    src : the load source (B: base readings, T: tip sensor)
    x_step : [m] x_t bin width (None: the lines' spacing)
    min_samples, min_spread : see :func:`fit_cells`
    scenarios : the scenarios to fit (None: every continuum scenario)
    background : [m] window of the running median that is a row's slow level (the
        repeats' spread is taken about it; longer than twice the largest nut)
    max_dx : [m] a cell's samples must lie within ``max_dx/2`` of their median x_t (the
        others are left out of it): over a hump, two scenarios' tips a few mm apart sit on
        surfaces of different height, and one line through them would read that as C
    by_pass : fit each pass's samples in a cell apart and combine them
        (:func:`fit_by_pass`); False: one line through every sample in the cell
    min_indentation : [m] samples indenting less than this below the plane are left out
        (a hump makes d small; d − e stays positive, so the default keeps them)

    Returns None when no continuum run carries ``x``, ``d`` and the force.
    """
    fz = src.key("fz")
    runs = [r for r in profiles if r.used and r.run.probe == "continuum"
            and all(k in r.channels for k in ("x", "d", fz))
            and (scenarios is None or r.run.scenario in scenarios)]
    if not runs:
        return None
    grid = np.asarray(grid, float)
    G = len(grid)
    centres, step = x_bins(np.asarray(passes, float), [r.channels["x"] for r in runs], x_step)
    P = len(centres)
    reps = sorted({r.run.repeat for r in runs})
    rep_ix = {k: i for i, k in enumerate(reps)}
    gi = np.arange(G)
    dy = float(np.median(np.diff(grid))) if G > 1 else 1.0
    bg_cells = max(3, int(round(background / dy)))
    cells, ds, Fs, xs, rr, pp = [], [], [], [], [], []
    for r in runs:
        row = _bin_of(r.channels["x"], centres, step)
        d = np.asarray(r.channels["d"], float)
        keep = (row >= 0) & (d >= min_indentation) if min_indentation > 0 else row >= 0
        cells.append(np.where(keep, row * G + gi, -1))
        ds.append(d)
        Fs.append(-np.asarray(r.channels[fz], float))
        xs.append(np.asarray(r.channels["x"], float))
        rr.append(np.full(G, rep_ix[r.run.repeat]))
        pp.append(np.full(G, int(r.pass_index)))
    cell, d, F, x, rep, pas = (np.concatenate(v) for v in (cells, ds, Fs, xs, rr, pp))
    pas = np.maximum(pas, 0)

    def fit(c, k):
        return (fit_by_pass(c, pas, d, F, n_cells, k, min_spread) if by_pass
                else fit_cells(c, d, F, n_cells, k, min_spread))
    n_cells = P * G
    if max_dx is not None:
        cell = colocated(cell, x, 0.5 * max_dx)
    C, e, n, prec = fit(cell, min_samples)
    # mean x_t of the samples in each cell
    ok = (cell >= 0) & np.isfinite(x)
    cnt = np.bincount(cell[ok], minlength=n_cells)
    with np.errstate(invalid="ignore", divide="ignore"):
        x_cell = np.bincount(cell[ok], x[ok], minlength=n_cells) / cnt
    x_cell = np.where(cnt > 0, x_cell, np.nan)
    R = len(reps)
    sig = np.full(n_cells, np.nan)
    sigma_one = math.nan
    if R >= 2:
        # the same fit on each repeat alone (two depths are still needed per cell)
        Cr = np.full((R, n_cells), np.nan)
        for k in range(R):
            cr = np.where(rep == k, cell, -1)
            Cr[k] = fit(cr, 2)[0]
        # each repeat's slow level (a run's own offset in d moves its whole line) is not
        # the noise a localised rise competes with: take it out row by row first
        Cr = np.stack([(c.reshape(P, G) - running_median(c.reshape(P, G), bg_cells)).ravel()
                       for c in Cr])
        m = np.isfinite(Cr).sum(0)
        with np.errstate(invalid="ignore", divide="ignore"):
            # nanmean by hand: the same sum and count, without its warning on empty cells
            mu = np.nansum(np.where(m >= 2, Cr, np.nan), axis=0) / np.where(m >= 2, m, np.nan)
            v = np.nansum((Cr - mu) ** 2, axis=0) / np.maximum(m - 1, 1)  # one repeat's var
            # relative precision of each cell's repeat fits, to compare cells
            vrel = v * np.where(np.isfinite(prec), prec, np.nan)
        vrel = np.where(m >= 2, vrel, np.nan).reshape(P, G)
        # per row: median of the precision-scaled one-repeat variances (χ² with R−1
        # degrees of freedom), robust against the few cells of a nodule or an outlier
        ratio = _chi2_median_ratio(R - 1)
        rowv = np.array([np.nanmedian(vrel[p]) / ratio if np.isfinite(vrel[p]).sum() >= 10
                         else np.nan for p in range(P)])
        allv = np.nanmedian(vrel) / ratio if np.isfinite(vrel).any() else math.nan
        rowv = np.where(np.isfinite(rowv), rowv, allv)
        # vrel estimates s²·R (s² the residual variance of F^{2/3}); the all-repeat fit's
        # variance in a cell is s²/prec, one repeat's at the median precision s²·R/p_med
        with np.errstate(invalid="ignore", divide="ignore"):
            sig = np.sqrt(rowv[:, None] / (R * prec.reshape(P, G))).ravel()
        p_med = np.nanmedian(prec) if np.isfinite(prec).any() else math.nan
        if math.isfinite(allv) and p_med > 0:
            sigma_one = float(math.sqrt(allv / p_med))
    shape = (P, G)
    return CoefMap(np.array(centres, float), grid, C.reshape(shape), e.reshape(shape),
                   sig.reshape(shape), x_cell.reshape(shape), n.reshape(shape), R,
                   sigma_one, src, float(step))
