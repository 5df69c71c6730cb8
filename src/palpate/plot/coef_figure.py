"""The contact-coefficient figure (issue 17): the Hertz coefficient C, the surface e of
the same fit, the matched filter's residual map with its candidates, the decision and
(when the runs carry it) the true nodule, and the excess push along each line."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..imaging import ImagingCore
from ..imaging.detect_coef import PUSH
from ..imaging.types import Source
from .grid import cell_edges

__all__ = ["fig_coef_map"]


def fig_coef_map(core: ImagingCore) -> Figure:
    """C [N/m^1.5], e [mm] and Z = (C − background)/σ over (y_t, x_t) [mm], with the
    matched filter's candidates (open: passed over), the detection (filled) and the
    true centre (cross); below, the excess push u [mm] along each line (imaging/push_excess.py)
    with the level that reaches the threshold."""
    rec = core.coef.get(Source.B)
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    if rec is None or rec.coef is None:
        ax = fig.add_subplot()
        ax.text(0.5, 0.5, "no contact-coefficient map (detection.map is not 'matched', or no "
                "two scenarios of different depth)", ha="center", va="center")
        ax.set_axis_off()
        return fig
    cm, res = rec.coef, rec.result
    ye = 1e3 * cell_edges(cm.y, float(np.median(np.diff(cm.y))) if len(cm.y) > 1 else 1e-3)
    xe = 1e3 * cell_edges(cm.x, cm.step)
    rows = [("C", cm.C, "C [N/m$^{1.5}$], F = C (d − e)$^{1.5}$", "viridis", None),
            ("e", 1e3 * cm.e, "e [mm], the same fit's surface (a hump: e < 0)", "cividis", None),
            ("Z", rec.residual, "Z = (C − background) / σ (σ from the repeats)", "RdBu_r", 6.0)]
    px = rec.push
    axes = fig.subplots(3 + (px is not None), 1, sharex=True)
    for ax, (_, V, title, cmap, lim) in zip(axes, rows):
        if V is None:  # no σ (one repeat): no residual map
            ax.text(0.5, 0.5, "no Z: the C map has no standard error (two repeats are needed)",
                    ha="center", va="center", transform=ax.transAxes)
            ax.set_title(title, fontsize=9)
            continue
        fin = np.isfinite(V)
        kw = {}
        if lim is not None:
            kw = dict(vmin=-lim, vmax=lim)
        elif fin.any():
            kw = dict(vmin=float(np.percentile(V[fin], 2)), vmax=float(np.percentile(V[fin], 98)))
        m = ax.pcolormesh(ye, xe, np.ma.masked_invalid(V), cmap=cmap, shading="flat", **kw)
        fig.colorbar(m, ax=ax, shrink=0.9)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("x_t [mm]")
    ax = axes[2]
    for c in res.candidates[:8]:
        if c.size == PUSH:
            ax.plot(1e3 * c.centre[1], 1e3 * c.centre[0], "D", ms=7, mfc="none", mec="k")
            continue
        ax.add_patch(Circle((1e3 * c.centre[1], 1e3 * c.centre[0]), 1e3 * c.radius, fill=False,
                            ls="-" if c.valid else ":", lw=0.8, color="k"))
    n = core.nodule
    maps = axes[:3]  # the (y_t, x_t) panels; the push panel's y axis is u
    if n.detected and n.centre is not None and n.map_name == Source.B.key("C"):
        for a in maps:
            a.plot(1e3 * n.centre[1], 1e3 * n.centre[0], "o", ms=8, mfc="m", mec="k",
                   label="detected")
    if core.true_nodule is not None:
        for a in maps:
            a.plot(1e3 * core.true_nodule[1], 1e3 * core.true_nodule[0], "x", ms=9, mew=2,
                   color="k", label="true centre")
    best = f"best T = {res.t_max:.1f}" if np.isfinite(res.t_max) else "no candidate"
    axes[0].legend(loc="upper right", fontsize=8) if (n.detected or core.true_nodule) else None
    if px is not None:
        ax = axes[3]
        for lx, u in zip(px.lines, px.u):
            ax.plot(1e3 * cm.y if len(u) == len(cm.y) else np.arange(len(u)), 1e3 * u, lw=1,
                    label=f"line x_t = {1e3 * lx:.1f} mm")
        lvl = 1e3 * res.threshold * core.settings.coef.push_scale
        if np.isfinite(lvl):
            for sgn in (1, -1):
                ax.axhline(sgn * lvl, color="k", ls="--", lw=0.8)
        ax.set_ylabel("u [mm]")
        ax.set_title(f"excess push u = δ_{px.deep} − {px.kappa:.1f} δ_{px.shallow} (a hump pushes "
                     "both tips; dashed: the threshold's level)", fontsize=9)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("y_t [mm]")
    fig.suptitle(f"Contact coefficient and matched filter: {best}, threshold {res.threshold:.2f} "
                 f"({'nodule' if res.detected else 'no nodule'}); circles: the filter's "
                 "maxima (dotted: passed over)", fontsize=10)
    return fig
