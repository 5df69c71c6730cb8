"""The figures and the HTML report of an active search (``palpate sweep --strategy active``).

Rendering only: :mod:`palpate.app.sweep_active` computes and writes. The page is the
raster's (:func:`~palpate.plot.sweep_report.report_page`): the answer first (nodule or
none, the centre and its σ, why the search stopped), then the presses over the GP's
posterior mean and σ of ``ln k*``, then the force tracking
(:func:`~palpate.plot.sweep_report.fig_force_tracking`). Lengths in mm (phantom
coordinates ``x_t, y_t``), stiffness in N/m.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.patches import Circle

from .grid import cell_edges
from .sweep_report import _new, _v, report_page

__all__ = ["fig_active_map", "active_html"]


def fig_active_map(xs: np.ndarray, ys: np.ndarray, mean: np.ndarray, sd: np.ndarray, targets: np.ndarray,
                   measured: np.ndarray, true_nodule: tuple[float, float] | None,
                   found: tuple[float, float] | None, found_sigma: float | None = None,
                   radius: float | None = None):
    """The presses over the GP's final posterior: mean k* = exp(μ) (left) and the σ of
    ln k* (right).

    xs (nx,), ys (ny,) : the candidate grid, phantom x_t, y_t [m]; mean, sd : (ny, nx)
    posterior mean and σ of ln k* [ln(N/m)]; targets, measured : (n, 2) the pressed
    targets and the estimated contact points (NaN rows: failed presses), phantom [m], in
    press order; true_nodule, found : (x_t, y_t) [m] or None; found_sigma : the centre's
    σ [m]; radius : the fitted footprint's radius [m].
    """
    fig = _new(11.0, 4.8)
    axes = fig.subplots(1, 2, sharey=True)
    ye, xe = 1e3 * cell_edges(ys, 5e-4), 1e3 * cell_edges(xs, 5e-4)
    T = 1e3 * np.asarray(targets, float).reshape(-1, 2)
    M = 1e3 * np.asarray(measured, float).reshape(-1, 2)
    for ax, V, label, cmap in ((axes[0], np.exp(mean), "posterior mean k* [N/m]", "viridis"),
                               (axes[1], sd, "posterior σ of ln k*", "magma")):
        # the maps are (ny, nx) over (y, x); drawn with y_t across, x_t up, as the raster's
        m = ax.pcolormesh(ye, xe, np.asarray(V).T, cmap=cmap, shading="flat")
        fig.colorbar(m, ax=ax, label=label, shrink=0.9)
        ok = np.isfinite(M).all(1)
        ax.plot(M[:, 1], M[:, 0], "-", color="w", lw=0.6, alpha=0.6)
        ax.plot(T[:, 1], T[:, 0], "x", color="tab:cyan", ms=5, label="target")
        ax.plot(M[ok, 1], M[ok, 0], "o", mfc="w", mec="k", ms=5, label="press (estimated contact)")
        for j in np.flatnonzero(ok):
            ax.annotate(str(j + 1), (M[j, 1], M[j, 0]), xytext=(4, 4), textcoords="offset points",
                        fontsize=7, color="k", bbox={"boxstyle": "round,pad=0.1", "fc": "w", "ec": "none",
                                                     "alpha": 0.7})
        if true_nodule is not None:
            ax.plot(1e3 * true_nodule[1], 1e3 * true_nodule[0], "o", mfc="none", mec="r", ms=14, mew=1.5,
                    label="true nodule")
        if found is not None:
            fy, fx = 1e3 * found[1], 1e3 * found[0]
            ax.plot(fy, fx, "m+", ms=13, mew=2, label="found centre")
            if found_sigma is not None and math.isfinite(found_sigma):
                ax.add_patch(Circle((fy, fx), 2e3 * found_sigma, fill=False, ec="m", lw=1.0, ls="--"))
            if radius is not None and math.isfinite(radius):
                ax.add_patch(Circle((fy, fx), 1e3 * radius, fill=False, ec="m", lw=0.8, ls=":"))
        ax.set_xlabel("y_t [mm]")
        ax.set_aspect("equal")
    axes[0].set_ylabel("x_t [mm]")
    fig.legend(*axes[0].get_legend_handles_labels(), fontsize=7, loc="outside lower center", ncols=4)
    fig.suptitle("Presses over the GP's final posterior (magenta: found centre, its 2σ (dashed) "
                 "and the fitted disc (dotted))", fontsize=9)
    return fig


def _answer(doc: Mapping[str, Any]) -> tuple[str, bool]:
    nod = doc.get("nodule") or {}
    stop = doc.get("stop")
    why = {"localised": "the centre σ reached the 1 mm goal",
           "budget": f"the probing-time budget ({_v(doc.get('budget_s'), 's')}) was spent"}.get(
        str(stop), f"the loop ended ({stop})")
    n, t = doc.get("presses"), _v(doc.get("probing_time_s"), "s", 3)
    if nod.get("detected"):
        c = nod.get("centre_m")
        if not c:  # the contrast passed its bound, but the disc had too few presses to place it
            return (f"A nodule is detected (the stiffness contrast passed its bound) but not localised: "
                    f"no centre after {n} presses, {t} of probing; stopped: {why}."), True
        where = (f" at (x_t, y_t) = ({1e3 * c[0]:.1f}, {1e3 * c[1]:.1f}) mm, centre σ "
                 f"{_v(nod.get('centre_sigma_mm'), 'mm')}")
        err = nod.get("error_mm")
        return (f"Nodule found{where}" + (f", {err:.2f} mm from the true centre" if err is not None else "")
                + f". Stopped after {n} presses, {t} of probing: {why}."), True
    return f"No nodule. Stopped after {n} presses, {t} of probing: {why}.", False


def active_html(doc: Mapping[str, Any], figures: Mapping[str, Path], links: Sequence[tuple[str, str]] = ()) -> str:
    """The report of an active search: ``doc`` is sweep.json's dict, ``figures`` name ->
    PNG (``map``, ``force``; embedded), ``links`` (label, relative URL)."""
    ans, ok = _answer(doc)
    nod = doc.get("nodule") or {}
    pe = doc.get("path_error_mm") or {}
    cs = doc.get("control_step_us") or {}
    rows = [
        ("strategy", "active (GP over ln k*, docs/control.md §10)"),
        ("press forces F_low, F_high", ", ".join(f"{f:g} N" for f in doc.get("force_command_N", []))),
        ("stop, budget", f"{doc.get('stop')}, {_v(doc.get('budget_s'), 's')}"),
        ("presses", str(doc.get("presses"))),
        ("contrast's lower bound (ln units; detected above ln 1.2 = 0.182)", _v(nod.get("contrast_lcb"))),
        ("block k*, peak k*", f"{_v(nod.get('baseline_k_N_per_m'), 'N/m')}, {_v(nod.get('peak_k_N_per_m'), 'N/m')}"),
        ("footprint radius", _v(nod.get("footprint_radius_mm"), "mm")),
        ("force RMS error (held at F_high, vs the twin's truth)", _v(doc.get("force_rms_error_pct"), "%")),
        ("path error mean / p95 (pressed)", f"{_v(pe.get('mean'), 'mm')} / {_v(pe.get('p95'), 'mm')}"),
        ("probing time", _v(doc.get("probing_time_s"), "s", 4)),
        ("decisions' compute (not in the probing time)", _v(doc.get("decision_wall_s"), "s")),
        ("control step median / p99", f"{_v(cs.get('median'), 'µs')} / {_v(cs.get('p99'), 'µs')}"),
        ("vented, lost samples", f"{doc.get('vented')}, {doc.get('lost_samples')}"),
        ("seed, sensor noise", f"{doc.get('seed')}, {doc.get('noise')}"),
    ]
    caps = (("map", "The presses in order (numbered; cyan x: the chosen target, white o: the estimated "
             "contact point where k* is placed) over the GP's final posterior mean k* and σ of ln k*."),
            ("force", "The normal force: set-point, truth and estimate; the error while held at F_high."))
    return report_page("palpate sweep --strategy active", ans, ok, rows, figures, caps, links)
