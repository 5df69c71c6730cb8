"""Nodule detection and localisation from stiffness maps over (x_t, y_t).

The paper (§III, Fig. 9) found that over a hard nodule ``k_z`` peaks almost on top of
it, while ``k_y`` peaks just *before* it (earlier along the probing path, i.e. at a
smaller ``y_t``: the phantom slides along -y so ``y_t`` grows with time). Detection
here is on the ``k_z`` map; the ``k_y`` lead is measured and tested, and feeds the
confidence, but a nodule is never declared from ``k_y`` alone.

Algorithm (all thresholds in :class:`~palpate.imaging.settings.ImagingSettings`):

1. background ``b`` = median of the map; noise ``σ`` = the larger of the map's robust
   spread (1.4826 MAD about ``b``) and the median standard error of the map values
   (from the spread of the repeats);
2. the peak must exceed ``b`` by ``detection_sigma·σ`` *and* by ``detection_min_rel·b``,
   and must not sit on the edge of the scanned ``y_t`` range;
3. the nodule region is the connected set of map cells above half the peak contrast;
   its contrast-weighted centroid is the centre, its span the extent (FWHM);
4. confidence = logistic(z) · (0.5 + 0.5·consistency) · (0.8 + 0.2·k_y support), where
   z is the peak contrast in units of σ (logistic centred on ``detection_sigma``),
   consistency the fraction of single runs whose own maximum lies in the region, and
   k_y support 1 if the ``k_y`` maximum precedes the centre by at most ``ky_lead_max``
   (0 if not; 0.5 when there is no ``k_y`` map).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["NoduleDetection", "detect_nodule"]


@dataclass(frozen=True)
class NoduleDetection:
    """Result of :func:`detect_nodule` (lengths in m, stiffness in N/m).

    Attributes
    ----------
    detected : bool
    centre : (x_t, y_t) or None
    extent : (x, y) full widths at half contrast, or None; x is None with one pass
    confidence : float in [0, 1] (also given when nothing is detected)
    peak : (x_t, y_t) of the map's maximum
    peak_value, background, noise : N/m
    contrast : peak contrast relative to the background, (peak - b)/b
    z : peak contrast in units of the noise
    map_name : which map was used
    ky_peak_y : y_t of the k_y maximum in the nodule's pass(es) (mean), or None
    ky_lead : centre y minus ``ky_peak_y`` [m] (> 0: k_y peaks before), or None
    ky_precedes : the paper's finding holds here (k_y peaks within ``ky_lead_max``
        before the centre), or None without a k_y map
    reason : one sentence on why it was (not) detected
    """

    detected: bool
    centre: tuple[float, float] | None
    extent: tuple[float | None, float] | None
    confidence: float
    peak: tuple[float, float] | None
    peak_value: float
    background: float
    noise: float
    contrast: float
    z: float
    map_name: str
    ky_peak_y: float | None
    ky_lead: float | None
    ky_precedes: bool | None
    reason: str

    def to_dict(self) -> dict:
        return asdict(self)


def _none(map_name: str, reason: str, **kw) -> NoduleDetection:
    base = dict(detected=False, centre=None, extent=None, confidence=0.0, peak=None,
                peak_value=math.nan, background=math.nan, noise=math.nan,
                contrast=math.nan, z=math.nan, map_name=map_name, ky_peak_y=None,
                ky_lead=None, ky_precedes=None, reason=reason)
    base.update(kw)
    return NoduleDetection(**base)


def detect_nodule(kz_map: np.ndarray, x: np.ndarray, y: np.ndarray,
                  ky_map: np.ndarray | None = None,
                  run_profiles: list[tuple[int, np.ndarray]] | None = None,
                  sem: np.ndarray | None = None, *,
                  sigma: float = 5.0, min_rel: float = 0.08, ky_lead_max: float = 0.015,
                  map_name: str = "kz") -> NoduleDetection:
    """Detect and localise a stiff inclusion on a ``k_z`` map.

    Parameters
    ----------
    kz_map : (P, G) N/m, one row per pass (NaN = no data)
    x : (P,) m, x_t of each pass;  y : (G,) m, the y_t grid
    ky_map : (P, G) N/m or None
    run_profiles : list of (pass index, (G,) profile) of the single runs behind the map
    sem : (P, G) N/m, standard error of each map value (from the repeats), or None
    sigma, min_rel, ky_lead_max : thresholds (see module docstring)
    """
    K = np.asarray(kz_map, float)
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    fin = np.isfinite(K)
    if K.size == 0 or fin.sum() < 5:
        return _none(map_name, "no usable stiffness map (too few finite points)")
    b = float(np.median(K[fin]))
    mad = 1.4826 * float(np.median(np.abs(K[fin] - b)))
    noise = mad
    if sem is not None:
        se = np.asarray(sem, float)
        if np.isfinite(se).any():
            noise = max(noise, float(np.nanmedian(se)))
    noise = max(noise, 1e-12 * max(abs(b), 1.0))
    ip, ig = np.unravel_index(np.nanargmax(np.where(fin, K, -np.inf)), K.shape)
    peak_v = float(K[ip, ig])
    contrast = (peak_v - b) / abs(b) if b != 0 else math.inf
    z = (peak_v - b) / noise
    logistic = 1.0 / (1.0 + math.exp(-(z - sigma) / (0.25 * sigma)))
    common = dict(peak=(float(x[ip]), float(y[ig])), peak_value=peak_v, background=b,
                  noise=noise, contrast=contrast, z=z)
    # the peak must be inside the scanned range: a maximum on its edge is a trend
    fin_g = np.flatnonzero(np.isfinite(K[ip]))
    edge = ig <= fin_g[0] + 1 or ig >= fin_g[-1] - 1
    if z < sigma or contrast < min_rel:
        return _none(map_name, f"peak contrast {100 * contrast:.1f} % ({z:.1f} σ) of the "
                     f"background {b:.1f} N/m is below the threshold ({100 * min_rel:.0f} % "
                     f"and {sigma:g} σ): no nodule", confidence=logistic * 0.5, **common)
    if edge:
        return _none(map_name, f"the maximum ({100 * contrast:.1f} %, {z:.1f} σ) lies on the "
                     f"edge of the scanned y_t range at {1e3 * y[ig]:.1f} mm: a trend, not a "
                     "localised nodule", confidence=logistic * 0.5, **common)
    from scipy import ndimage

    half = b + 0.5 * (peak_v - b)
    above = fin & (K >= half)
    lab, _ = ndimage.label(above)
    reg = lab == lab[ip, ig]
    w = np.where(reg, K - b, 0.0)
    wsum = w.sum()
    xx, yy = np.meshgrid(x, y, indexing="ij")
    yc = float((w * yy).sum() / wsum)
    xc = float((w * xx).sum() / wsum)
    rows = np.flatnonzero(reg.any(axis=1))
    step = float(np.median(np.diff(y))) if len(y) > 1 else 0.0
    ext_y = max(float(yy[r][reg[r]].max() - yy[r][reg[r]].min()) + step for r in rows)
    ext_x = float(x[rows].max() - x[rows].min()) if len(rows) > 1 else None
    if ext_x is not None and len(x) > 1:
        ext_x += float(np.median(np.abs(np.diff(np.sort(x)))))
    # consistency of the single runs
    cons = 0.5
    if run_profiles:
        hits = tot = 0
        for p, prof in run_profiles:
            prof = np.asarray(prof, float)
            if p not in rows or not np.isfinite(prof).any():
                continue
            tot += 1
            j = int(np.nanargmax(prof))
            hits += bool(reg[p, j] or abs(y[j] - yc) <= ext_y / 2)
        cons = hits / tot if tot else 0.5
    # the paper's k_y finding
    ky_peak_y = ky_lead = ky_prec = None
    ky_sup = 0.5
    if ky_map is not None and np.isfinite(ky_map[rows]).any():
        Y = np.asarray(ky_map, float)
        peaks = [float(y[int(np.nanargmax(Y[r]))]) for r in rows if np.isfinite(Y[r]).any()]
        ky_peak_y = float(np.mean(peaks))
        ky_lead = yc - ky_peak_y
        ky_prec = bool(0.0 < ky_lead <= ky_lead_max)
        ky_sup = 1.0 if ky_prec else 0.0
    conf = logistic * (0.5 + 0.5 * cons) * (0.8 + 0.2 * ky_sup)
    reason = (f"k_z rises {100 * contrast:.0f} % ({z:.1f} σ) above the background "
              f"{b:.1f} N/m at y_t = {1e3 * yc:.1f} mm")
    if ky_prec is not None:
        reason += (f"; k_y peaks {1e3 * ky_lead:.1f} mm "
                   + ("before it, as the paper found" if ky_lead > 0 else "after it"))
    return NoduleDetection(True, (xc, yc), (ext_x, ext_y), float(conf), map_name=map_name,
                           ky_peak_y=ky_peak_y, ky_lead=ky_lead, ky_precedes=ky_prec,
                           reason=reason, **common)
