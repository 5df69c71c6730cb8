"""The paper's Fig. 9 numbers from imaging maps: how much ``k_z`` and ``k_y`` rise over
the nodule against the soft tissue, how far the ``k_y`` peak leads the ``k_z`` peak, and
the rigid/continuum stiffness ratio (paper §III, Fig. 8-e/f and Fig. 9).

The paper reads its Fig. 9 as "the maximum value ... (≈ X % increase ... w.r.t. the
softer regions)": a peak near the nodule against the level of the soft tissue. Here,
along the map row nearest the nodule's x_t (the pass over it):

* soft level = median of the row outside ``[y_n − SOFT_BEFORE, y_n + SOFT_AFTER]``
  (away from the nodule and from what it pushes ahead of it);
* ``k_z`` peak = maximum within ``y_n ± KZ_HALF_WINDOW`` ("almost on top");
* ``k_y`` peak = maximum within ``[y_n − KY_BEFORE, y_n + KZ_HALF_WINDOW]`` ("just
  before the stiff region", its minimum "almost on top");
* rise = 100 (peak − soft) / soft [%];
* ``ky_lead_mm`` = y of the ``k_z`` peak minus y of the ``k_y`` peak (> 0: k_y leads);
* ``kstar_ratio_rigid_continuum`` = soft level of the rigid probe's ``k*_z`` map over
  that of the continuum probe's (paper: "≈ 10 times").

``y_n`` is the true nodule centre when the runs carry it, else the detected centre.
The maps are the flat-surface ``k = −F/d`` maps of Fig. 9 (``kz_B``, ``ky_B`` for the
continuum probe, ``kz_R``, ``ky_R`` for the rigid one), or their truth maps with
``truth=True`` (what ideal sensors would give: the twin's own figure).

These functions are pure: maps in, numbers out (NaN where a map or a window is empty).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .types import Maps, Source

__all__ = ["PaperComparison", "rise_pct", "peak_in_window",
           "soft_level", "nodule_row", "PAPER_FIG9"]

#: half width of the "on top" window for the k_z peak [m] (the nut's circumradius, 7.2 mm)
KZ_HALF_WINDOW = 7.2e-3
#: how far before the nodule centre the k_y peak is looked for [m]
KY_BEFORE = 16e-3
#: the soft region excludes [y_n - SOFT_BEFORE, y_n + SOFT_AFTER] [m]
SOFT_BEFORE = 20e-3
SOFT_AFTER = 12e-3

#: the paper's own figures (§III, Fig. 8-e/f, Fig. 9), for the same quantities
PAPER_FIG9 = {"rigid_kz_rise_pct": 100.0, "rigid_ky_rise_pct": 100.0,
              "continuum_kz_rise_pct": 17.0, "continuum_ky_rise_pct": 50.0,
              "kstar_ratio_rigid_continuum": 10.0}


@dataclass(frozen=True)
class PaperComparison:
    """The Fig. 9 figures of one imaging (percent, mm, ratio; NaN = not measurable).

    Attributes
    ----------
    rigid_kz_rise_pct, rigid_ky_rise_pct : rise of the rigid probe's k_z, k_y [%]
    continuum_kz_rise_pct, continuum_ky_rise_pct : the same for the continuum probe [%]
    ky_lead_mm : continuum k_z peak y minus k_y peak y [mm] (> 0: k_y peaks first);
        the rigid probe's when the continuum probe has no maps
    kstar_ratio_rigid_continuum : soft-tissue k*_z, rigid over continuum
    """

    rigid_kz_rise_pct: float
    rigid_ky_rise_pct: float
    continuum_kz_rise_pct: float
    continuum_ky_rise_pct: float
    ky_lead_mm: float
    kstar_ratio_rigid_continuum: float

    def to_dict(self) -> dict[str, float | None]:
        """JSON-ready (NaN becomes None)."""
        return {k: (float(v) if math.isfinite(v) else None) for k, v in asdict(self).items()}


def nodule_row(x: np.ndarray, values: np.ndarray, x_n: float) -> int | None:
    """Index of the map row nearest ``x_n`` that has data (None if none has)."""
    x = np.asarray(x, float)
    V = np.asarray(values, float)
    rows = [i for i in range(V.shape[0]) if np.isfinite(V[i]).any() and math.isfinite(x[i])]
    if not rows:
        return None
    return min(rows, key=lambda i: abs(x[i] - x_n))


def soft_level(y: np.ndarray, row: np.ndarray, y_n: float,
               before: float = SOFT_BEFORE, after: float = SOFT_AFTER) -> float:
    """Median of ``row`` outside ``[y_n − before, y_n + after]`` (NaN if empty)."""
    y = np.asarray(y, float)
    r = np.asarray(row, float)
    m = np.isfinite(r) & ((y < y_n - before) | (y > y_n + after))
    return float(np.median(r[m])) if m.any() else math.nan


def peak_in_window(y: np.ndarray, row: np.ndarray, lo: float, hi: float
                   ) -> tuple[float, float]:
    """(value, y) of the maximum of ``row`` for ``lo <= y <= hi`` (NaN, NaN if empty)."""
    y = np.asarray(y, float)
    r = np.asarray(row, float)
    m = np.isfinite(r) & (y >= lo) & (y <= hi)
    if not m.any():
        return math.nan, math.nan
    j = int(np.flatnonzero(m)[np.argmax(r[m])])
    return float(r[j]), float(y[j])


def rise_pct(peak: float, soft: float) -> float:
    """100 (peak − soft) / soft [%] (NaN unless soft > 0)."""
    if not (math.isfinite(peak) and math.isfinite(soft)) or soft <= 0:
        return math.nan
    return 100.0 * (peak - soft) / soft


def _rise(maps: Maps, name: str, centre: tuple[float, float], lo: float, hi: float
          ) -> tuple[float, float]:
    """(rise %, y of the peak) of map ``name`` on the row over the nodule."""
    if name not in maps.values:
        return math.nan, math.nan
    V = maps.values[name]
    i = nodule_row(maps.x, V, centre[0])
    if i is None:
        return math.nan, math.nan
    soft = soft_level(maps.y, V[i], centre[1])
    peak, y_pk = peak_in_window(maps.y, V[i], centre[1] + lo, centre[1] + hi)
    return rise_pct(peak, soft), y_pk


def _soft_of(maps: Maps, name: str, centre: tuple[float, float]) -> float:
    if name not in maps.values:
        return math.nan
    V = maps.values[name]
    i = nodule_row(maps.x, V, centre[0])
    return math.nan if i is None else soft_level(maps.y, V[i], centre[1])


def comparison_from_maps(maps: Maps, centre: tuple[float, float], *, truth: bool = False
                         ) -> PaperComparison:
    """:class:`PaperComparison` of ``maps`` around the nodule at ``centre`` (x_t, y_t) [m].

    ``truth``: use the truth maps (``kz_true``, ``kz_R_true``, ...) instead of the
    estimates.
    """
    def name(src: Source, q: str) -> str:
        return Source.TRUE.key(src.key(q)) if truth and src is Source.R else (
            Source.TRUE.key(q) if truth else src.key(q))

    B, R = Source.B, Source.R
    rz, _ = _rise(maps, name(R, "kz"), centre, -KZ_HALF_WINDOW, KZ_HALF_WINDOW)
    ry, _ = _rise(maps, name(R, "ky"), centre, -KY_BEFORE, KZ_HALF_WINDOW)
    cz, cz_y = _rise(maps, name(B, "kz"), centre, -KZ_HALF_WINDOW, KZ_HALF_WINDOW)
    cy, cy_y = _rise(maps, name(B, "ky"), centre, -KY_BEFORE, KZ_HALF_WINDOW)
    lead = 1e3 * (cz_y - cy_y)
    if not math.isfinite(lead):  # no continuum maps: the rigid probe's lead
        _, rz_y = _rise(maps, name(R, "kz"), centre, -KZ_HALF_WINDOW, KZ_HALF_WINDOW)
        _, ry_y = _rise(maps, name(R, "ky"), centre, -KY_BEFORE, KZ_HALF_WINDOW)
        lead = 1e3 * (rz_y - ry_y)
    ks_r = _soft_of(maps, name(R, "kz_star"), centre)
    ks_c = _soft_of(maps, name(B, "kz_star"), centre)
    ratio = ks_r / ks_c if math.isfinite(ks_r) and math.isfinite(ks_c) and ks_c > 0 else math.nan
    return PaperComparison(rz, ry, cz, cy, lead, ratio)
