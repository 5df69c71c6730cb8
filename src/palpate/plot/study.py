"""Figures of a detection study: ROC curves, sensitivity by depth and size, localisation.

Drawn on :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot). Lengths in
mm. Inputs are the rows of the results table and the summary of
:func:`palpate.study.summarise`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ..notices import NoticeKind, Notices
from .figures import save_figure

__all__ = ["fig_roc", "fig_sensitivity", "fig_localisation", "study_figures"]


def _new(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def fig_roc(summary: dict[str, Any]) -> Figure:
    """ROC curve of the detection score, one line per scenario subset, AUC in the legend."""
    fig = _new(5.0, 4.6)
    ax = fig.add_subplot()
    for i, (name, s) in enumerate(summary["subsets"].items()):
        roc = s["roc"]
        a = s.get("auc")
        lab = f"scenarios {name}: AUC {a:.2f}" if a is not None else f"scenarios {name}"
        ax.plot(roc["fpr"], roc["tpr"], color=f"C{i}", label=lab, lw=1.8, drawstyle="default")
        sp, se = s.get("specificity"), s.get("sensitivity")
        if sp is not None and se is not None:
            ax.plot([1 - sp], [se], "o", color=f"C{i}", ms=7, mfc="none")
    ax.plot([0, 1], [0, 1], ":", color="0.6", lw=1, label="chance")
    ax.set_xlabel("false-alarm rate (1 - specificity)")
    ax.set_ylabel("detection rate (sensitivity)")
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("ROC over the detection-score threshold\n(circle: the detector's own decision)",
                 fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    return fig


def _bars(ax, groups, labels, title, names):
    w = 0.8 / max(len(names), 1)
    for i, name in enumerate(names):
        vals, lo, hi = [], [], []
        for g in groups[name]:
            v, ci = g["sensitivity"], g["sensitivity_ci95"]
            vals.append(np.nan if v is None else 100 * v)
            lo.append(0 if ci is None or v is None else 100 * (v - ci[0]))
            hi.append(0 if ci is None or v is None else 100 * (ci[1] - v))
        x = np.arange(len(labels)) + (i - (len(names) - 1) / 2) * w
        ax.bar(x, vals, w, yerr=[lo, hi], capsize=3, color=f"C{i}", label=f"scenarios {name}")
        for xi, g in zip(x, groups[name]):
            ax.text(xi, 2, f"n={g['with_nodule']}", ha="center", va="bottom", fontsize=7,
                    rotation=90, color="0.15")
    ax.set_xticks(np.arange(len(labels)), labels)
    ax.set_ylim(0, 105)
    ax.axhline(90, color="0.4", ls="--", lw=1)
    ax.set_ylabel("sensitivity [%] (95 % Wilson interval)")
    ax.set_title(title, fontsize=10)


def fig_sensitivity(summary: dict[str, Any]) -> Figure:
    """Sensitivity binned by nodule depth and by nut size, per subset (dashed: 90 % target)."""
    fig = _new(9.0, 4.0)
    ax1, ax2 = fig.subplots(1, 2)
    names = list(summary["subsets"])
    subs = summary["subsets"]
    dl = [f"{b['depth_mm'][0]:g}–{b['depth_mm'][1]:g} mm" for b in subs[names[0]]["by_depth"]]
    _bars(ax1, {n: subs[n]["by_depth"] for n in names}, dl, "by depth of the nut's top face", names)
    sl = [b["size"] for b in subs[names[0]]["by_size"]]
    _bars(ax2, {n: subs[n]["by_size"] for n in names}, sl, "by nut size (ISO 4032)", names)
    ax2.legend(fontsize=8, loc="lower right")
    return fig


def fig_localisation(rows: list[dict[str, Any]], summary: dict[str, Any],
                     area: tuple[tuple[float, float], tuple[float, float]] | None = None) -> Figure:
    """Where the detections fall: true centre to detected centre (headline subset), and the
    error against depth. ``area`` = ((x0, x1), (y0, y1)) [m], the probed area, drawn as a box."""
    sub = summary["headline_subset"]
    fig = _new(9.5, 4.2)
    ax1, ax2 = fig.subplots(1, 2)
    errs = []
    for r in rows:
        if r["status"] != "ok":
            continue
        tx, ty = 1e3 * r["true_x_t"], 1e3 * r["true_y_t"]
        det = r[f"{sub}:detected"]
        if r["nodule"]:
            ax1.plot(ty, tx, "s", color="0.2", ms=5, mfc="0.2" if r[f"{sub}:found"] else "none")
            if det:
                dx, dy = 1e3 * r[f"{sub}:x_t"], 1e3 * r[f"{sub}:y_t"]
                ax1.annotate("", (dy, dx), (ty, tx), arrowprops=dict(arrowstyle="->", color="C0", lw=1))
                errs.append(r[f"{sub}:error_mm"])
                ax2.plot(r["depth_mm"], r[f"{sub}:error_mm"], "o", ms=5,
                         color="C0" if r[f"{sub}:found"] else "C3")
        elif det:
            ax1.plot(1e3 * r[f"{sub}:y_t"], 1e3 * r[f"{sub}:x_t"], "x", color="C3", ms=7)
    if area is not None:
        (x0, x1), (y0, y1) = area
        ax1.add_patch(Rectangle((1e3 * y0, 1e3 * x0), 1e3 * (y1 - y0), 1e3 * (x1 - x0), fill=False,
                                ls=":", ec="0.5", label="probed area"))
        ax1.set_xlim(1e3 * y0 - 12, 1e3 * y1 + 12)
        ax1.set_ylim(1e3 * x0 - 8, 1e3 * x1 + 8)
    ax1.plot([], [], "s", color="0.2", ms=5, label="nut, found")
    ax1.plot([], [], "s", color="0.2", ms=5, mfc="none", label="nut, missed")
    ax1.plot([], [], "-", color="C0", label="→ detected centre")
    ax1.plot([], [], "x", color="C3", label="false alarm")
    ax1.set_xlabel("y_t [mm] (along the probing path)")
    ax1.set_ylabel("x_t [mm]")
    ax1.legend(fontsize=7, loc="upper left", ncol=2)
    ax1.set_title(f"detections, scenarios {sub}", fontsize=10)
    loc = summary.get("localisation_error_mm") or {}
    med = loc.get("median")
    if med is not None and math.isfinite(med):
        ax2.axhline(med, color="C0", ls=":", lw=1, label=f"median {med:.1f} mm")
    ax2.axhline(2.0, color="0.4", ls="--", lw=1, label="target 2 mm")
    ax2.plot([], [], "o", color="C0", label="within the match radius")
    ax2.plot([], [], "o", color="C3", label="beyond it")
    fin = [e for e in errs if math.isfinite(e)]
    ax2.set_xlim(0.5, 4.5)
    ax2.set_ylim(0, max([5.0] + [1.1 * e for e in fin]))
    ax2.set_xlabel("nut depth [mm]")
    ax2.set_ylabel("localisation error [mm]")
    ax2.legend(fontsize=8)
    ax2.set_title("localisation error of the detections", fontsize=10)
    return fig


def study_figures(rows: list[dict[str, Any]], summary: dict[str, Any], out_dir: Path,
                  dpi: int = 110, area=None) -> tuple[dict[str, Path], Notices]:
    """Draw and save the study figures as PNG; a failing figure becomes a ``FIGURE``
    notice. ``area`` as for :func:`fig_localisation`."""
    out: dict[str, Path] = {}
    warns = Notices()
    for name, make in (("roc", lambda: fig_roc(summary)), ("sensitivity", lambda: fig_sensitivity(summary)),
                       ("localisation", lambda: fig_localisation(rows, summary, area))):
        try:
            out[name] = save_figure(make(), Path(out_dir) / name, ("png",), dpi)[0]
        except Exception as err:  # noqa: BLE001 - one figure must not lose the page
            warns += Notices.one(NoticeKind.FIGURE, f"figure {name} could not be drawn: {type(err).__name__}: {err}")
    return out, warns
