"""A matched filter with a stated false-alarm budget over a stiffness-coefficient map.

The map's excess over its background, in units of its standard error,
``Z = (C − b)/σ`` (:mod:`.contact_coef`: ``σ`` from the repeats), is tested against
disc templates of the nut sizes the user configures (radius = half the nut's width
across the corners). Along a map row the noise is correlated over the smoothing
window ``W`` (a moving average of white noise has the triangular autocorrelation
``ρ(Δ) = max(0, 1 − |Δ|/W)``); rows are independent. For a disc centred at
``(x0, y0)`` with radius ``R`` the statistic

    T = Σ_rows Σ_{cells of the chord} Z / sqrt(Σ_rows V(n_row)),
    V(n) = n + 2 Σ_{m=1}^{n−1} (n − m) ρ(m Δy)

is the generalised likelihood-ratio (GLR) statistic of a uniform rise over the disc
in Gaussian noise with that covariance (unit variance under the null: Kay,
*Fundamentals of Statistical Signal Processing II*, 1998, §4.3, the matched filter
``sᵀC⁻¹x / sqrt(sᵀC⁻¹s)`` with ``C⁻¹s`` replaced by ``s``, the filter for a flat
template, whose variance is exactly ``sᵀCs``). Its maximum over positions and sizes
is compared with a threshold set from a target false-alarm rate on null phantoms
(the look-elsewhere effect and every departure of the real noise from this model are
in that distribution), or, without such a calibration, by Monte Carlo of the noise
model itself on the same map geometry (:func:`noise_threshold`).

Every local maximum of ``T`` is a candidate, tried in descending order; a candidate
whose disc lies mostly where the map has no value, or whose centre is at the end of
the scanned ``y_t`` range (a trend, not a localised rise), is passed over, not the
phantom. The centre's standard deviation is the profile-likelihood half-width: the
region where ``T ≥ sqrt(T_max² − 1)`` (the log-likelihood ratio within ½ of its
maximum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Candidate", "MatchedResult", "residual_map", "statistic_map", "candidates",
           "matched_detect", "noise_threshold", "threshold_from_nulls", "correlated_noise"]


@dataclass(frozen=True)
class Candidate:
    """A local maximum of the matched-filter statistic.

    centre : (x_t, y_t) m;  T : the statistic (unit-variance units);  radius : m, the
    template's;  size : the template's name (nut size);  sigma : (σ_x, σ_y) m, the
    profile-likelihood half-widths (inf when T < 1);  coverage : fraction of the
    disc's cells with a value;  valid : tried (True) or passed over (False, ``why``).
    """

    centre: tuple[float, float]
    T: float
    radius: float
    size: str
    sigma: tuple[float, float]
    coverage: float
    valid: bool
    why: str = ""


@dataclass(frozen=True)
class MatchedResult:
    """The matched filter's decision on one map.

    detected : best valid candidate at or above the threshold
    best : that candidate (or the best valid one below it; None without any)
    candidates : every local maximum, in descending T (at most 20)
    threshold : the decision threshold on T;  threshold_source : where it came from
    false_alarm_rate : the budget the threshold was set for (per phantom)
    t_max : the best valid candidate's T (the calibration statistic; −inf: none)
    """

    detected: bool
    best: Candidate | None
    candidates: tuple[Candidate, ...]
    threshold: float
    threshold_source: str
    false_alarm_rate: float
    t_max: float


def residual_map(C: np.ndarray, sigma: np.ndarray, window: int | None = None,
                 min_cells: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """``Z = (C − b)/σ`` and the background ``b`` (P, G): each row's running median over
    ``window`` cells (None: the row's median), the whole map's median for a row with
    fewer than ``min_cells`` values."""
    from .contact_coef import running_median

    C = np.asarray(C, float)
    fin = np.isfinite(C) & np.isfinite(sigma) & (np.asarray(sigma) > 0)
    P, G = C.shape
    allb = float(np.median(C[fin])) if fin.any() else math.nan
    Cf = np.where(fin, C, np.nan)
    if window:
        b = running_median(Cf, window)
    else:
        b = np.repeat(np.nanmedian(np.where(fin.any(1)[:, None], Cf, 0.0), 1)[:, None], G, 1)
    few = fin.sum(1) < min_cells
    b[few] = allb
    b = np.where(np.isfinite(b), b, allb)
    with np.errstate(invalid="ignore", divide="ignore"):
        Z = np.where(fin, (C - b) / sigma, np.nan)
    return Z, b


def _V(n_max: int, dy: float, W: float) -> np.ndarray:
    """V(n) for n = 0..n_max: variance of a sum of n consecutive unit-variance cells
    with the triangular correlation of a moving average of width W."""
    m = np.arange(n_max + 1)
    rho = np.clip(1.0 - m * dy / W, 0.0, None) if W > 0 else (m == 0).astype(float)
    # V(n) = n + 2 Σ_{k=1}^{n-1} (n-k) ρ_k = Σ_{k} ... via cumulative sums
    c1 = np.concatenate([[0.0], np.cumsum(rho[1:])])          # Σ_{k=1}^{j} ρ_k
    c2 = np.concatenate([[0.0], np.cumsum(m[1:] * rho[1:])])  # Σ_{k=1}^{j} k ρ_k
    n = m.astype(float)
    j = np.maximum(m - 1, 0)
    return n + 2.0 * (n * c1[j] - c2[j])


def statistic_map(Z: np.ndarray, x_rows: np.ndarray, y: np.ndarray, radii: dict[str, float],
                  corr_length: float, x_res: float = 5e-4, y_every: int = 2
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """T over disc centres and template sizes (module docstring).

    Parameters
    ----------
    Z : (P, G) residual map in σ (NaN: no value);  x_rows : (P,) m, row centres
    y : (G,) m, the y_t grid (uniform);  radii : {size name: radius [m]}
    corr_length : [m] the noise correlation length W along y
    x_res : [m] spacing of the centres in x;  y_every : centres every this many y cells

    Returns
    -------
    T (S, NX, NY), coverage (S, NX, NY), x0 (NX,), y0 (NY,), size names (S,)
    """
    Z = np.asarray(Z, float)
    P, G = Z.shape
    x_rows = np.asarray(x_rows, float)
    y = np.asarray(y, float)
    dy = float(np.median(np.diff(y))) if G > 1 else 1.0
    fin = np.isfinite(Z)
    Z0 = np.where(fin, Z, 0.0)
    cz = np.concatenate([np.zeros((P, 1)), np.cumsum(Z0, 1)], 1)
    cn = np.concatenate([np.zeros((P, 1)), np.cumsum(fin, 1)], 1)
    V = _V(G, dy, corr_length)
    half_step = 0.5 * (float(np.median(np.diff(np.sort(x_rows)))) if P > 1 else 0.0)
    x0 = np.arange(x_rows.min() - half_step, x_rows.max() + half_step + 1e-12, x_res) \
        if P else np.zeros(0)
    jy = np.arange(0, G, max(1, int(y_every)))
    names = list(radii)
    T = np.full((len(names), len(x0), len(jy)), -np.inf)
    cov = np.zeros_like(T)
    for si, nm in enumerate(names):
        R = radii[nm]
        num = np.zeros((len(x0), len(jy)))
        var = np.zeros_like(num)
        tot = np.zeros_like(num)
        fc = np.zeros_like(num)
        for p in range(P):
            dx = x_rows[p] - x0                                  # (NX,)
            inside = np.abs(dx) < R
            if not inside.any():
                continue
            k = np.where(inside, np.floor(np.sqrt(np.clip(R * R - dx * dx, 0, None)) / dy), -1)
            k = k.astype(int)[:, None]                            # (NX, 1)
            lo = np.clip(jy[None, :] - k, 0, G)
            hi = np.clip(jy[None, :] + k + 1, 0, G)
            hi = np.where(k >= 0, hi, lo)                         # rows outside the disc: empty
            n = (cn[p, hi] - cn[p, lo]).astype(int)
            num += cz[p, hi] - cz[p, lo]
            var += V[n]
            fc += n
            tot += np.where(k >= 0, 2 * k + 1, 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            T[si] = np.where(var > 0, num / np.sqrt(var), -np.inf)
            cov[si] = np.where(tot > 0, fc / tot, 0.0)
    return T, cov, x0, y[jy], names


def _profile_sigma(Ts: np.ndarray, ix: int, iy: int, x0: np.ndarray, y0: np.ndarray
                   ) -> tuple[float, float]:
    """Half-widths of ``T ≥ sqrt(T_peak² − 1)`` through the peak, along x and along y."""
    tp = Ts[ix, iy]
    if not tp > 1.0:
        return math.inf, math.inf
    lvl = math.sqrt(tp * tp - 1.0)

    def span(line: np.ndarray, i: int, coord: np.ndarray) -> float:
        lo = i
        while lo > 0 and line[lo - 1] >= lvl:
            lo -= 1
        hi = i
        while hi < len(line) - 1 and line[hi + 1] >= lvl:
            hi += 1
        step = float(np.median(np.diff(coord))) if len(coord) > 1 else 0.0
        # the grid's own resolution is a floor: a uniform error over one step, σ = step/√12
        return max(0.5 * float(coord[hi] - coord[lo]), step / math.sqrt(12.0))

    return span(Ts[:, iy], ix, x0), span(Ts[ix], iy, y0)


def candidates(T: np.ndarray, cov: np.ndarray, x0: np.ndarray, y0: np.ndarray,
               names: list[str], radii: dict[str, float], y_range: tuple[float, float], *,
               edge: float = 3e-3, min_coverage: float = 0.3, neighbourhood: float = 3e-3,
               limit: int = 20) -> list[Candidate]:
    """Local maxima of max-over-sizes T, in descending order, each marked valid or not."""
    from scipy import ndimage

    if T.size == 0:
        return []
    Tm = T.max(0)
    si_best = T.argmax(0)
    fy = max(1, int(round(neighbourhood / (float(np.median(np.diff(y0))) if len(y0) > 1 else 1))))
    fx = max(1, int(round(neighbourhood / (float(np.median(np.diff(x0))) if len(x0) > 1 else 1))))
    mx = ndimage.maximum_filter(np.where(np.isfinite(Tm), Tm, -1e300), size=(2 * fx + 1, 2 * fy + 1),
                                mode="nearest")
    peaks = np.argwhere((Tm >= mx) & np.isfinite(Tm))
    order = np.argsort(-Tm[peaks[:, 0], peaks[:, 1]])
    out: list[Candidate] = []
    for ix, iy in peaks[order][:limit]:
        si = int(si_best[ix, iy])
        nm = names[si]
        c = float(cov[si, ix, iy])
        yc = float(y0[iy])
        why = ""
        if yc < y_range[0] + edge or yc > y_range[1] - edge:
            why = (f"at the end of the scanned y_t range ({1e3 * yc:.1f} mm): a trend, not a "
                   "localised rise")
        elif c < min_coverage:
            why = f"the map has values on only {100 * c:.0f} % of its disc"
        sig = _profile_sigma(T[si], int(ix), int(iy), x0, y0)
        out.append(Candidate((float(x0[ix]), yc), float(Tm[ix, iy]), float(radii[nm]), nm, sig,
                             c, not why, why))
    return out


def matched_detect(Z: np.ndarray, x_rows: np.ndarray, y: np.ndarray, radii: dict[str, float],
                   corr_length: float, threshold: float, threshold_source: str,
                   false_alarm_rate: float, **kw) -> MatchedResult:
    """Run the filter on a residual map and decide (module docstring). ``kw`` go to
    :func:`candidates` (``edge``, ``min_coverage``, ``neighbourhood``)."""
    Z = np.asarray(Z, float)
    fin = np.isfinite(Z)
    if not fin.any():
        return MatchedResult(False, None, (), threshold, threshold_source, false_alarm_rate,
                             -math.inf)
    cols = np.flatnonzero(fin.any(0))
    y = np.asarray(y, float)
    T, cov, x0, y0, names = statistic_map(Z, x_rows, y, radii, corr_length)
    cands = candidates(T, cov, x0, y0, names, radii, (float(y[cols[0]]), float(y[cols[-1]])), **kw)
    valid = [c for c in cands if c.valid]
    best = valid[0] if valid else None
    t_max = best.T if best else -math.inf
    return MatchedResult(bool(best and best.T >= threshold), best, tuple(cands), float(threshold),
                         threshold_source, float(false_alarm_rate), float(t_max))


def correlated_noise(mask: np.ndarray, dy: float, corr_length: float,
                     rng: np.random.Generator) -> np.ndarray:
    """Unit-variance Gaussian noise on ``mask`` (P, G) with the moving-average correlation
    of width ``corr_length`` along each row (NaN off the mask)."""
    P, G = mask.shape
    w = max(1, int(round(corr_length / dy)))
    raw = rng.standard_normal((P, G + w - 1))
    k = np.ones(w) / math.sqrt(w)
    z = np.stack([np.convolve(r, k, mode="valid") for r in raw])
    return np.where(mask, z, np.nan)


def noise_threshold(mask: np.ndarray, x_rows: np.ndarray, y: np.ndarray,
                    radii: dict[str, float], corr_length: float, false_alarm_rate: float,
                    draws: int = 200, seed: int = 0, window: int | None = None, **kw) -> float:
    """The (1 − α) quantile of the best valid T on ``draws`` pure-noise maps of the same
    geometry (the noise model of the module docstring, background removed per row as
    on the real map): the threshold when no null-phantom calibration is available."""
    rng = np.random.default_rng(seed)
    y = np.asarray(y, float)
    dy = float(np.median(np.diff(y)))
    t = []
    for _ in range(draws):
        z = correlated_noise(mask, dy, corr_length, rng)
        Z, _ = residual_map(z, np.ones_like(z), window)
        t.append(matched_detect(Z, x_rows, y, radii, corr_length, math.inf, "", 0.0, **kw).t_max)
    return threshold_from_nulls(t, false_alarm_rate)


def threshold_from_nulls(t_null, false_alarm_rate: float) -> float:
    """The threshold that a fraction ``false_alarm_rate`` of the null statistics reach:
    the empirical (1 − α) quantile, taken at the order statistic that keeps the
    empirical false-alarm rate at or below α (``method="higher"``)."""
    t = np.asarray([v for v in t_null if v is not None], float)
    t = np.where(np.isfinite(t), t, -1e300)
    if t.size == 0:
        raise ValueError("no null statistic to set the threshold from")
    if not 0 < false_alarm_rate < 1:
        raise ValueError(f"false_alarm_rate: must be in (0, 1), got {false_alarm_rate}")
    return float(np.quantile(t, 1.0 - false_alarm_rate, method="higher"))
