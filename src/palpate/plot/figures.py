"""Figures of an imaging result: counterparts of the paper's Figs 4, 6, 7, 8, 9 and maps.

Matplotlib is used through :class:`matplotlib.figure.Figure` directly (Agg canvas, no
pyplot), so drawing here never changes the caller's backend or global state. Lengths
are shown in mm, forces in N, stiffness in N/m, pressures in atm.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..imaging import ImagingCore, RunProfile
from ..imaging.stats import mstd, nanmean
from ..io.atomic import atomic_output
from ..units import ATM
from .bands import sigma_band, sigma_band_of_mean, sigma_band_of_rows
from .coef_figure import fig_coef_map
from .grid import cell_edges
from .surface3d import fig_surface_3d

__all__ = ["fig_raw_run", "fig_tip_force", "fig_stiffness", "fig_error_analysis",
           "fig_surface_3d", "fig_maps", "save_figure", "make_figures", "FIGURES"]

_SC_COLORS = {"I": "tab:blue", "II": "tab:orange", "III": "tab:green", "IV": "tab:red",
              "I-II": "tab:purple", "I-III": "tab:brown", "II-III": "tab:olive"}


def _new(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _color(name: str, i: int = 0) -> str:
    return _SC_COLORS.get(name, f"C{i % 10}")


def _example_runs(core: ImagingCore, probe: str = "continuum") -> list[RunProfile]:
    sc = core.settings.output.example_scenario
    pi = _focus_pass(core)
    cands = [p for p in core.runs if p.used and p.run.probe == probe]
    for filt in (lambda p: p.run.scenario == sc and p.pass_index == pi,
                 lambda p: p.run.scenario == sc, lambda p: p.pass_index == pi, lambda p: True):
        sel = [p for p in cands if filt(p)]
        if sel:
            sc0 = sel[0].run.scenario
            return [p for p in sel if p.run.scenario == sc0 and p.pass_index == sel[0].pass_index]
    return []


def _focus_pass(core: ImagingCore) -> int:
    """The pass shown in the line plots: nearest the true or detected nodule, else middle."""
    x = core.maps.x
    if len(x) == 0:
        return 0
    ref = core.true_nodule or (core.nodule.centre if core.nodule.detected else None)
    if ref is not None:
        return int(np.argmin(np.abs(x - ref[0])))
    return len(x) // 2


def _mm(a):
    return 1e3 * np.asarray(a, float)


def _nodule_lines(ax, core: ImagingCore, vertical: bool = True) -> None:
    # the detected line first, the true one over it in another style and width, so
    # that neither hides the other when they coincide
    if core.nodule.detected:
        ax.axvline(1e3 * core.nodule.centre[1], color="m", ls="--", lw=2.2, alpha=0.7,
                   zorder=2, label="detected nodule")
    if core.true_nodule is not None:
        ax.axvline(1e3 * core.true_nodule[1], color="k", ls=(0, (1, 1.5)), lw=1.2, zorder=3,
                   label="true nodule")


# ---------------------------------------------------------------------------- Fig. 4


def fig_raw_run(core: ImagingCore) -> Figure:
    """Fig. 4: a raw run (pressures, base reading, tip load), contact window shaded."""
    prof = (_example_runs(core) or _example_runs(core, "rigid") or [None])[0]
    fig = _new(9, 8)
    if prof is None:
        fig.text(0.5, 0.5, "no run to show", ha="center")
        return fig
    r, w = prof.run, prof.window
    t = r.t
    panels = []
    if r.pressures is not None:
        panels.append(("pressure [atm]", r.pressures / ATM, ["p1", "p2", "p3"]))
    if r.base_wrench is not None:
        panels.append(("base force [N]", r.base_wrench[:, :3], ["F_bx", "F_by", "F_bz"]))
        panels.append(("base moment [N·m]", r.base_wrench[:, 3:], ["τ_bx", "τ_by", "τ_bz"]))
    if r.load_B is not None:
        panels.append(("tip force B [N]", r.load_B[:, :3], ["F_tx", "F_ty", "F_tz"]))
    if r.load_T is not None:
        panels.append(("tip force T [N]", r.load_T[:, :3], ["F_tx", "F_ty", "F_tz"]))
    axs = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (lab, data, names) in zip(axs, panels):
        for j, nm in enumerate(names):
            ax.plot(t, data[:, j], lw=0.8, label=nm)
        ax.set_ylabel(lab)
        if w.onset is not None:
            ax.axvspan(t[0], t[w.onset], color="0.85", lw=0)
            ax.axvspan(t[w.onset], t[min(w.start, len(t) - 1)], color="#fde68a", lw=0)
        if w.stop < len(t):
            ax.axvspan(t[w.stop - 1], t[-1], color="0.85", lw=0)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel("t [s]")
    tared = " (base and tip readings tared)" if r.tare_note.count("tared on") else ""
    fig.suptitle(f"Raw run {r.name} (scenario {r.scenario}){tared}: grey = no contact / "
                 f"trimmed, yellow = contact transient\n{w.note}", fontsize=9)
    return fig


# ---------------------------------------------------------------------------- Fig. 6


def fig_tip_force(core: ImagingCore) -> Figure:
    """Fig. 6: tip force B vs T (and truth) along y_t, and the errors with MSTD."""
    profs = _example_runs(core)
    fig = _new(11, 8)
    axs = fig.subplots(3, 2, sharex=True)
    y = _mm(core.grid)
    if not profs:
        fig.text(0.5, 0.5, "no continuum run to show", ha="center")
        return fig
    for i, comp in enumerate(("fx", "fy", "fz")):
        ax, ae = axs[i, 0], axs[i, 1]
        for src, ls, col in (("B", "-", "tab:blue"), ("T", "--", "tab:orange"),
                             ("true", ":", "k")):
            key = f"{comp}_{src}"
            rows = [p.channels[key] for p in profs if key in p.channels]
            if not rows:
                continue
            R = np.array(rows)
            ms = mstd(R)
            for k, row in enumerate(R):
                ax.plot(y, row, ls=ls, color=col, lw=0.8,
                        label=f"f_{comp[1]}{src}, MSTD={ms:.2g} N" if k == 0 else None)
            for ref, rc in (("T", "tab:orange"), ("true", "k")):
                if src != "B":
                    continue
                rk = f"{comp}_{ref}"
                if all(rk in p.channels for p in profs):
                    E = R - np.array([p.channels[rk] for p in profs])
                    me = nanmean(np.abs(E))
                    scale = nanmean(np.abs(np.array([p.channels[rk] for p in profs])))
                    pct = 100 * me / scale if scale > 0 else math.nan
                    for k, row in enumerate(E):
                        ae.plot(y, row, color=rc, lw=0.8, label=(
                            f"B − {ref}: MSTD={mstd(E):.2g} N, Err={me:.2g} N ({pct:.1f} %)"
                            if k == 0 else None))
        sigma_band(ax, y, profs, f"{comp}_B", "tab:blue")
        ax.set_ylabel(f"F_t{comp[1]} [N]")
        ae.set_ylabel(f"error F_t{comp[1]} [N]")
        for a in (ax, ae):
            _nodule_lines(a, core)
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
    axs[-1, 0].set_xlabel("y_t [mm]")
    axs[-1, 1].set_xlabel("y_t [mm]")
    fig.suptitle(f"Tip force, scenario {profs[0].run.scenario}, pass x = "
                 f"{1e3 * profs[0].run.pass_x:.1f} mm ({len(profs)} runs)", fontsize=10)
    return fig


# ---------------------------------------------------------------------------- Fig. 7


def fig_stiffness(core: ImagingCore) -> Figure:
    """Fig. 7: flat-surface k_y, k_z from B and T (and truth), and B − T."""
    profs = _example_runs(core)
    fig = _new(11, 6)
    axs = fig.subplots(2, 2, sharex=True)
    y = _mm(core.grid)
    if not profs:
        fig.text(0.5, 0.5, "no continuum run to show", ha="center")
        return fig
    for i, comp in enumerate(("ky", "kz")):
        ax, ae = axs[i, 0], axs[i, 1]
        for src, ls, col in (("B", "-", "tab:blue"), ("T", "--", "tab:orange"),
                             ("true", ":", "k")):
            key = f"{comp}_{src}"
            rows = [p.channels[key] for p in profs if key in p.channels]
            if not rows:
                continue
            R = np.array(rows)
            for k, row in enumerate(R):
                ax.plot(y, row, ls=ls, color=col, lw=0.8,
                        label=f"k_{comp[1]}{src}, M={nanmean(R):.3g} N/m" if k == 0 else None)
        if all(f"{comp}_T" in p.channels and f"{comp}_B" in p.channels for p in profs):
            E = np.array([p.channels[f"{comp}_B"] - p.channels[f"{comp}_T"] for p in profs])
            for k, row in enumerate(E):
                ae.plot(y, row, color="tab:purple", lw=0.8, label=(
                    f"k_{comp[1]}B − k_{comp[1]}T, MSTD={mstd(E):.2g}, "
                    f"Err={nanmean(np.abs(E)):.2g} N/m" if k == 0 else None))
        sigma_band(ax, y, profs, f"{comp}_B", "tab:blue")
        ax.set_ylabel(f"k_{comp[1]} [N/m]")
        ae.set_ylabel(f"error k_{comp[1]} [N/m]")
        for a in (ax, ae):
            _nodule_lines(a, core)
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
    for a in axs[-1]:
        a.set_xlabel("y_t [mm]")
    fig.suptitle(f"Flat-surface stiffness k = −F_t/d, scenario {profs[0].run.scenario}",
                 fontsize=10)
    return fig


# ---------------------------------------------------------------------------- Fig. 8


def _band(ax, y, R, color, label, scale=1.0):
    R = np.atleast_2d(np.asarray(R, float)) * scale
    m = nanmean(R, axis=0)
    ax.plot(y, m, color=color, lw=1.2, label=label)
    if R.shape[0] >= 2:
        with np.errstate(invalid="ignore"):
            sd = np.nanstd(R, axis=0, ddof=1)
        ax.fill_between(y, m - sd, m + sd, color=color, alpha=0.2, lw=0)


def fig_error_analysis(core: ImagingCore) -> Figure:
    """Fig. 8: indentation and k_z per scenario, k* and e per pair, rigid probe."""
    fig = _new(12, 10)
    axs = fig.subplots(3, 2, sharex=True)
    y = _mm(core.grid)
    pi = _focus_pass(core)
    runs = [p for p in core.runs if p.used and p.pass_index == pi]
    cont = [p for p in runs if p.run.probe == "continuum"]
    scen = list(dict.fromkeys(p.run.scenario for p in cont))
    for i, sc in enumerate(scen):
        pr = [p for p in cont if p.run.scenario == sc]
        c = _color(sc, i)
        _band(axs[0, 0], y, [p.channels["d"] for p in pr], c, f"d_B {sc}", 1e3)
        if all("d_true" in p.channels for p in pr):
            axs[0, 0].plot(y, _mm(nanmean(np.array([p.channels["d_true"] for p in pr]), 0)),
                           color=c, ls=":", lw=1)
        if all("kz_B" in p.channels for p in pr):
            R = np.array([p.channels["kz_B"] for p in pr])
            _band(axs[0, 1], y, R, c, f"k_zB {sc} (MSTD {mstd(R):.2g})")
            sigma_band_of_mean(axs[0, 1], y, pr, "kz_B", c)
    axs[0, 0].set_ylabel("indentation d [mm]")
    axs[0, 1].set_ylabel("flat k_z [N/m]")
    pairs = [p for p in core.pairs if p.pass_index == pi and p.name != core.settings.experiment.rigid_scenario]
    for i, p in enumerate(pairs):
        c = _color(p.name, i)
        if "kz_star_B" in p.channels:
            R = p.channels["kz_star_B"]
            _band(axs[1, 0], y, R, c, f"k*_zB {p.name} (MSTD {mstd(R):.2g})")
            sigma_band_of_rows(axs[1, 0], y, p.channels, "kz_star_B", c)
        if "e_B" in p.channels:
            R = p.channels["e_B"]
            _band(axs[1, 1], y, R, c, f"e_B {p.name} (MSTD {1e3 * mstd(R):.2g} mm)", 1e3)
    tr_k = [p.channels["kz_true"] for p in pairs if "kz_true" in p.channels]
    if tr_k:
        axs[1, 0].plot(y, nanmean(np.concatenate(tr_k), 0), "k:", lw=1,
                       label="truth (k* of the true loads)")
    tr_e = [p.channels["surface_true"] for p in pairs if "surface_true" in p.channels]
    if tr_e:
        axs[1, 1].plot(y, _mm(nanmean(np.concatenate(tr_e), 0)), "k:", lw=1, label="truth")
    axs[1, 0].set_ylabel("k*_z [N/m]")
    axs[1, 1].set_ylabel("surface depth e [mm]")
    rig = [p for p in runs if p.run.probe == "rigid"]
    for i, p in enumerate(rig):
        if "kz_T" in p.channels:
            axs[2, 0].plot(y, p.channels["kz_T"], lw=0.6, color=f"C{i % 10}", alpha=0.6,
                           label=f"k_zR d={1e3 * (p.run.indentation or math.nan):.2g} mm"
                           if p.run.repeat == 1 else None)
    rp = [p for p in core.pairs if p.pass_index == pi and p.name == core.settings.experiment.rigid_scenario]
    for p in rp:
        if "kz_star_T" in p.channels:
            R = p.channels["kz_star_T"]
            _band(axs[2, 0], y, R, "tab:red", f"k*_zR (MSTD {mstd(R):.2g})")
        if "e_T" in p.channels:
            R = p.channels["e_T"]
            _band(axs[2, 1], y, R, "tab:red", f"e_R (MSTD {1e3 * mstd(R):.2g} mm)", 1e3)
            if "surface_true" in p.channels:
                axs[2, 1].plot(y, _mm(nanmean(p.channels["surface_true"], 0)), "k:", lw=1,
                               label="truth")
    if not rig:
        axs[2, 0].text(0.5, 0.5, "no rigid-probe runs", ha="center", transform=axs[2, 0].transAxes)
    axs[2, 0].set_ylabel("rigid probe k_z [N/m]")
    axs[2, 1].set_ylabel("rigid probe e [mm]")
    for a in axs.flat:
        _nodule_lines(a, core)
        a.grid(alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7)
    for a in axs[-1]:
        a.set_xlabel("y_t [mm]")
    fig.suptitle(f"Error analysis, pass x = {1e3 * core.maps.x[pi]:.1f} mm"
                 if len(core.maps.x) else "Error analysis", fontsize=10)
    return fig


# ---------------------------------------------------------------------------- maps


#: the columns of the maps figure: (source, colour group, title in words); a group
#: (a probe's estimates and its truth) shares one colour scale per quantity
_MAP_COLUMNS = (("B", "continuum", "continuum probe,\nfrom the base sensor (B)"),
                ("T", "continuum", "continuum probe,\nfrom its tip sensor (T, reference)"),
                ("true", "continuum", "continuum runs,\nsimulator truth"),
                ("R", "rigid", "rigid probe (R)"),
                ("R_true", "rigid", "rigid-probe runs,\nsimulator truth"))
_MAP_ROWS = (("kz", "k_z, into the tissue", "N/m", 1.0),
             ("ky", "k_y, along the slide", "N/m", 1.0),
             ("e", "e, surface depth", "mm", 1e3))


def _map_name(q: str, col: str) -> str:
    return f"{q}_{col}"


def fig_maps(core: ImagingCore) -> Figure:
    """Maps over (x_t, y_t): k_z, k_y and the surface e (rows) of the continuum probe
    (B, and T where present), its truth, the rigid probe and its truth (columns); a
    probe's estimates and its truth share one colour scale per row, so an offset
    between them shows. True nodule: red ring; detected: magenta cross and extent."""
    v = core.maps.values

    def usable(n):
        return n in v and np.isfinite(v[n]).any()

    cols = [c for c in _MAP_COLUMNS if any(usable(_map_name(q, c[0])) for q, *_ in _MAP_ROWS)]
    rows = [r for r in _MAP_ROWS if any(usable(_map_name(r[0], c[0])) for c in cols)]
    fig = _new(3.0 * max(1, len(cols)) + 1.0, 1.2 + 2.3 * max(1, len(rows)))
    if not cols or not rows:
        fig.text(0.5, 0.5, "no maps", ha="center")
        return fig
    axs = fig.subplots(len(rows), len(cols), squeeze=False, sharex=True, sharey=True)
    xe = _mm(cell_edges(core.maps.x, 4e-3))
    ye = _mm(cell_edges(core.maps.y, core.settings.grid.step))
    n = core.nodule
    from matplotlib.patches import Rectangle

    groups = list(dict.fromkeys(c[1] for c in cols))
    for i, (q, qlabel, unit, scale) in enumerate(rows):
        for g in groups:
            gcols = [j for j, c in enumerate(cols) if c[1] == g]
            arrs = [scale * v[_map_name(q, cols[j][0])] for j in gcols
                    if usable(_map_name(q, cols[j][0]))]
            fin = np.concatenate([a[np.isfinite(a)] for a in arrs]) if arrs else np.zeros(0)
            lo, hi = np.percentile(fin, [2, 98]) if fin.size else (0.0, 1.0)
            hi = hi if hi > lo else lo + 1.0
            mesh = None
            for j in gcols:
                ax = axs[i, j]
                nm = _map_name(q, cols[j][0])
                if usable(nm):
                    mesh = ax.pcolormesh(ye, xe, np.ma.masked_invalid(scale * v[nm]),
                                         shading="flat", cmap="viridis", vmin=lo, vmax=hi)
                else:
                    ax.text(0.5, 0.5, "no data", ha="center", va="center",
                            transform=ax.transAxes, fontsize=8, color="0.5")
            if mesh is not None:
                fig.colorbar(mesh, ax=[axs[i, j] for j in gcols], label=f"{qlabel} [{unit}]",
                             shrink=0.9, pad=0.01, aspect=15)
        for j, (_src, _g, title) in enumerate(cols):
            ax = axs[i, j]
            if i == 0:
                ax.set_title(title, fontsize=8)
            if j == 0:
                ax.set_ylabel("x_t [mm]", fontsize=8)
            if i == len(rows) - 1:
                ax.set_xlabel("y_t [mm]", fontsize=8)
            ax.tick_params(labelsize=7)
            if n.detected:
                ex = n.extent
                if ex is not None:
                    wx = 1e3 * (ex[0] if ex[0] else 2e-3)
                    ax.add_patch(Rectangle((1e3 * n.centre[1] - 0.5e3 * ex[1],
                                            1e3 * n.centre[0] - wx / 2), 1e3 * ex[1], wx,
                                           fill=False, ec="m", lw=1, zorder=3))
                ax.plot(1e3 * n.centre[1], 1e3 * n.centre[0], "m+", ms=11, mew=2, zorder=4,
                        label="detected nodule")
            if core.true_nodule is not None:  # drawn last and larger: never hidden
                ax.plot(1e3 * core.true_nodule[1], 1e3 * core.true_nodule[0], "o", mfc="none",
                        mec="r", ms=14, mew=1.5, zorder=5, label="true nodule")
    handles, labels = axs[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles[:2], labels[:2], loc="outside lower center", ncol=2, fontsize=8,
                   frameon=False)
    what = (f"nodule found by the {_probe_words(core)} at (x_t, y_t) = "
            f"({1e3 * n.centre[0]:.1f}, {1e3 * n.centre[1]:.1f}) mm" if n.detected
            else "no nodule found")
    fig.suptitle(f"Stiffness (flat surface, k = −F/d) and surface maps over the phantom; {what}."
                 " A probe and its truth share one colour scale per row.", fontsize=9)
    return fig


def _probe_words(core: ImagingCore) -> str:
    m = core.metrics.nodule
    return {"B": "continuum probe (base sensor)", "T": "continuum probe (tip sensor)",
            "R": "rigid probe"}.get(m.probe, "imaging")


# ---------------------------------------------------------------------------- saving

FIGURES: dict[str, Callable[[ImagingCore], Figure]] = {
    "fig4_raw_run": fig_raw_run,
    "fig6_tip_force": fig_tip_force,
    "fig7_stiffness": fig_stiffness,
    "fig8_error_analysis": fig_error_analysis,
    "fig9_surface_3d": fig_surface_3d,
    "fig_maps": fig_maps,
    "fig_coef_map": fig_coef_map,
}


def save_figure(fig: Figure, stem: Path, formats=("png",), dpi: int = 110) -> list[Path]:
    """Save ``fig`` as ``stem.<fmt>`` for each format, each atomically (temp + rename)."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for f in formats:
        path = stem.with_suffix(f".{f}")
        with atomic_output(path, force=True, binary=True) as fh:
            fig.savefig(fh, format=f, dpi=dpi)
        out.append(path)
    return out


def make_figures(core: ImagingCore, out_dir: Path, formats=("png",), dpi: int = 110
                 ) -> tuple[dict[str, list[Path]], list[str]]:
    """Draw and save every figure; a failing figure becomes a warning, not an error.

    Returns
    -------
    (figures, warnings): name -> saved paths; messages for figures that failed.
    """
    import warnings as _w

    figs: dict[str, list[Path]] = {}
    warns: list[str] = []
    for name, fn in FIGURES.items():
        try:
            with _w.catch_warnings():
                _w.simplefilter("ignore", RuntimeWarning)
                _w.simplefilter("ignore", UserWarning)
                fig = fn(core)
                figs[name] = save_figure(fig, Path(out_dir) / name, formats, dpi)
        except Exception as err:
            warns.append(f"figure {name} could not be drawn: {type(err).__name__}: {err}")
    return figs, warns
