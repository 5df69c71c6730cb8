"""Nodule detection and localisation from stiffness maps over (x_t, y_t): the map
algorithm (:func:`detect_nodule`) and the policy that decides per probe which maps
must agree (:func:`detect_probe`).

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
from dataclasses import replace

import numpy as np

from .confidence import detection_scatter
from .hump import depth_test, map_level, region_cells, surface_hump_at
from .maps import build_maps
from .settings import ImagingSettings
from .types import ALL_SCENARIOS, Maps, NoduleDetection, PairProfile, RunProfile, Source, sem_key

__all__ = ["NoduleDetection", "detect_nodule", "detect_probe", "bootstrap_centre"]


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
    run_profiles : list of (row, (G,) profile) of the single runs behind the map; row is
        the map row (an int), or a (G,) int array of rows per point
    sem : (P, G) N/m, standard error of each map value (from the repeats), or None
    sigma, min_rel, ky_lead_max : thresholds (see module docstring)
    """
    K = np.asarray(kz_map, float)
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    fin = np.isfinite(K)
    if K.size == 0 or fin.sum() < 5:
        return _none(map_name, "no usable stiffness map (too few finite points)")
    from scipy import ndimage

    b, noise = map_level(K, sem)
    ip, ig = np.unravel_index(np.nanargmax(np.where(fin, K, -np.inf)), K.shape)
    peak_v = float(K[ip, ig])
    # the background and its noise from outside the peak's region (grown by a row and
    # by an eighth of the y span each way): a wide inclusion would otherwise lift the
    # median and the spread of a map not much larger than itself
    lab, _ = ndimage.label(fin & (K >= b + 0.5 * (peak_v - b)))
    grow = max(1, K.shape[1] // 8)
    near = ndimage.binary_dilation(lab == lab[ip, ig], np.ones((3, 2 * grow + 1), bool))
    outside = fin & ~near
    if outside.sum() >= max(5, fin.sum() // 4):
        b, noise = map_level(np.where(outside, K, np.nan), sem)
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
            if not np.isfinite(prof).any():
                continue
            j = int(np.nanargmax(prof))
            # a row per sample (a map that follows the tip): the row of its maximum
            pr = int(np.asarray(p)[j]) if np.ndim(p) else int(p)
            if pr not in rows:
                continue
            tot += 1
            hits += bool(reg[pr, j] or abs(y[j] - yc) <= ext_y / 2)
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


# ----------------------------------------------------------------------------------
# policy: which maps of a probe must agree


def _rows(maps: Maps, prof, i: int | None = None):
    """Map row(s) of a run or pair profile: per point when the map follows the tip."""
    if maps.x_bins is not None and "x" in prof.channels:
        x = prof.channels["x"] if i is None else np.atleast_2d(prof.channels["x"])[
            min(i, np.atleast_2d(prof.channels["x"]).shape[0] - 1)]
        return maps.rows_of(x)
    return prof.pass_index


def _detect_one(star: bool, src: Source, profiles: list[RunProfile],
                pairs: list[PairProfile], maps: Maps, s: ImagingSettings) -> NoduleDetection:
    """:func:`detect_nodule` on the flat ``k_z`` (or, with ``star``, the two-run ``k*_z``)
    map of ``src``, with the single runs (or pairs) behind it for the consistency check."""
    mname = src.key("kz_star" if star else "kz")
    ky_name = src.key("ky_star" if star else "ky")
    if star:
        if src is Source.R:
            use = [p for p in pairs if p.name == s.experiment.rigid_scenario]
            chn = Source.T.key("kz_star")
        else:
            use = ([p for p in pairs if p.name == ALL_SCENARIOS]
                   or [p for p in pairs if p.name != s.experiment.rigid_scenario])
            chn = mname
        rp = [(_rows(maps, p, i), row) for p in use if chn in p.channels
              for i, row in enumerate(p.channels[chn])]
    else:
        chn, probe = ((Source.T.key("kz"), "rigid") if src is Source.R else (mname, "continuum"))
        rp = [(_rows(maps, r), r.channels[chn]) for r in profiles
              if r.used and r.run.probe == probe and chn in r.channels]
    return detect_nodule(maps.values[mname], maps.x, maps.y, maps.values.get(ky_name), rp,
                         detection_scatter(maps.values, mname), sigma=s.detection.sigma,
                         min_rel=s.detection.min_rel, ky_lead_max=s.detection.ky_lead_max,
                         map_name=mname)


def detect_probe(profiles: list[RunProfile], pairs: list[PairProfile], maps: Maps,
                 s: ImagingSettings, src: Source | None = None
                 ) -> tuple[NoduleDetection, Source | None]:
    """Nodule detection on the k_z maps of the best source (B, else T, else R).

    ``detection.map = both`` (default): a stiffer inclusion raises the flat-surface
    ``k_z`` and, where the scenarios' indentations differ enough, the two-run ``k*_z``;
    a surface hump raises only the flat ``k_z`` (less indentation below the plane is
    needed for the same force) and shows in the surface map. So:

    * flat and ``k*_z`` agree in place and in size (log-contrast ratio
      ``log(1+c*)/log(1+c) >= confirm_ratio``) -> nodule; centre = inverse-variance (z²)
      weighted mean of the two, extent of the flat map, confidence the geometric mean;
    * they agree in place but k* rises much less -> a hump on Hertzian tissue (flat k
      grows as (1+η/δ)^1.5, k* as (1+η/δ)^0.5 for a hump η over indentation δ), none;
    * flat only -> none (a hump cannot be ruled out; the surface map is quoted when it
      shows one, but is itself biased over stiff tissue, so it does not decide);
    * ``k*_z`` only -> noise, none.

    Returns the detection and the source whose maps it used (None when no source has
    a usable map).
    """
    has = lambda m: m in maps.values and np.isfinite(maps.values[m]).any()  # noqa: E731
    for cand in ((src,) if src else (Source.B, Source.T, Source.R)):
        flat, star = cand.key("kz"), cand.key("kz_star")
        if has(flat) or has(star):
            src = cand
            break
    else:
        return detect_nodule(np.zeros((0, 0)), np.zeros(0), np.zeros(0), map_name="none"), None
    return _policy(src, flat, star, has, profiles, pairs, maps, s), src


def _policy(src: Source, flat: str, star: str, has, profiles, pairs, maps: Maps,
            s: ImagingSettings) -> NoduleDetection:
    """:func:`detect_probe` once the source is chosen."""
    # matched (imaging/detect_coef.py) needs the continuum runs' C map; here, on the maps
    # alone (the rigid probe, the ideal-sensor maps), the paper's policy stands in
    mode = "paper" if s.detection.map == "matched" else s.detection.map
    ename = src.key("e")
    if mode == "paper":
        return _paper_policy(src, flat, star, has, profiles, pairs, maps, s)
    if mode == "kz" or (mode == "both" and not has(star)):
        n = _detect_one(False, src, profiles, pairs, maps, s)
        if mode == "both":
            n = replace(n, reason=n.reason + " (no two-run k*_z map to confirm it: flat "
                        "k_z alone cannot tell a stiff inclusion from a surface hump)")
        return n
    if mode == "kz_star" or not has(flat):
        return _detect_one(True, src, profiles, pairs, maps, s)
    a = _detect_one(False, src, profiles, pairs, maps, s)
    b = _detect_one(True, src, profiles, pairs, maps, s)
    name = f"{flat}+{star}"
    if a.detected and b.detected:
        tol = 0.5 * max(a.extent[1], b.extent[1])
        dy = b.centre[1] - a.centre[1]
        # stiffer tissue raises both alike; a hump on Hertzian tissue raises the flat
        # k_z as (1 + η/δ)^1.5 but k* only as (1 + η/δ)^0.5: compare log contrasts
        ratio = (math.log1p(max(b.contrast, 0.0)) / math.log1p(a.contrast)
                 if a.contrast > 0 else 0.0)
        if abs(dy) <= tol and ratio < s.hump.confirm_ratio:
            return replace(a, detected=False, centre=None, extent=None, map_name=name,
                           confidence=min(a.confidence, b.confidence),
                           reason=f"flat k_z rises {100 * a.contrast:.0f} % at y_t = "
                           f"{1e3 * a.centre[1]:.1f} mm but k*_z only {100 * b.contrast:.0f} % "
                           f"(log-contrast ratio {ratio:.2f} < {s.hump.confirm_ratio:g}): what a "
                           "surface hump on Hertzian tissue does (flat k ~ (1+η/δ)^1.5, "
                           "k* ~ (1+η/δ)^0.5), not stiffer tissue (both alike); no nodule")
        if abs(dy) <= tol:
            conf = math.sqrt(a.confidence * b.confidence)
            # two estimates of one position: weigh by inverse variance, the centroid's
            # uncertainty scaling as width / z
            wa, wb = a.z**2, b.z**2
            cen = tuple((wa * pa + wb * pb) / (wa + wb) for pa, pb in zip(a.centre, b.centre))
            return replace(a, centre=cen, confidence=conf, map_name=name,
                           reason=a.reason + f"; confirmed by k*_z ({100 * b.contrast:.0f} %, "
                           f"{b.z:.1f} σ, {1e3 * dy:+.1f} mm away); combined centre "
                           f"(x_t, y_t) = ({1e3 * cen[0]:.1f}, {1e3 * cen[1]:.1f}) mm")
    if a.detected:
        hump = surface_hump_at(maps, ename, a.centre[1], s)
        why = (f"k*_z peaks elsewhere ({1e3 * b.centre[1]:.1f} mm)" if b.detected
               else f"k*_z does not rise there ({b.z:.1f} σ)")
        return replace(a, detected=False, centre=None, extent=None, map_name=name,
                       confidence=min(a.confidence, b.confidence),
                       reason=f"flat k_z rises {100 * a.contrast:.0f} % ({a.z:.1f} σ) at "
                       f"y_t = {1e3 * a.centre[1]:.1f} mm but {why}: flat k_z alone cannot "
                       "tell a stiffer inclusion from a surface hump"
                       + (f" ({hump})" if hump else "") + "; no nodule from this probe")
    if b.detected:
        return replace(a, map_name=name, confidence=min(a.confidence, b.confidence),
                       reason=f"k*_z peaks ({b.z:.1f} σ) at y_t = {1e3 * b.centre[1]:.1f} mm "
                       f"but flat k_z does not ({a.z:.1f} σ): noise, no nodule")
    return replace(a, map_name=name, reason=a.reason)


def _ky_before(maps: Maps, ky_name: str, a: NoduleDetection, s: ImagingSettings):
    """The k_y peak before the k_z centre on the nodule's rows: (z, lead [m]); z = -inf
    when k_y has no peak there (still rising into the centre); None without a k_y map."""
    if ky_name not in maps.values or not np.isfinite(maps.values[ky_name]).any():
        return None
    Y = maps.values[ky_name]
    b, noise = map_level(Y, maps.values.get(sem_key(ky_name)))
    cells = region_cells(maps, a)
    rows = np.flatnonzero(cells.any(1))
    y = np.asarray(maps.y, float)
    win = (y >= a.centre[1] - s.detection.ky_lead_max) & (y < a.centre[1])
    best = None
    for r in rows:
        m = win & np.isfinite(Y[r])
        if not m.any():
            continue
        j = int(np.flatnonzero(m)[np.argmax(Y[r][m])])
        if j >= np.flatnonzero(m)[-1] - 1:
            continue  # k_y still rising into the centre: no peak before it
        cand = ((float(Y[r, j]) - b) / noise, a.centre[1] - float(y[j]))
        if best is None or cand[0] > best[0]:
            best = cand
    return best if best is not None else (-math.inf, math.nan)


def _kstar_verdict(a: NoduleDetection, src: Source, flat: str, star: str, maps: Maps,
                   s: ImagingSettings) -> tuple[str, str]:
    """The two-run k*_z hump test on detection ``a``'s region: ("stiff" | "hump" |
    "inconclusive", a description). Over a hump k*_z rises as (1+η/δ)^0.5, a contrast
    of at most (1+c)^(1/3) − 1 for a flat contrast c; its mean rise over the region
    must clear that bound by twice its standard error (or stay below it by as much)."""
    K, Ks = maps.values[flat], maps.values[star]
    cells = region_cells(maps, a) & np.isfinite(K) & np.isfinite(Ks)
    if not cells.any():
        return "inconclusive", "k*_z has no value over it"
    bf, _ = map_level(K, None)
    bs, ns = map_level(Ks, maps.values.get(sem_key(star)))
    cf = float(np.mean(K[cells])) / bf - 1.0
    cs = float(np.mean(Ks[cells])) / bs - 1.0
    hump_max = (1.0 + max(cf, 0.0)) ** (1.0 / 3.0) - 1.0
    sig = ns / abs(bs)
    what = (f"k*_z {'rises' if cs >= 0 else 'falls'} {100 * abs(cs):.0f} % ± "
            f"{100 * sig:.0f} % over it where flat k_z rises {100 * cf:.0f} % (a hump "
            f"gives at most {100 * hump_max:.0f} %, stiffer tissue about as much as k_z)")
    if cs - 2.0 * sig > hump_max:
        return "stiff", what + ": not a hump"
    if cs < -2.0 * sig:
        return "inconclusive", what + ": k*_z falls, which neither predicts"
    if cs + 2.0 * sig <= hump_max:
        return "hump", what + ": what a surface hump does"
    return "inconclusive", what + ": too noisy to rule out a surface hump"


def _paper_policy(src: Source, flat: str, star: str, has, profiles, pairs, maps: Maps,
                  s: ImagingSettings) -> NoduleDetection:
    """The paper's reading of its Fig. 9 (§III): k_z peaks almost on top of the nodule,
    k_y just before it.

    * the flat-surface ``k_z`` map must show a localised peak (:func:`detect_nodule`);
    * the ``k_y`` map must peak (``ky_sigma`` σ above its background) in the
      ``ky_lead_max`` before that centre, on the region's rows — a rise of k_z alone is
      not the paper's signature;
    * the rise must not be a surface hump: a hump of height η over indentation δ raises
      the flat k as (1+η/δ)^1.5, stiffer tissue about alike at every indentation. The
      two-run ``k*_z`` rises only as (1+η/δ)^0.5 over a hump (:func:`_kstar_verdict`);
      where it has no value over the region or is too noisy to decide (the sideways
      push of the tip over a hard nodule leaves few same-point pairs there), the
      continuum probe (``hump_test = depth``, the default) asks whether the rise holds
      at the deepest scenario's indentation as at the shallowest
      (:func:`.hump.depth_test`). Undecided declines the detection and says why.
    """
    a = _detect_one(False, src, profiles, pairs, maps, s)
    ky_name = src.key("ky")
    name = f"{flat}+{ky_name}"
    a = replace(a, map_name=name)
    if not a.detected:
        return a
    if a.extent[1] < s.detection.min_extent:
        return replace(a, detected=False, centre=None, extent=None,
                       confidence=0.5 * a.confidence,
                       reason=a.reason + f"; but the region is {1e3 * a.extent[1]:.1f} mm wide "
                       f"(< {1e3 * s.detection.min_extent:g} mm, narrower than the smoothing "
                       "makes any real feature): a spike, no nodule")
    # a surface hump or stiffer tissue? k*_z decides where it can; the continuum
    # probe's scenario depths where it cannot (hump.test = depth)
    verdict, text = _kstar_verdict(a, src, flat, star, maps, s) if has(star) else (
        "inconclusive", "there is no k*_z map")
    if verdict == "inconclusive" and src is not Source.R and s.hump.test == "depth":
        dt = depth_test(profiles, maps, src, a, s)
        verdict, text = dt.verdict, f"{text}; {dt.text}"
    if verdict != "stiff":
        hump = surface_hump_at(maps, src.key("e"), a.centre[1], s) if verdict == "hump" else None
        return replace(a, detected=False, centre=None, extent=None, confidence=0.5 * a.confidence,
                       reason=a.reason + f"; but {text}" + (f" ({hump})" if hump else "")
                       + ("; no nodule" if verdict == "hump" else
                          ": a surface hump cannot be ruled out; no nodule"))
    a = replace(a, reason=a.reason + f"; {text}")
    kyz = _ky_before(maps, ky_name, a, s)
    if kyz is None:
        return replace(a, detected=False, centre=None, extent=None,
                       reason=a.reason + "; no k_y map to confirm it (the paper's k_y peak "
                       "just before the nodule): no nodule")
    z_ky, lead = kyz
    if z_ky < s.detection.ky_sigma:
        return replace(a, detected=False, centre=None, extent=None, confidence=0.5 * a.confidence,
                       reason=a.reason + f"; but k_y shows no peak in the {1e3 * s.detection.ky_lead_max:.0f}"
                       " mm before it (" + (f"{z_ky:.1f} σ < {s.detection.ky_sigma:g} σ" if math.isfinite(z_ky)
                                            else "still rising into it")
                       + "): not the paper's signature of a nodule (k_y just before, k_z on "
                       "top); no nodule")
    a = replace(a, reason=a.reason + f"; the k_y peak before it stands {z_ky:.1f} σ above "
                "its background")
    return a


def bootstrap_centre(profiles: list[RunProfile], passes: np.ndarray, grid: np.ndarray,
                     s: ImagingSettings, src: Source, draws: int, seed: int = 0
                     ) -> tuple[tuple[float, float] | None, float | None, str]:
    """Standard deviation of the k_z-peak centre under a bootstrap over the repeats.

    Each draw picks as many repeat numbers as there are, with replacement, rebuilds the
    flat-surface k_z map of ``src`` from those repeats' runs (every scenario, every
    pass) and locates its peak with :func:`detect_nodule`.

    Returns
    -------
    (σ_x, σ_y) [m] over the draws that detected a peak (None with fewer than two),
    the fraction of draws that did, and a one-line description of the method.
    """
    probe = "rigid" if src is Source.R else "continuum"
    runs = [r for r in profiles if r.used and r.run.probe == probe]
    reps = sorted({r.run.repeat for r in runs})
    if draws <= 0 or len(reps) < 2:
        return None, None, "no bootstrap (fewer than two repeats)"
    rng = np.random.default_rng(seed)
    name = src.key("kz")
    chn = Source.T.key("kz") if src is Source.R else name
    cs = []
    for _ in range(draws):
        pick = rng.choice(reps, size=len(reps), replace=True)
        sel = [r for k in pick for r in runs if r.run.repeat == k]
        m = build_maps(sel, [], passes, grid, s, only={name})
        if name not in m.values:
            continue
        n = detect_nodule(m.values[name], m.x, m.y, None,
                          [(_rows(m, r), r.channels[chn]) for r in sel if chn in r.channels],
                          m.values.get(sem_key(name)), sigma=s.detection.sigma,
                          min_rel=s.detection.min_rel, ky_lead_max=s.detection.ky_lead_max,
                          map_name=name)
        if n.detected:
            cs.append(n.centre)
    rate = len(cs) / draws
    how = (f"bootstrap over the repeats ({draws} draws of {len(reps)} repeats, the flat k_z "
           f"peak found in {100 * rate:.0f} %)")
    if len(cs) < 2:
        return None, rate, how
    c = np.array(cs)
    return (float(c[:, 0].std(ddof=1)), float(c[:, 1].std(ddof=1))), rate, how
