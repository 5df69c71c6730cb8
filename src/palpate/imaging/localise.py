"""Where is the nut? Its centre from the sideways push it gives the deep scenario's tip.

A hard inclusion under soft tissue pushes a pressing sphere off itself: on the twin the
deepest continuum scenario's tip is pushed 1–6 mm sideways as it slides past a nut
(docs/imaging.md), away from the nut's centre line, and hardly at all on that line or
far from it, while its repeats agree within ~0.2 mm. So along each pass the tip's
lateral deflection ``δ(y_t) = x_t(y_t) − median x_t`` of the run (repeats averaged)

* peaks in magnitude where the nut is widest: the nut's ``y_t`` is the centroid of
  ``Σ_passes |δ|`` over its half-maximum region;
* changes sign across the nut: negative on the passes to its left (pushed to −x),
  positive to its right. The nut's ``x_t`` is where the mean deflection over that
  region crosses zero from − to +, interpolated linearly between the two passes.

The contact-coefficient map (:mod:`.contact_coef`) decides *whether* there is a nut
(a hump deflects the tip too, so the deflection does not decide); this places it. It
needs the push to change sign between two passes; otherwise (the nut beyond the
outermost pass) the matched filter's own centre stands for x_t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .types import RunProfile

__all__ = ["Deflection", "deflection_centre", "line_deflections"]


@dataclass(frozen=True)
class Deflection:
    """The deflection localisation (lengths in m).

    x : nut x_t from the sign change (None: no sign change between two passes)
    y : nut y_t (the |δ| centroid)
    peak : m, the largest summed |δ| over the passes
    pushes : ((pass x_t, mean δ over the nut's y_t region), ...) in x order
    scenario : the scenario whose deflection was used
    """

    x: float | None
    y: float
    peak: float
    pushes: tuple[tuple[float, float], ...]
    scenario: str


def deflection_centre(profiles: list[RunProfile], grid: np.ndarray, near: tuple[float, float], *,
                      window: float = 0.015, min_peak: float = 5e-4) -> Deflection | None:
    """The nut centre from the deepest scenario's lateral deflection (module docstring).

    Parameters
    ----------
    profiles : the runs on the common y_t grid (channels ``x`` [m] and ``d`` [m])
    grid : (G,) m, that grid
    near : (x_t, y_t) m, the candidate to look around (only ``|y_t − y| ≤ window``)
    window : [m] half-width of the y_t window searched
    min_peak : [m] smallest summed deflection taken as a push (else None)
    """
    cont = [r for r in profiles if r.used and r.run.probe == "continuum"
            and "x" in r.channels and "d" in r.channels]
    if not cont:
        return None
    depth = {}
    for r in cont:
        depth.setdefault(r.run.scenario, []).append(np.nanmedian(r.channels["d"]))
    deep = max(depth, key=lambda k: float(np.nanmedian(depth[k])))
    runs = [r for r in cont if r.run.scenario == deep]
    G = len(runs[0].channels["x"])
    lines = line_deflections(runs)
    if not lines:
        return None
    return _locate({p: v[1] for p, v in lines.items()}, {p: v[0] for p, v in lines.items()}, G,
                   near, window, min_peak, deep, np.asarray(grid, float))


def line_deflections(runs: list[RunProfile]) -> dict[int, tuple[float, np.ndarray]]:
    """{pass index: (line x_t [m], repeat-mean lateral deflection δ (G,) [m])} of ``runs``
    (one scenario): each run's ``x_t − median x_t``, averaged over the pass's runs; the
    line is the mean of their medians. Runs without a finite x_t are left out."""
    import warnings

    by: dict[int, list[np.ndarray]] = {}
    at: dict[int, list[float]] = {}
    for r in runs:
        x = np.asarray(r.channels["x"], float)
        if not np.isfinite(x).any():
            continue
        med = float(np.nanmedian(x))
        by.setdefault(r.pass_index, []).append(x - med)
        at.setdefault(r.pass_index, []).append(med)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns stay NaN
        return {p: (float(np.mean(at[p])), np.nanmean(np.stack(v), 0)) for p, v in by.items()}


def _locate(D, lx, G, near, window, min_peak, deep, y) -> Deflection | None:
    if len(y) != G:
        return None
    win = np.abs(y - near[1]) <= window
    A = np.zeros(G)
    for v in D.values():
        A += np.where(np.isfinite(v), np.abs(v), 0.0)
    A = np.where(win, A, 0.0)
    j = int(np.argmax(A))
    peak = float(A[j])
    if not peak >= min_peak:
        return None
    half = A >= 0.5 * peak
    lo = j
    while lo > 0 and half[lo - 1]:
        lo -= 1
    hi = j
    while hi < G - 1 and half[hi + 1]:
        hi += 1
    sel = slice(lo, hi + 1)
    yc = float((A[sel] * y[sel]).sum() / A[sel].sum())
    pushes = sorted((lx[p], float(np.nanmean(D[p][sel]))) for p in D if np.isfinite(D[p][sel]).any())
    xc = None
    best = math.inf
    for (x0, d0), (x1, d1) in zip(pushes, pushes[1:]):
        if d0 < 0.0 <= d1 and d1 > d0:
            xz = x0 + (x1 - x0) * (-d0) / (d1 - d0)
            if abs(xz - near[0]) < best:
                xc, best = xz, abs(xz - near[0])
    return Deflection(xc, yc, peak, tuple(pushes), deep)
