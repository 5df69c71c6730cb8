"""Telling a stiffer inclusion from a surface hump, the two things that raise the
flat-surface ``k_z = −F_tz/d`` (docs/model.md §9) of a region.

A hump of height η raises the surface, so a probe pressed to the indentation δ below
the real surface is only ``d = δ − η`` below the nominal plane. On Hertzian tissue
(``F ∝ δ^{3/2}``) the flat k then rises by the factor ``(1 + η/d)^{3/2}``: much more for
a shallow indentation than for a deep one. A stiffer inclusion raises the tissue's
own stiffness, and with it k at every indentation about alike (more, if anything, at
depth, where more of the inclusion is felt). So the rise seen by the continuum
scenarios at different actuation pressures (different indentations) tells them apart:

* ``r = log(1 + c_deep) / log(1 + c_shallow)`` of the region's flat-k rises ``c`` seen
  by the deepest scenario and the (precision-weighted) shallower ones; stiffer tissue
  gives ``r ≈ 1``. Ideal Hertz contact on a hump gives
  ``r = log(1 + η/d_deep) / log(1 + η/d_shallow)``, between ``d_shallow/d_deep`` and 1;
  where the sphere's contact (radius √(r_s d), 2–3 mm) spans the hump, the deep probe
  averages it out and r falls towards 0. On the twin (``docs/imaging.md``) humps give
  r = 0.16–0.39 and nodules 0.56–1.33; ``depth_ratio_min`` = 0.5 is the midpoint
  between a rise that vanishes at depth and one that holds.

This needs only each scenario's own flat map over the region, not the same-point
pairs of the two-run ``k*`` (which the sideways push of the tip over a hard nodule
leaves sparse exactly there). :func:`surface_hump_at` reads the surface map ``e``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .settings import ImagingSettings
from .stats import nanmean
from .types import Maps, NoduleDetection, RunProfile, Source, sem_key

__all__ = ["DepthTest", "depth_test", "region_cells", "map_level", "surface_hump_at"]

#: a scenario counts as shallower than the deepest when it indents at most this
#: fraction as deep (the hump's rise must have room to fade)
SHALLOWER = 0.8


def region_cells(maps: Maps, n: NoduleDetection) -> np.ndarray:
    """(P, G) bool: the cells of a detection's extent (rows within its x extent, or the
    row nearest its centre; y within half its y extent)."""
    x, y = np.asarray(maps.x, float), np.asarray(maps.y, float)
    xc, yc = n.centre
    ex, ey = n.extent
    rows = np.abs(x - xc) <= (0.5 * ex if ex else 0.0)
    if not rows.any():
        rows = np.arange(len(x)) == int(np.nanargmin(np.abs(x - xc)))
    return rows[:, None] & (np.abs(y - yc) <= 0.5 * ey)[None, :]


def map_level(V: np.ndarray, se: np.ndarray | None) -> tuple[float, float]:
    """(background, noise) of a map: the median, and the larger of 1.4826 MAD and the
    median standard error of its values."""
    fin = np.isfinite(V)
    b = float(np.median(V[fin]))
    noise = 1.4826 * float(np.median(np.abs(V[fin] - b)))
    if se is not None and np.isfinite(se).any():
        noise = max(noise, float(np.nanmedian(se)))
    return b, max(noise, 1e-12 * max(abs(b), 1.0))


@dataclass(frozen=True)
class DepthTest:
    """The flat-k rise of a region seen at the scenarios' different indentations.

    Attributes
    ----------
    verdict : "stiff" (the rise holds at depth: a stiffer inclusion), "hump" (it fades
        with indentation as a surface hump's does) or "inconclusive" (fewer than two
        scenarios over the region, or the deep rise within its noise)
    ratio : log(1 + c_deep) / log(1 + c_shallow) (inf when only the deep one rises)
    rises : {scenario: (indentation d [m], rise c, z of the rise in its map's noise)}
    text : one line for the detection's reason
    """

    verdict: str
    ratio: float
    rises: dict[str, tuple[float, float, float]]
    text: str


def _nearest_pass(cont: list[RunProfile], y: np.ndarray, win: np.ndarray, xc: float) -> int | None:
    """The pass whose runs' tips went nearest ``xc`` (mean x_t over the window)."""
    best, dist = None, math.inf
    for pi in sorted({r.pass_index for r in cont}):
        xs = [r.channels["x"][win] for r in cont if r.pass_index == pi and "x" in r.channels]
        xs = np.concatenate(xs) if xs else np.zeros(0)
        xs = xs[np.isfinite(xs)]
        if xs.size and abs(float(xs.mean()) - xc) < dist:
            best, dist = pi, abs(float(xs.mean()) - xc)
    return best


def depth_test(profiles: list[RunProfile], maps: Maps, src: Source, det: NoduleDetection,
               s: ImagingSettings) -> DepthTest:
    """Does the flat-k rise of ``det``'s region hold at the deeper indentation?

    Along the pass whose tips went nearest the detection's centre, each continuum
    scenario's flat ``k_z`` profile (of ``src``, B or T; its repeats averaged) gives
    its rise ``c = mean over the region's y_t window / median of the profile − 1``,
    and its indentation the median ``d`` of its runs there. Compared along the pass
    rather than cell by cell, a tip pushed sideways still counts for the line it
    probed. The shallowest and the deepest scenario are compared (module docstring);
    the deep rise must stand 2 σ above its profile's robust noise for a verdict.
    """
    chn = src.key("kz")
    cont = [r for r in profiles if r.used and r.run.probe == "continuum" and chn in r.channels]
    y = np.asarray(maps.y, float)
    xc, yc = det.centre
    half = max(0.5 * det.extent[1], 2e-3)
    win = np.abs(y - yc) <= half
    rises: dict[str, tuple[float, float, float]] = {}
    prec: dict[str, float] = {}  # 1 / variance of log(1 + c): (mean / noise)^2
    pi = _nearest_pass(cont, y, win, xc) if win.any() else None
    for sc in dict.fromkeys(r.run.scenario for r in cont if r.pass_index == pi):
        runs = [r for r in cont if r.pass_index == pi and r.run.scenario == sc]
        with np.errstate(invalid="ignore"):
            k = nanmean(np.stack([r.channels[chn] for r in runs]), axis=0)
        fin = np.isfinite(k)
        if fin.sum() < 5 or not np.isfinite(k[win]).any():
            continue
        b, noise = map_level(k, None)
        if not b > 0:
            continue
        mean = float(np.nanmean(k[win]))
        d = float(np.nanmedian(np.concatenate([r.channels["d"] for r in runs])))
        rises[sc] = (d, mean / b - 1.0, (mean - b) / noise)
        prec[sc] = (mean / noise) ** 2
    dp = max(rises, key=lambda k: rises[k][0]) if rises else None
    shallow = [k for k in rises if rises[k][0] <= SHALLOWER * rises[dp][0]] if dp else []
    if not shallow:
        return DepthTest("inconclusive", math.nan, rises,
                         "no two scenarios over it whose indentations differ enough "
                         f"({len(rises)} scenario(s) there)")
    d_d, c_d, z_d = rises[dp]
    # the shallower scenarios' log rises, weighted by their precision (the noisy,
    # barely touching scenario counts little)
    w = {k: prec[k] for k in shallow}
    tot = sum(w.values())
    L_s = sum(w[k] * math.log1p(max(rises[k][1], -0.99)) for k in shallow) / tot
    d_s = sum(w[k] * rises[k][0] for k in shallow) / tot
    c_s = math.expm1(L_s)
    if L_s <= 0.0:
        ratio = math.inf if c_d > 0.0 else math.nan
    else:
        ratio = math.log1p(max(c_d, -0.99)) / L_s
    names = "+".join(shallow)
    what = (f"along the pass there, scenario {dp} (d = {1e3 * d_d:.2f} mm) sees a "
            f"{100 * c_d:+.0f} % rise where {names} (d = {1e3 * d_s:.2f} mm) see "
            f"{100 * c_s:+.0f} % (log ratio {ratio:.2f}, {s.hump.depth_ratio_min:g} needed: stiffer "
            "tissue gives about 1, a surface hump less, its rise fading with depth)")
    if z_d < 2.0:
        return DepthTest("inconclusive", ratio, rises,
                         what + f": the deep rise is within its noise ({z_d:.1f} σ)")
    if ratio >= s.hump.depth_ratio_min:
        return DepthTest("stiff", ratio, rises, what + ": the rise holds at depth, not a hump")
    return DepthTest("hump", ratio, rises, what + ": it fades with depth, as a surface hump's does")


def surface_hump_at(maps: Maps, ename: str, y0: float, s: ImagingSettings) -> str | None:
    """Does the surface map show a hump (a dip of the depth e) near ``y0``? Returns a
    description, or None."""
    if ename not in maps.values or not np.isfinite(maps.values[ename]).any():
        return None
    E = maps.values[ename]
    se = maps.values.get(sem_key(ename))
    noise = float(np.nanmedian(se)) if se is not None and np.isfinite(se).any() else 0.0
    base = float(np.nanmedian(E))
    prof = nanmean(E, axis=0)  # over passes: humps are broad compared with the pass spacing
    if not np.isfinite(prof).any():
        return None
    j = int(np.nanargmin(prof))
    height = base - float(prof[j])
    if height < max(s.hump.min_height, 3.0 * noise):
        return None
    inside = prof <= base - 0.5 * height
    # contiguous half-height region around the dip
    lo = j
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    hi = j
    while hi < len(prof) - 1 and inside[hi + 1]:
        hi += 1
    half_width = 0.5 * (maps.y[hi] - maps.y[lo]) + s.grid.step
    if abs(maps.y[j] - y0) > max(2e-3, half_width):
        return None
    return (f"the surface map shows a {1e3 * height:.2f} mm hump at y_t = {1e3 * maps.y[j]:.1f} mm")
