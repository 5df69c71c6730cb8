"""A nut phantom's null twin (issue 17): the same draw and the same sensor-noise seed with
the nut switched off, so nut minus twin is the nut's own signal.

:func:`paired_signal` compares the two phantoms' contact-coefficient maps over the true
nut's disc (its width across the corners): the paired rise of ``C`` in % of the twin's,
and in units of its noise (the two maps' standard errors from the repeats, combined,
and the cells' correlation along y_t, as the matched filter counts them). A nut is
**detectable** when that paired rise reaches 5 σ and the deepest scenario's tip went
over the nut (inside its inscribed circle, the width across the flats) at least once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..imaging.matched_filter import _V
from ..imaging.types import Source
from .config import NUTS

__all__ = ["PairedSignal", "paired_signal", "tip_over_nut", "DETECTABLE_SIGMA"]

#: paired rise needed for "detectable" [σ]
DETECTABLE_SIGMA = 5.0


@dataclass(frozen=True)
class PairedSignal:
    """Nut minus twin over the true nut's disc.

    rise_pct : mean C over the disc, nut over twin, − 1, in %
    z : that rise in units of its noise
    tip_over : the deepest fitted scenario's tip went inside the nut's inscribed circle
    detectable : z ≥ 5 and tip_over
    """

    rise_pct: float
    z: float
    tip_over: bool
    detectable: bool


def tip_over_nut(core, centre: tuple[float, float], size: str) -> bool:
    """Did the deepest continuum scenario's tip pass inside the nut's inscribed circle?"""
    r_in = 0.5 * NUTS[size].across_flats
    cont = [r for r in core.runs if r.used and r.run.probe == "continuum" and "x" in r.channels]
    if not cont:
        return False
    depth: dict[str, list[float]] = {}
    for r in cont:
        depth.setdefault(r.run.scenario, []).append(float(np.nanmedian(r.channels["d"])))
    deep = max(depth, key=lambda k: float(np.median(depth[k])))
    y = np.asarray(core.grid, float)
    for r in cont:
        if r.run.scenario != deep:
            continue
        x = np.asarray(r.channels["x"], float)
        with np.errstate(invalid="ignore"):
            if np.any(np.hypot(x - centre[0], y - centre[1]) <= r_in):
                return True
    return False


def _cells(cm, centre, radius):
    """(P, G) bool: cells of ``cm`` within ``radius`` of ``centre`` (by the bin centres)."""
    xx, yy = np.meshgrid(cm.x, cm.y, indexing="ij")
    return np.hypot(xx - centre[0], yy - centre[1]) <= radius


def paired_signal(core_nut, core_twin, centre: tuple[float, float], size: str,
                  corr_length: float) -> PairedSignal:
    """The paired C rise of a nut phantom over its null twin (module docstring)."""
    a = core_nut.coef.get(Source.B)
    b = core_twin.coef.get(Source.B)
    tip = tip_over_nut(core_nut, centre, size)
    if a is None or b is None or a.coef is None or b.coef is None:
        return PairedSignal(math.nan, math.nan, tip, False)
    A, B = a.coef, b.coef
    radius = 0.5 * NUTS[size].across_corners
    # the two maps on one grid: cells matched by their (x bin, y) coordinates
    def index(cm):
        return {(round(float(x) * 1e5), round(float(y) * 1e5)): (i, j)
                for i, x in enumerate(cm.x) for j, y in enumerate(cm.y)}
    ib = index(B)
    ma = _cells(A, centre, radius)
    vals_a, vals_b, var = [], [], 0.0
    rows: dict[int, int] = {}
    for i, j in zip(*np.nonzero(ma)):
        k = (round(float(A.x[i]) * 1e5), round(float(A.y[j]) * 1e5))
        if k not in ib:
            continue
        bi, bj = ib[k]
        ca, cb = A.C[i, j], B.C[bi, bj]
        sa, sb = A.sigma[i, j], B.sigma[bi, bj]
        if not all(np.isfinite(v) for v in (ca, cb, sa, sb)):
            continue
        vals_a.append(ca)
        vals_b.append(cb)
        var += sa * sa + sb * sb
        rows[i] = rows.get(i, 0) + 1
    n = len(vals_a)
    if n == 0:
        return PairedSignal(math.nan, math.nan, tip, False)
    dy = float(np.median(np.diff(A.y)))
    # variance of the sum: each row's cells correlated along y (V(n) per unit variance)
    Vn = _V(max(rows.values()), dy, corr_length)
    corr = sum(Vn[m] for m in rows.values()) / n  # inflation of the sum's variance
    diff = float(np.sum(np.subtract(vals_a, vals_b)))
    z = diff / math.sqrt(var * corr) if var > 0 else math.nan
    rise = 100.0 * (float(np.mean(vals_a)) / float(np.mean(vals_b)) - 1.0)
    return PairedSignal(rise, z, tip, bool(tip and z >= DETECTABLE_SIGMA))
