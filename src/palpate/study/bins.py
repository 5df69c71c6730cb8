"""The study's sensitivity by the bins of issue 17 and the null twins' figures (pure).

Bins of the nodule phantoms: depth is in :mod:`.summary`; here the offset of the nut's
centre from the nearest pass line (0–1, 1–2 mm) and whether a surface hump lies within
7 mm of it (yes/no). The second look's cost: how many phantoms got one and the extra
probing time. With null twins (``--null-twins``): the paired signal (nut minus twin),
the twins' false alarms, and the sensitivity among the nuts flagged *detectable*
(paired rise ≥ 5 σ and the tip over the nut).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["OFFSET_BINS_MM", "issue17_bins", "twin_summary"]

#: offset of the nut's centre from the nearest pass line [mm]
OFFSET_BINS_MM = ((0.0, 1.0), (1.0, 2.0))


def _fin(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def _slim(blk: dict[str, Any]) -> dict[str, Any]:
    return {k: blk[k] for k in ("with_nodule", "found", "sensitivity", "sensitivity_ci95",
                                "localisation_error_mm")}


def issue17_bins(rows: list[dict[str, Any]], sub: str, block: Callable) -> dict[str, Any]:
    """``by_pass_offset``, ``by_hump_near`` and ``second_look`` of one scenario subset
    (empty for rows from before these columns)."""
    pos = [r for r in rows if r["nodule"]]
    out: dict[str, Any] = {}
    if pos and "pass_offset_mm" in pos[0]:
        out["by_pass_offset"] = []
        for lo, hi in OFFSET_BINS_MM:
            last = hi == OFFSET_BINS_MM[-1][1]
            b = [r for r in pos if lo <= r["pass_offset_mm"] < hi
                 or (last and r["pass_offset_mm"] == hi)]
            out["by_pass_offset"].append({"offset_mm": [lo, hi], **_slim(block(b, sub))})
    if pos and "hump_near" in pos[0]:
        out["by_hump_near"] = [{"hump_within_7mm": bool(h), **_slim(block(
            [r for r in pos if int(r["hump_near"]) == h], sub))} for h in (1, 0)]
    key = f"{sub}:looks"
    if rows and key in rows[0]:
        looked = [r for r in rows if _fin(r[key]) and r[key] > 0]
        secs = [r[f"{sub}:look_s"] for r in looked if _fin(r[f"{sub}:look_s"])]
        out["second_look"] = {
            "phantoms": len(looked), "of": len(rows), "extra_runs": int(sum(r[key] for r in looked)),
            "extra_probing_s": float(sum(secs)),
            "extra_probing_s_per_phantom": float(sum(secs)) / len(rows) if rows else None}
    return out


def twin_summary(rows: list[dict[str, Any]], sub: str, block: Callable) -> dict[str, Any] | None:
    """The null twins' figures, or None when the study ran without them."""
    if not rows or "twin:paired_z" not in rows[0]:
        return None
    pos = [r for r in rows if r["nodule"]]
    z = [r["twin:paired_z"] for r in pos if _fin(r["twin:paired_z"])]
    rise = [r["twin:paired_rise_pct"] for r in pos if _fin(r["twin:paired_rise_pct"])]
    det = [r for r in pos if _fin(r["twin:detectable"]) and r["twin:detectable"] >= 1]
    fa = [r for r in pos if _fin(r["twin:declared"]) and r["twin:declared"] >= 1]

    def rng(v):
        return [float(np.min(v)), float(np.median(v)), float(np.max(v))] if v else None

    return {
        "twins": len(pos), "paired_z_min_median_max": rng(z),
        "paired_rise_pct_min_median_max": rng(rise),
        "detectable": len(det),
        "tip_over": sum(1 for r in pos if _fin(r["twin:tip_over"]) and r["twin:tip_over"] >= 1),
        "twin_false_alarms": len(fa),
        "sensitivity_detectable": _slim(block(det, sub)),
    }
