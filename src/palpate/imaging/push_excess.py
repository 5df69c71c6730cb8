"""A second detection channel: the deep tip's sideways push that the shallow tip does not
share (issue 17, rule v4).

A hard nut under soft tissue pushes a pressing sphere off itself, and the harder the
press, the farther: on the twin the deepest scenario's tip (III) is pushed 3–5 mm
sideways past an M6 nut 1–2 mm from its pass line, while the shallower scenario's tip
(II) on the same line moves 0.1–0.2 mm. A surface hump pushes both, in the same
direction and in proportion to the normal force (its slope does the pushing): on the
development phantoms III moved about three times as far as II over a hump.

So along each pass line, with ``δ_S(y_t) = x_t(y_t) − median x_t`` the lateral
deflection of scenario S's tip (repeats averaged),

    u(y_t) = δ_deep(y_t) − κ δ_shallow(y_t)

is the push the shallow tip's does not explain. ``κ`` is fitted on the phantom itself
(least squares through the origin over the cells where the shallow tip was pushed
more than ``min_shallow``; a hump fixes it, and without a hump it does not matter).
The channel's statistic is the largest ``|u|`` after a short moving average, in
metres. It complements the C map (:mod:`.contact_coef`) exactly where that map fails:
a nut that pushes the deep tip into the next ``x_t`` bin leaves the C map without two
depths over itself (a hole), and leaves a large ``u``.

Scaled by ``coef.push_scale`` it becomes a candidate beside the matched filter's, so
one statistic per phantom is calibrated on null phantoms (docs/imaging.md step 12a).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .localise import deflection_centre, line_deflections
from .types import RunProfile

__all__ = ["PushExcess", "push_excess"]


@dataclass(frozen=True)
class PushExcess:
    """The excess-push channel of one phantom (lengths in m).

    U : the largest smoothed ``|u|`` over the lines (m)
    centre : (x_t, y_t) of that peak: x_t where the deep push changes sign between two
        lines (else the peak's line), y_t the deep push's centroid (else the peak's y_t)
    kappa : the fitted ratio of the deep to the shallow push
    deep, shallow : the two scenarios compared
    lines : (L,) m, the pass lines (mean x_t of their runs)
    u : (L, G) m, the smoothed excess push along each line (NaN where not measured)
    """

    U: float
    centre: tuple[float, float]
    kappa: float
    deep: str
    shallow: str
    lines: np.ndarray
    u: np.ndarray


def _smooth(v: np.ndarray, w: int) -> np.ndarray:
    """Moving average over ``w`` cells; NaN where any cell of the window is NaN."""
    if w <= 1:
        return v
    ok = np.isfinite(v)
    k = np.ones(w)
    s = np.convolve(np.where(ok, v, 0.0), k, mode="same")
    n = np.convolve(ok.astype(float), k, mode="same")
    return np.where(n >= w - 0.5, s / w, np.nan)


def push_excess(profiles: list[RunProfile], grid: np.ndarray, *,
                scenarios: tuple[str, ...] | None = ("II", "III"), smooth: float = 1.25e-3,
                min_shallow: float = 3e-4, kappa_range: tuple[float, float] = (1.0, 6.0),
                edge: float = 3e-3) -> PushExcess | None:
    """The excess push of the deepest scenario over the next shallower one (module
    docstring).

    Parameters
    ----------
    profiles : the runs on the common y_t grid (channels ``x`` = x_t [m], ``d`` [m])
    grid : (G,) m, that grid
    scenarios : the continuum scenarios to choose the two from (None: all); the deepest
        and the next shallower by median indentation
    smooth : [m] moving-average length along y_t
    min_shallow : [m] cells where the shallow tip moved less than this do not enter κ
    kappa_range : the fitted κ is clipped to this range (its lower end without a hump)
    edge : [m] cells this close to the ends of a line's measured y_t are left out

    Returns None without two scenarios of different depth on at least one common line.
    """
    grid = np.asarray(grid, float)
    cont = [r for r in profiles if r.used and r.run.probe == "continuum"
            and "x" in r.channels and "d" in r.channels
            and (scenarios is None or r.run.scenario in scenarios)]
    depth: dict[str, list[float]] = {}
    for r in cont:
        d = np.asarray(r.channels["d"], float)
        if np.isfinite(d).any():
            depth.setdefault(r.run.scenario, []).append(float(np.nanmedian(d)))
    if len(depth) < 2:
        return None
    order = sorted(depth, key=lambda k: float(np.median(depth[k])))
    deep, shallow = order[-1], order[-2]
    D = line_deflections([r for r in cont if r.run.scenario == deep])
    S = line_deflections([r for r in cont if r.run.scenario == shallow])
    common = sorted(set(D) & set(S), key=lambda p: D[p][0])
    if not common or len(grid) != len(D[common[0]][1]):
        return None
    dd = np.stack([D[p][1] for p in common])
    ds = np.stack([S[p][1] for p in common])
    m = np.isfinite(dd) & np.isfinite(ds) & (np.abs(ds) > min_shallow)
    kappa = kappa_range[0]
    if m.sum() >= 10:
        kappa = float(np.clip((ds[m] * dd[m]).sum() / (ds[m] ** 2).sum(), *kappa_range))
    dy = float(np.median(np.diff(grid))) if len(grid) > 1 else 1.0
    w = max(1, int(round(smooth / dy)))
    ne = int(round(edge / dy))
    u = np.full(dd.shape, np.nan)
    for i in range(len(common)):
        ui = _smooth(dd[i] - kappa * ds[i], w)
        fin = np.flatnonzero(np.isfinite(ui))
        if fin.size > 2 * ne:
            keep = np.zeros(len(ui), bool)
            keep[fin[0] + ne: fin[-1] - ne + 1] = True
            u[i] = np.where(keep, ui, np.nan)
    if not np.isfinite(u).any():
        return None
    i, j = np.unravel_index(int(np.nanargmax(np.abs(u))), u.shape)
    lines = np.array([D[p][0] for p in common])
    x, y = float(lines[i]), float(grid[j])
    dfl = deflection_centre(profiles, grid, (x, y), window=5e-3)
    if dfl is not None:
        y = dfl.y
        if dfl.x is not None:
            x = dfl.x
    U = float(abs(u[i, j]))
    return PushExcess(U if math.isfinite(U) else 0.0, (x, y), kappa, deep, shallow, lines, u)
