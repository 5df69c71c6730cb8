"""The continuum probe's nodule detection on the contact-coefficient map (issue 17):
``detection.map = "matched"``.

:func:`.contact_coef.coef_map` gives the Hertz coefficient ``C`` over (x_t, y_t), with
its standard error from the repeats; :mod:`.matched_filter` tests its rise against disc
templates of the configured nut sizes, with the threshold set for a false-alarm budget
per phantom (:func:`resolve_threshold`). The result is a :class:`NoduleDetection` like
the other policies', so the study, the report and the metrics read it the same way.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .contact_coef import CoefMap, coef_map
from .localise import Deflection, deflection_centre
from .matched_filter import (
    Candidate,
    MatchedResult,
    matched_detect,
    noise_threshold,
    residual_map,
    threshold_from_nulls,
)
from .push_excess import PushExcess, push_excess
from .settings import ImagingSettings
from .types import Maps, NoduleDetection, RunProfile, Source

__all__ = ["CoefDetection", "detect_matched", "matched_sources", "resolve_threshold", "load_null_calibration",
           "SHIPPED_CALIBRATION"]

#: the null-phantom calibration shipped with the package (``palpate study --null-only``)
SHIPPED_CALIBRATION = Path(__file__).resolve().parents[1] / "configs" / "detection-null.toml"


@dataclass(frozen=True)
class CoefDetection:
    """What the matched detection computed for one source: the maps and the decision."""

    coef: CoefMap | None
    result: MatchedResult
    residual: np.ndarray | None
    background: np.ndarray | None
    deflection: Deflection | None = None
    #: (x_t, y_t) m where the nut was placed (None: nothing declared)
    centre: tuple[float, float] | None = None
    #: the excess-push channel (:mod:`.push_excess`; None: off or not measurable)
    push: PushExcess | None = None


#: the size label of the excess-push channel's candidate
PUSH = "push"


def with_push(res: MatchedResult, px: PushExcess, scale: float, radius: float) -> MatchedResult:
    """``res`` with the excess-push candidate (T = U / ``scale``) among its candidates:
    the phantom's statistic is the larger of the two channels' (docs/imaging.md 12a)."""
    cand = Candidate(px.centre, px.U / scale, radius, PUSH, (math.nan, math.nan), 1.0, True)
    cands = tuple(sorted((*res.candidates, cand), key=lambda k: -k.T))
    best = cand if res.best is None or cand.T > res.best.T else res.best
    return replace(res, detected=bool(best.T >= res.threshold), best=best, candidates=cands,
                   t_max=float(best.T))


def _push_detection(c: Candidate, res: MatchedResult, thr: float, how: str, px: PushExcess,
                    s: ImagingSettings, name: str) -> NoduleDetection:
    """The decision when the excess push is the phantom's best candidate."""
    conf = 1.0 / (1.0 + math.exp(min(700.0, -(c.T - thr))))
    text = (f"scenario {px.deep}'s tip is pushed sideways {1e3 * px.U:.1f} mm more than "
            f"{px.kappa:.1f} × scenario {px.shallow}'s near (x_t, y_t) = ({1e3 * c.centre[0]:.1f}, "
            f"{1e3 * c.centre[1]:.1f}) mm (a hump pushes both): T = {c.T:.1f} "
            f"(push / {1e3 * s.coef.push_scale:.2f} mm), threshold {thr:.2f} ({how})")
    common = dict(peak=c.centre, peak_value=math.nan, background=math.nan, noise=math.nan,
                  contrast=math.nan, z=c.T, map_name=name, ky_peak_y=None, ky_lead=None,
                  ky_precedes=None, centre_sigma=None,
                  centre_sigma_method="not estimated for the excess push")
    if not res.detected:
        return NoduleDetection(False, None, None, conf, reason=text + ": below it, no nodule",
                               **common)
    return NoduleDetection(True, c.centre, (2 * c.radius, 2 * c.radius), conf,
                           reason=text + ": a nodule", **common)


def load_null_calibration(path: str | Path) -> dict:
    """Read a null-phantom calibration (TOML: ``t_null`` = the best valid T of each
    null phantom, plus where it came from). Raises ValueError naming the file."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: null-phantom calibration file not found")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{p}: cannot parse the calibration: {err}") from None
    t = data.get("t_null")
    if not isinstance(t, list) or not t or not all(isinstance(v, (int, float)) for v in t):
        raise ValueError(f"{p}: [t_null] must be a non-empty list of numbers")
    return data


def resolve_threshold(s: ImagingSettings, mask: np.ndarray | None = None, x_rows=None, y=None,
                      radii=None, window: int | None = None) -> tuple[float, str]:
    """The decision threshold on T and a sentence on its source.

    In order: ``detection.threshold`` given explicitly; the null-phantom calibration
    ``detection.calibration`` (None: the shipped one) at ``detection.false_alarm_rate``; else the
    noise model's own Monte Carlo on this map's geometry.
    """
    a = s.detection.false_alarm_rate
    if s.detection.threshold is not None:
        return float(s.detection.threshold), "the setting detection.threshold"
    path = Path(s.detection.calibration) if s.detection.calibration else SHIPPED_CALIBRATION
    if path.is_file():
        cal = load_null_calibration(path)
        thr = threshold_from_nulls(cal["t_null"], a)
        what = cal.get("source", "")
        return thr, (f"null phantoms: the {100 * (1 - a):g} % quantile of the best T on "
                     f"{len(cal['t_null'])} null phantoms ({what}; {path.name})")
    if mask is None:
        return math.inf, "no calibration and no map"
    draws = 200
    thr = noise_threshold(mask, x_rows, y, radii, s.coef.noise_corr_length, a, draws=draws,
                          window=window, edge=s.coef.edge, min_coverage=s.coef.min_coverage)
    return thr, (f"noise model: the {100 * (1 - a):g} % quantile of the best T on {draws} "
                 "correlated-noise maps of this geometry (no null-phantom calibration found)")


def detect_matched(profiles: list[RunProfile], maps: Maps, s: ImagingSettings,
                   src: Source = Source.B) -> tuple[NoduleDetection, CoefDetection]:
    """The matched detection on the C map of ``src`` (B or T) and the record behind it."""
    name = src.key("C")
    passes = maps.x_bins if maps.x_bins is not None else maps.x
    cm = coef_map(profiles, passes, maps.y, src=src, x_step=s.coef.x_step,
                  min_spread=s.stiffness.min_delta_indentation, scenarios=s.coef.scenarios,
                  background=s.coef.background, max_dx=s.coef.max_dx, by_pass=s.coef.by_pass)
    radii = {k: 0.5 * v for k, v in s.coef.nut_templates.items()}
    if cm is None or not np.isfinite(cm.C).any() or not np.isfinite(cm.sigma).any():
        thr, how = resolve_threshold(s)
        res = MatchedResult(False, None, (), thr, how, s.detection.false_alarm_rate, -math.inf)
        why = ("no contact-coefficient map (needs two scenarios of different depths and two "
               "repeats at the same place)")
        return _none(name, why), CoefDetection(cm, res, None, None)
    win = max(3, int(round(s.coef.background / float(np.median(np.diff(cm.y))))))
    Z, b = residual_map(cm.C, cm.sigma, win)
    thr, how = resolve_threshold(s, np.isfinite(Z), cm.x, cm.y, radii, win)
    res = matched_detect(Z, cm.x, cm.y, radii, s.coef.noise_corr_length, thr, how, s.detection.false_alarm_rate,
                         edge=s.coef.edge, min_coverage=s.coef.min_coverage)
    px = None
    if s.coef.push_scale is not None:
        px = push_excess(profiles, maps.y, scenarios=s.coef.scenarios, edge=s.coef.edge)
        if px is not None:
            res = with_push(res, px, s.coef.push_scale, min(radii.values()))
    rec = CoefDetection(cm, res, Z, b, push=px)
    c = res.best
    if c is None:
        return _none(name, "no local maximum of the matched filter inside the scanned area"), rec
    if c.size == PUSH:
        return _push_detection(c, res, thr, how, px, s, name), rec
    conf = 1.0 / (1.0 + math.exp(min(700.0, -(c.T - thr))))
    ip = int(np.argmin(np.abs(cm.x - c.centre[0])))
    ig = int(np.argmin(np.abs(cm.y - c.centre[1])))
    bg = float(b[ip, ig])
    pv = float(cm.C[ip, ig]) if np.isfinite(cm.C[ip, ig]) else math.nan
    passed = sum(1 for k in res.candidates if not k.valid and k.T > c.T)
    tried = f" (after passing over {passed} higher maxim{'um' if passed == 1 else 'a'})" if passed else ""
    text = (f"the contact coefficient C rises over a {c.size} disc at (x_t, y_t) = "
            f"({1e3 * c.centre[0]:.1f}, {1e3 * c.centre[1]:.1f}) mm: matched filter T = {c.T:.1f}"
            f"{tried}, threshold {thr:.2f} ({how})")
    common = dict(peak=c.centre, peak_value=pv, background=bg, noise=float(cm.sigma[ip, ig]),
                  contrast=(pv / bg - 1.0) if bg > 0 else math.nan, z=c.T, map_name=name,
                  ky_peak_y=None, ky_lead=None, ky_precedes=None, centre_sigma=c.sigma,
                  centre_sigma_method="profile likelihood of the matched filter (T ≥ √(T² − 1))")
    if not res.detected:
        return NoduleDetection(False, None, None, conf, reason=text + ": below it, no nodule",
                               **common), rec
    centre, where = c.centre, ""
    if s.detection.localise != "filter":
        centre, where, dfl = _refine(profiles, maps.y, c, s.detection.localise)
        rec = replace(rec, deflection=dfl)
    rec = replace(rec, centre=centre)
    return NoduleDetection(True, centre, (2 * c.radius, 2 * c.radius), conf,
                           reason=text + ": a nodule" + where, **common), rec


def _refine(profiles, grid, c, how: str):
    """The nut centre refined by the deep scenario's sideways push (:mod:`.localise`),
    searched within the candidate's disc and kept only inside it: a push farther off is
    another feature's (a hump's slope pushes too), and the disc is where the C map says
    the nut is. ``push_x`` takes x_t from the push's sign change between passes (the C
    map's rows are a pass spacing apart; the push resolves x_t between them) and y_t from
    the filter (the C map resolves y_t along a pass to its grid step); ``deflection``
    takes both from the push; ``push`` takes x_t as ``push_x`` and y_t as the mean of
    the two y_t estimates (the filter's and the push's centroid, each where the push is
    kept): two estimates of one coordinate from different physics (the C rise, the
    sideways push), averaged. Returns (centre, sentence, Deflection or None)."""
    dfl = deflection_centre(profiles, grid, c.centre, window=c.radius)
    if how == "push":  # the one push, read both ways
        (xa, ya), why = _placed(c, dfl, "push_x")
        (_, yb), _ = _placed(c, dfl, "deflection")
        if (xa, ya) == c.centre and yb == c.centre[1]:
            return c.centre, why, dfl
        y = 0.5 * (ya + yb)
        return (xa, y), (f"; placed at ({1e3 * xa:.1f}, {1e3 * y:.1f}) mm: x_t by the sideways "
                         "push's sign change, y_t the mean of the filter's and the push's"
                         + (f" (peak {1e3 * dfl.peak:.1f} mm)" if dfl is not None else "")), dfl
    return (*_placed(c, dfl, how), dfl)


def _placed(c, dfl, how: str):
    """(centre, sentence) of :func:`_refine` for ``push_x`` or ``deflection`` from the push
    ``dfl`` (None: no push found)."""
    if dfl is None:
        return c.centre, ""
    x = dfl.x if dfl.x is not None else c.centre[0]
    y = c.centre[1] if how == "push_x" else dfl.y
    off = math.hypot(x - c.centre[0], y - c.centre[1])
    if off > c.radius:
        return c.centre, (f"; the tip's sideways push points {1e3 * off:.1f} mm away, outside "
                          "the disc: the filter's centre stands")
    if dfl.x is None:
        return c.centre, "; no sign change of the tip's sideways push between passes: the filter's centre"
    what = "x_t" if how == "push_x" else "(x_t, y_t)"
    return (x, y), (f"; placed at ({1e3 * x:.1f}, {1e3 * y:.1f}) mm, {what} by the sideways push of "
                    f"scenario {dfl.scenario}'s tip (peak {1e3 * dfl.peak:.1f} mm)")


def _none(name: str, reason: str) -> NoduleDetection:
    return NoduleDetection(False, None, None, 0.0, None, math.nan, math.nan, math.nan, math.nan,
                           math.nan, name, None, None, None, reason)


def matched_sources(profiles: list[RunProfile], maps: Maps, s: ImagingSettings,
                    by_src: dict) -> dict:
    """With ``detection.map = matched``: replace the continuum sources' (B, T) entries of
    ``by_src`` (source -> (NoduleDetection, source)) by the matched detection, in place,
    the rigid probe (R) keeps the paper's policy (:func:`.detect.detect_probe` reads
    ``matched`` as ``paper`` without the continuum runs). Returns {source: CoefDetection}; empty otherwise."""
    if s.detection.map != "matched":
        return {}
    out = {}
    for src in (Source.B, Source.T):
        if not any(r.used and src.key("fz") in r.channels for r in profiles):
            continue
        det, rec = detect_matched(profiles, maps, s, src)
        by_src[src] = (det, src)
        out[src] = rec
    return out
