"""The figures and the HTML report of a force-controlled sweep (``palpate sweep``).

Rendering only: :mod:`palpate.app.sweep` computes and writes. The report puts the answer
first (the nodule, and how well the force and the path were held), then the planned
and actual paths over the maps, then the force tracking. Lengths shown in mm (phantom
coordinates ``x_t, y_t``), forces in N.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..imaging import ImagingCore
from ..imaging.types import Source
from .grid import cell_edges
from .report_html import _CSS

__all__ = ["fig_sweep_paths", "fig_force_tracking", "sweep_html", "report_page"]

#: the map under the paths, first found: the hump-proof C map, k*_z, then flat k_z
_BACKGROUND = (("C", "Hertz coefficient C [N/m$^{1.5}$] (B)"), ("kz_star_B", "two-force k*$_z$ [N/m] (B)"),
               ("kz_B", "flat-surface k$_z$ [N/m] (B)"))


def _new(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _background(core: ImagingCore | None):
    """(x edges, y edges, values, label) of the first usable background map, or None."""
    if core is None:
        return None
    rec = core.coef.get(Source.B)
    cm = rec.coef if rec is not None else None
    for name, label in _BACKGROUND:
        if name == "C":
            if cm is None or not np.isfinite(cm.C).any():
                continue
            x, y, V, step = cm.x, cm.y, cm.C, cm.step
        else:
            V = core.maps.values.get(name)
            if V is None or not np.isfinite(V).any():
                continue
            x = core.maps.x_bins if core.maps.x_bins is not None else core.maps.x
            y, step = core.maps.y, core.maps.x_step or 3e-3
        dy = float(np.median(np.diff(y))) if len(y) > 1 else 1e-3
        return 1e3 * cell_edges(np.asarray(x), step), 1e3 * cell_edges(np.asarray(y), dy), V, label
    return None


def _running_mean(P: np.ndarray, w: int) -> np.ndarray:
    """(M, 2) centred running mean over ``w`` rows (cut at the ends), NaN rows left out."""
    P = np.asarray(P, float)
    if len(P) == 0:
        return P
    ok = np.isfinite(P).all(1)
    cs = np.concatenate([np.zeros((1, 2)), np.cumsum(np.where(ok[:, None], P, 0.0), 0)])
    cn = np.concatenate([[0], np.cumsum(ok)])
    i = np.arange(len(P))
    lo, hi = np.clip(i - w // 2, 0, len(P)), np.clip(i + w // 2 + 1, 0, len(P))
    n = (cn[hi] - cn[lo])[:, None]
    return np.where(n > 0, (cs[hi] - cs[lo]) / np.maximum(n, 1), np.nan)


def fig_sweep_paths(core: ImagingCore | None, planned: Sequence[tuple[tuple[float, float], tuple[float, float]]],
                    actual: Sequence[np.ndarray], estimated: Sequence[np.ndarray],
                    true_nodule: tuple[float, float] | None,
                    found: tuple[float, float] | None) -> Figure:
    """The planned lanes (dashed), the true contact paths while tracking (red) and the
    controller's estimated ones (dark, a 0.1 s running mean at 1 kHz) over the first
    usable map (C, k*_z, k_z).

    planned : per lane ((x_t, y_t) start, end) [m]; actual, estimated : per lane (M, 2)
    phantom (x_t, y_t) [m]; true_nodule, found : (x_t, y_t) [m] or None.
    """
    fig = _new(9.0, 4.6)
    ax = fig.add_subplot()
    bg = _background(core)
    if bg is not None:
        xe, ye, V, label = bg
        fin = V[np.isfinite(V)]
        lo, hi = np.percentile(fin, [2, 98])
        m = ax.pcolormesh(ye, xe, np.ma.masked_invalid(V), cmap="viridis", shading="flat",
                          vmin=lo, vmax=hi if hi > lo else lo + 1.0)
        fig.colorbar(m, ax=ax, label=label, shrink=0.9)
    for i, P in enumerate(estimated):  # the per-sample estimate, its 0.1 s running mean shown
        Q = _running_mean(P, 101)
        ax.plot(1e3 * Q[:, 1], 1e3 * Q[:, 0], "-", color="0.15", lw=0.6, alpha=0.7,
                label="estimated (base reading, 0.1 s mean)" if i == 0 else None)
    for i, P in enumerate(actual):
        ax.plot(1e3 * P[:, 1], 1e3 * P[:, 0], "-", color="tab:red", lw=0.9,
                label="actual (twin's truth)" if i == 0 else None)
    for i, (a, b) in enumerate(planned):
        ax.plot([1e3 * a[1], 1e3 * b[1]], [1e3 * a[0], 1e3 * b[0]], "--", color="tab:cyan", lw=1.0,
                label="planned" if i == 0 else None)
    if true_nodule is not None:
        ax.plot(1e3 * true_nodule[1], 1e3 * true_nodule[0], "o", mfc="none", mec="r", ms=14, mew=1.5,
                label="true nodule")
    if found is not None:
        ax.plot(1e3 * found[1], 1e3 * found[0], "m+", ms=13, mew=2, label="detected nodule")
    ax.set_xlabel("y_t [mm]")
    ax.set_ylabel("x_t [mm]")
    ax.legend(fontsize=7, loc="upper right", framealpha=0.8)
    ax.set_title("Planned and actual contact paths over the map (tracking samples)", fontsize=9)
    return fig


def fig_force_tracking(t: np.ndarray, set_fn: np.ndarray, fn_true: np.ndarray, fn_est: np.ndarray,
                       tracking: np.ndarray) -> Figure:
    """The normal force over the sweep: set-point, the twin's true force and the
    controller's estimate (top), and the relative error while tracking (bottom).

    All (N,): t [s], set_fn [N] (NaN outside settling and tracking), fn_true, fn_est [N],
    tracking bool.
    """
    fig = _new(9.0, 5.0)
    a1, a2 = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    a1.plot(t, fn_true, color="tab:red", lw=0.6, label="true (twin)")
    a1.plot(t, fn_est, color="0.4", lw=0.4, alpha=0.6, label="estimated (base reading)")
    a1.plot(t, set_fn, color="k", lw=1.0, label="set-point")
    a1.set_ylabel("normal force [N]")
    a1.legend(fontsize=7, loc="upper right")
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(tracking, 100.0 * (fn_true - set_fn) / set_fn, np.nan)
    a2.plot(t, rel, color="tab:red", lw=0.5)
    a2.axhline(0.0, color="k", lw=0.6)
    a2.set_ylabel("error while tracking [%]")
    a2.set_xlabel("t [s]")
    fin = rel[np.isfinite(rel)]
    if fin.size:
        lim = float(np.percentile(np.abs(fin), 99.5))
        a2.set_ylim(-1.1 * lim, 1.1 * lim)
    a1.set_title("Force tracking", fontsize=9)
    return fig


def _img(path: Path) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f"<img alt='{html.escape(Path(path).stem)}' src='data:image/png;base64,{data}'>"


def _v(x, unit: str = "", digits: int = 3) -> str:
    if x is None:
        return "–"
    return f"{x:.{digits}g} {unit}".strip()


def sweep_html(doc: Mapping[str, Any], figures: Mapping[str, Path], links: Sequence[tuple[str, str]] = ()) -> str:
    """The report of a sweep: ``doc`` is sweep.json's dict, ``figures`` name -> PNG
    (``paths``, ``force``; embedded), ``links`` (label, relative URL)."""
    nod = doc.get("nodule") or {}
    det = nod.get("detected")
    if det:
        c = nod.get("centre_m") or [float("nan")] * 2
        err = nod.get("error_mm")
        ans = (f"Nodule found at (x_t, y_t) = ({1e3 * c[0]:.1f}, {1e3 * c[1]:.1f}) mm"
               + (f", {err:.2f} mm from the true centre" if err is not None else "") + ".")
    elif det is False:
        ans = "No nodule found." + (" (The phantom has one.)" if nod.get("true_centre_m") else "")
    else:
        ans = "No nodule answer: " + str(nod.get("note", "the imaging did not run"))
    pe = doc.get("path_error_mm") or {}
    cs = doc.get("control_step_us") or {}
    rows = [
        ("strategy", str(doc.get("strategy"))),
        ("force set-points", ", ".join(f"{f:g} N" for f in doc.get("force_command_N", []))),
        ("force RMS error (tracking, vs the twin's truth)", _v(doc.get("force_rms_error_pct"), "%")),
        ("force mean error", _v(doc.get("force_mean_error_pct"), "%")),
        ("path error mean / p95", f"{_v(pe.get('mean'), 'mm')} / {_v(pe.get('p95'), 'mm')}"),
        ("probing time", _v(doc.get("probing_time_s"), "s", 4)),
        ("control step median / p99", f"{_v(cs.get('median'), 'µs')} / {_v(cs.get('p99'), 'µs')}"),
        ("lanes, missed, vented, lost samples",
         f"{doc.get('lanes')}, {doc.get('lanes_missed')}, {doc.get('vented')}, {doc.get('lost_samples')}"),
        ("reality", str(doc.get("reality", "none"))),
        ("seed, sensor noise", f"{doc.get('seed')}, {doc.get('noise')}"),
        ("detection", str(nod.get("reason", ""))),
    ]
    caps = (("paths", "Planned (dashed) and actual (red: the twin's true contact; dark: the controller's "
             "estimate, 0.1 s running mean) contact paths over the map."),
            ("force", "The normal force: set-point, truth and estimate; the error while tracking."))
    return report_page("palpate sweep", ans, bool(det), rows, figures, caps, links)


def report_page(title: str, answer: str, ok: bool, rows: Sequence[tuple[str, str]], figures: Mapping[str, Path],
                captions: Sequence[tuple[str, str]], links: Sequence[tuple[str, str]] = ()) -> str:
    """A sweep's page: the ``answer`` (plain text; ``ok`` marks a found nodule) first, the
    ``rows`` (label, value) table, the ``figures`` (name -> PNG, embedded) in the order of
    ``captions`` (name, caption), then ``links`` (label, relative URL)."""
    kv = "<table>" + "".join(f"<tr><th class='l'>{html.escape(k)}</th><td class='l'>{html.escape(v)}</td></tr>"
                             for k, v in rows) + "</table>"
    figs = "".join(f"<figure>{_img(p)}<figcaption>{html.escape(cap)}</figcaption></figure>"
                   for name, cap in captions if (p := figures.get(name)) is not None)
    lk = "".join(f"<li><a href='{html.escape(u)}'>{html.escape(label)}</a></li>" for label, u in links)
    body = (f"<h1>{html.escape(title)}</h1><p class='answer{' ok' if ok else ''}'>{html.escape(answer)}</p>"
            f"<h2>Figures of the sweep</h2>{kv}{figs}"
            + (f"<h2>More</h2><ul>{lk}</ul>" if lk else ""))
    return (f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{_CSS}</style></head><body>{body}</body></html>\n")
