"""Figures of a validation: estimate vs measurement over time, error histograms, a 3-D view.

Agg canvas through :class:`matplotlib.figure.Figure` (no pyplot). Lengths in mm, forces in N.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["fig_time_series", "fig_error_histogram", "fig_backbone_3d"]


def _new(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _shade_pushed(ax, res) -> None:
    """Grey bands where the tip is pushed (``res.loaded``)."""
    m = np.asarray(res.loaded, dtype=bool)
    if not m.any():
        return
    d = np.diff(np.r_[0, m.astype(int), 0])
    for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True):
        ax.axvspan(res.t[a], res.t[b], color="0.85", zorder=0, lw=0)


def fig_time_series(res, title: str = "") -> Figure:
    """Tracker point (x, y, z) [mm] and tip-sensor force (x, y, z, |f|) [N], estimate vs
    measurement, over t [s]; pushed samples shaded."""
    rows = int(res.position_est is not None) + int(res.force_est is not None)
    fig = _new(10, 3.2 * max(rows, 1))
    axs = fig.subplots(max(rows, 1), 1, squeeze=False)[:, 0]
    for ax in axs:
        _shade_pushed(ax, res)
    # estimates at a few instants only (--at): show them as points
    sparse = res.position_est is not None and np.isfinite(res.position_est[:, 0]).mean() < 0.5
    k = 0
    if res.position_est is not None:
        ax = axs[k]
        for j, c in enumerate("xyz"):
            ax.plot(res.t, res.position_meas[:, j] * 1e3, color=f"C{j}", lw=1.2, label=f"{c} tracker")
            ax.plot(res.t, res.position_est[:, j] * 1e3, color=f"C{j}", lw=1, ls="--", label=f"{c} estimate",
                    marker="o" if sparse else None, ms=4)
        ax.set_ylabel("tip tracker point [mm]")
        ax.legend(ncol=6, fontsize=7, loc="upper right")
        k += 1
    if res.force_est is not None:
        ax = axs[k]
        for j, c in enumerate("xyz"):
            ax.plot(res.t, res.force_meas[:, j], color=f"C{j}", lw=1.2, label=f"f{c} tip sensor")
            ax.plot(res.t, res.force_est[:, j], color=f"C{j}", lw=1, ls="--", label=f"f{c} estimate")
        ax.plot(res.t, np.linalg.norm(res.force_meas, axis=1), color="k", lw=1.2, label="|f| tip sensor")
        ax.plot(res.t, np.linalg.norm(res.force_est, axis=1), color="k", lw=1, ls="--", label="|f| estimate")
        ax.set_ylabel("tip force, tip frame, cap weight removed [N]")
        ax.legend(ncol=4, fontsize=7, loc="upper right")
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title or f"estimate ({res.mode}) vs measurement")
    return fig


def fig_error_histogram(res) -> Figure:
    """Histograms of tip position error [mm], tip force error [N] and orientation error [deg]:
    the whole run, with the pushed samples in their own colour."""
    panels = []
    ok = res.status == 0
    if res.position_est is not None:
        panels.append(("tip position error [mm]", np.linalg.norm(res.position_est - res.position_meas, axis=1) * 1e3))
    if res.force_est is not None:
        panels.append(("tip force error [N]", np.linalg.norm(res.force_est - res.force_meas, axis=1)))
    if res.angle_err is not None:
        panels.append(("tip orientation error [deg]", res.angle_err))
    fig = _new(4 * max(len(panels), 1), 3.2)
    axs = fig.subplots(1, max(len(panels), 1), squeeze=False)[0]
    pushed = np.asarray(res.loaded, dtype=bool)
    for ax, (label, e) in zip(axs, panels, strict=False):
        whole = e[ok & np.isfinite(e)]
        push = e[ok & pushed & np.isfinite(e)]
        if len(whole):
            bins = np.linspace(0, np.percentile(whole, 99.5) * 1.05 + 1e-12, 40)
            ax.hist(whole, bins=bins, color="tab:blue", alpha=0.7, label="whole run")
            ax.axvline(np.mean(whole), color="tab:blue", ls="--", label=f"mean {np.mean(whole):.3g}")
            if len(push):
                ax.hist(push, bins=bins, color="tab:orange", alpha=0.8, label="pushed")
                ax.axvline(np.mean(push), color="tab:orange", ls="--", label=f"pushed mean {np.mean(push):.3g}")
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("samples")
    return fig


def fig_backbone_3d(res, samples=None) -> Figure:
    """3-D view of the estimated backbone at a few samples and the tracked tip path (mm, base frame)."""
    fig = _new(6, 6)
    ax = fig.add_subplot(projection="3d")
    if res.position_meas is not None:
        x = res.position_meas * 1e3
        ax.plot(x[:, 0], x[:, 1], x[:, 2], color="0.5", lw=0.8, label="tracked tip")
        if res.position_est is not None:
            y = res.position_est * 1e3
            ax.plot(y[:, 0], y[:, 1], y[:, 2], color="tab:red", lw=0.6, ls="--", label="estimated tip point")
    if res.shape is not None:
        n = len(res.t)
        picks = samples if samples is not None else np.linspace(0, n - 1, 8).astype(int)
        for k, i in enumerate(picks):
            s = res.shape[i] * 1e3
            if np.all(np.isfinite(s)):
                ax.plot(s[:, 0], s[:, 1], s[:, 2], color=f"C{k % 10}", lw=2,
                        label=f"backbone t={res.t[i]:.1f} s" if k < 4 else None)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.invert_zaxis()
    ax.legend(fontsize=7)
    return fig
