"""Detection performance from a study's results rows (pure).

Per scenario subset: sensitivity (nodules found within the match radius / nodules),
specificity (phantoms without a nodule and without a detection / phantoms without a
nodule), each with its 95 % Wilson interval; localisation error (|detected - true
centre| over the detections on phantoms with a nodule) median and 90th percentile;
the ROC curve of the detection score and its AUC (Mann-Whitney, ties counted half);
all overall, for nodules at most ``shallow_mm`` deep, and binned by depth and size.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .bins import issue17_bins, twin_summary

__all__ = ["summarise", "roc_curve", "auc", "wilson", "DEPTH_BINS_MM"]

#: depth bins [mm] of the binned figures (top face below the surface)
DEPTH_BINS_MM = ((1.0, 2.0), (2.0, 3.0), (3.0, 4.0))


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float] | None:
    """95 % Wilson score interval of a proportion k/n (Wilson, JASA 22:209, 1927)."""
    if n == 0:
        return None
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, c - h), min(1.0, c + h))


def roc_curve(scores_pos: Sequence[float], scores_neg: Sequence[float]):
    """(fpr, tpr, thresholds) of "detected if score >= t", t from high to low.

    Starts at (0, 0) (threshold +inf) and ends at (1, 1). NaN scores count as -inf.
    """
    pos = np.nan_to_num(np.asarray(scores_pos, float), nan=-np.inf)
    neg = np.nan_to_num(np.asarray(scores_neg, float), nan=-np.inf)
    th = np.unique(np.concatenate([pos, neg]))[::-1]
    tpr = [0.0] + [float((pos >= t).mean()) if pos.size else math.nan for t in th]
    fpr = [0.0] + [float((neg >= t).mean()) if neg.size else math.nan for t in th]
    return np.array(fpr), np.array(tpr), np.concatenate([[np.inf], th])


def auc(scores_pos: Sequence[float], scores_neg: Sequence[float]) -> float | None:
    """Area under the ROC curve = P(score of a nodule > score of a phantom without one),
    ties counted half (Mann-Whitney U / (n_pos n_neg)); None without both classes."""
    pos = np.nan_to_num(np.asarray(scores_pos, float), nan=-np.inf)
    neg = np.nan_to_num(np.asarray(scores_neg, float), nan=-np.inf)
    if pos.size == 0 or neg.size == 0:
        return None
    gt = (pos[:, None] > neg[None, :]).sum()
    eq = (pos[:, None] == neg[None, :]).sum()
    return float((gt + 0.5 * eq) / (pos.size * neg.size))


def _pct(a, q) -> float | None:
    a = np.asarray([v for v in a if v is not None and math.isfinite(v)], float)
    return float(np.percentile(a, q)) if a.size else None


def _block(rows: list[dict[str, Any]], sub: str) -> dict[str, Any]:
    pos = [r for r in rows if r["nodule"]]
    neg = [r for r in rows if not r["nodule"]]
    tp = sum(r[f"{sub}:found"] for r in pos)
    tn = sum(1 - r[f"{sub}:detected"] for r in neg)
    errs = [r[f"{sub}:error_mm"] for r in pos if r[f"{sub}:detected"]]
    return {
        "phantoms": len(rows), "with_nodule": len(pos), "without_nodule": len(neg),
        "found": int(tp), "detected_with_nodule": int(sum(r[f"{sub}:detected"] for r in pos)),
        "false_alarms": len(neg) - int(tn),
        "sensitivity": tp / len(pos) if pos else None,
        "sensitivity_ci95": wilson(int(tp), len(pos)),
        "specificity": tn / len(neg) if neg else None,
        "specificity_ci95": wilson(int(tn), len(neg)),
        "localisation_error_mm": {"median": _pct(errs, 50), "p90": _pct(errs, 90), "n": len(errs)},
    }


def _subset_summary(rows: list[dict[str, Any]], sub: str, shallow_mm: float,
                    sizes: Sequence[str]) -> dict[str, Any]:
    out = _block(rows, sub)
    pos = [r[f"{sub}:score"] for r in rows if r["nodule"]]
    neg = [r[f"{sub}:score"] for r in rows if not r["nodule"]]
    out["auc"] = auc(pos, neg)
    fpr, tpr, th = roc_curve(pos, neg)
    out["roc"] = {"fpr": fpr.tolist(), "tpr": tpr.tolist(),
                  "threshold": [None if not math.isfinite(t) else float(t) for t in th]}
    # the target population: nodules at most shallow_mm deep, against every negative
    neg_rows = [r for r in rows if not r["nodule"]]
    shallow = [r for r in rows if r["nodule"] and r["depth_mm"] <= shallow_mm] + neg_rows
    out["shallow"] = {"max_depth_mm": shallow_mm, **_block(shallow, sub)}
    out["by_depth"] = []
    for lo, hi in DEPTH_BINS_MM:
        last = hi == DEPTH_BINS_MM[-1][1]
        b = [r for r in rows if r["nodule"] and (lo <= r["depth_mm"] < hi or (last and r["depth_mm"] == hi))]
        blk = _block(b, sub)
        out["by_depth"].append({"depth_mm": [lo, hi], "with_nodule": blk["with_nodule"],
                                "found": blk["found"], "sensitivity": blk["sensitivity"],
                                "sensitivity_ci95": blk["sensitivity_ci95"],
                                "localisation_error_mm": blk["localisation_error_mm"]})
    out["by_size"] = []
    for s in sizes:
        blk = _block([r for r in rows if r["nodule"] and r["size"] == s], sub)
        out["by_size"].append({"size": s, "with_nodule": blk["with_nodule"], "found": blk["found"],
                               "sensitivity": blk["sensitivity"],
                               "sensitivity_ci95": blk["sensitivity_ci95"],
                               "localisation_error_mm": blk["localisation_error_mm"]})
    out.update(issue17_bins(rows, sub, _block))
    # false alarms with and without a surface hump (the confounder the detection must reject)
    out["false_alarm_rate_by_hump"] = {
        key: (lambda b: (sum(r[f"{sub}:detected"] for r in b) / len(b)) if b else None)(
            [r for r in neg_rows if r["hump"] == h]) for key, h in (("hump", 1), ("no_hump", 0))}
    return out


def summarise(rows: Sequence[dict[str, Any]], subsets: Sequence[str], *, shallow_mm: float = 3.0,
              sizes: Sequence[str] = ("M6", "M8", "M10")) -> dict[str, Any]:
    """The study's figures from its rows (errored phantoms are counted, not scored).

    Returns a JSON-ready dict: the first subset's headline keys (``phantoms``,
    ``sensitivity``, ``specificity``, ``auc``, ``localisation_error_mm`` {median, p90},
    ``shallow``, ``by_depth``, ``by_size``...) at the top level, and every subset's
    under ``subsets``.
    """
    rows = sorted(rows, key=lambda r: r["index"])
    ok = [r for r in rows if r["status"] == "ok"]
    errors = {int(r["index"]): r["status"] for r in rows if r["status"] != "ok"}
    per = {s: _subset_summary(ok, s, shallow_mm, sizes) for s in subsets}
    head = dict(per[subsets[0]]) if subsets else {}
    head.update(headline_subset=subsets[0] if subsets else None, phantoms=len(rows),
                scored=len(ok), errors=errors, subsets=per)
    if subsets:
        tw = twin_summary(ok, subsets[0], _block)
        if tw:
            head["null_twins"] = tw
    return head
