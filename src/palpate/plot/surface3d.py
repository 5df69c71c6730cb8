"""Fig. 9 counterpart: the estimated surface in 3D, coloured by stiffness (paper §III).

One ribbon per pass lane, each drawn only where it has a value: a cell without a value
is a grey floor, never a colour, and the legend says why it has none. Over the nodule
the continuum tips of the scenarios are pushed sideways by different amounts (2.5–5 mm
apart in x_t on the demo twin), so no two runs touched the same tissue there and k* and
e are undefined (``stiffness.pair_max_dx``, :func:`palpate.imaging.pairs.far_from_median`):
that is missing data, not a value to draw.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..imaging import ImagingCore
from ..imaging.pairs import far_from_median

__all__ = ["fig_surface_3d", "lane_maps", "tips_apart"]

#: ribbon width as a fraction of the lane spacing, and for one lane [m]
_RIBBON_FRACTION = 0.5
_RIBBON_ONE = 2e-3


def _mm(a):
    return 1e3 * np.asarray(a, float)


def lane_maps(core: ImagingCore):
    """The maps with one row per pass lane (not binned by the tip's own x_t): over the
    nodule the continuum tip slides sideways, so a tip-following bin there holds fewer than
    ``maps.min_runs`` runs and is blank; along its lane every run has a value."""
    from ..imaging.maps import build_maps

    s = core.settings
    if not s.maps.follow_tip or not len(core.passes):
        return core.maps
    keys = {f"{q}_{src}" for q in ("e", "ky_star", "kz_star", "ky", "kz", "d") for src in ("B", "T", "R")}
    flat = s.model_copy(update={"maps": s.maps.model_copy(update={"follow_tip": False})})
    return build_maps(core.runs, core.pairs, core.passes, core.grid, flat, only=keys)


def tips_apart(core: ImagingCore) -> np.ndarray:
    """(P, G) bool, per pass lane and y_t cell: True where, in every repeat, fewer than two
    continuum scenarios' tips lie within ``stiffness.pair_max_dx``/2 of their median x_t, so the
    pair stage has no same-point comparison there (its mask, not a lack of samples)."""
    P, G = len(core.passes), len(core.grid)
    out = np.zeros((P, G), bool)
    max_dx = core.settings.stiffness.pair_max_dx
    if max_dx is None or not G:
        return out
    cont = [r for r in core.runs if r.used and r.run.probe == "continuum" and "x" in r.channels]
    for pi in range(P):
        reps: dict[int, list] = {}
        for r in cont:
            if r.pass_index == pi:
                reps.setdefault(r.run.repeat, []).append(r.channels["x"])
        close = [(~far_from_median(np.stack(xs), max_dx)).sum(0) >= 2 for xs in reps.values() if len(xs) >= 2]
        if close:
            out[pi] = ~np.any(close, axis=0)
    return out


def _surface_sets(maps):
    v = maps.values
    sets = []
    for src, lab in (("B", "continuum, base sensor (B)"), ("T", "continuum, tip sensor (T)"),
                     ("R", "rigid probe (R)")):
        e = v.get(f"e_{src}")
        ky, kz = v.get(f"ky_star_{src}"), v.get(f"kz_star_{src}")
        star = True
        if e is None or not np.isfinite(e).any():
            if src == "R":
                continue
            d = v.get("d_B")
            ky, kz = v.get(f"ky_{src}"), v.get(f"kz_{src}")
            star = False
            if d is None or kz is None:
                continue
            e = d  # no pairs: show the probe's indentation, flat-surface k
        if kz is None or not np.isfinite(kz).any():
            continue
        sets.append((src, lab, e, ky, kz, star))
    return sets


def _runs_of(mask: np.ndarray) -> list[slice]:
    """The contiguous stretches of True in a 1-D mask."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(int)))
    return [slice(a, b) for a, b in zip(d[::2], d[1::2])]


def _lane_polys(xr: float, half: float, y: np.ndarray, z: np.ndarray, has: np.ndarray,
                step: float) -> tuple[list[np.ndarray], list[int]]:
    """Quads of one lane's ribbon [xr ± half] (mm): between neighbouring cells that both have
    a value (heights z there), a flat tile for a cell alone. Returns the quads and the cell
    each takes its colour from."""
    polys, cells = [], []
    for sl in _runs_of(has):
        idx = np.arange(sl.start, sl.stop)
        if len(idx) == 1:
            i = idx[0]
            ya, yb = y[i] - step / 2, y[i] + step / 2
            polys.append(np.array([[xr - half, ya, z[i]], [xr + half, ya, z[i]],
                                   [xr + half, yb, z[i]], [xr - half, yb, z[i]]]))
            cells.append(i)
            continue
        for i, k in zip(idx[:-1], idx[1:]):
            polys.append(np.array([[xr - half, y[i], z[i]], [xr + half, y[i], z[i]],
                                   [xr + half, y[k], z[k]], [xr - half, y[k], z[k]]]))
            cells.append(i)
    return polys, cells


def _floor_polys(xr: float, half: float, y: np.ndarray, gap: np.ndarray, floor: float,
                 step: float) -> list[np.ndarray]:
    """Flat quads at height ``floor`` under each stretch of cells without a value."""
    out = []
    for sl in _runs_of(gap):
        ya, yb = y[sl.start] - step / 2, y[sl.stop - 1] + step / 2
        out.append(np.array([[xr - half, ya, floor], [xr + half, ya, floor],
                             [xr + half, yb, floor], [xr - half, yb, floor]]))
    return out


def fig_surface_3d(core: ImagingCore) -> Figure:
    """Fig. 9: the surface (height above the plane = −e) coloured by k_y and k_z, one ribbon
    per pass lane (:func:`lane_maps`); cells without a value a grey floor (legend: why);
    the true nodule centre as a red pin (legend)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.ticker import MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    maps = lane_maps(core)
    sets = _surface_sets(maps)
    fig = Figure(figsize=(4.2 * max(1, len(sets)), 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    if not sets:
        fig.text(0.5, 0.5, "no surface/stiffness maps to show", ha="center")
        return fig
    x, y = np.asarray(maps.x, float), _mm(maps.y)
    step = float(np.median(np.diff(y))) if len(y) > 1 else 1.0
    spacing = float(np.median(np.diff(np.sort(x)))) if len(x) > 1 else 0.0
    half = 0.5 * (_RIBBON_FRACTION * spacing if spacing > 0 else _RIBBON_ONE)
    apart = tips_apart(core) if len(x) == len(core.passes) else np.zeros((len(x), len(y)), bool)
    cmap = colormaps["viridis"]
    gaps = {"apart": 0, "other": 0}
    s = core.settings
    for j, (src, lab, e, ky, kz, star) in enumerate(sets):
        kinds = (("k*_y", "two-run k*"), ("k*_z", "two-run k*")) if star else (
            ("k_y", "flat-surface k"), ("k_z", "flat-surface k"))
        for i, (k, (kname, kword)) in enumerate(zip((ky, kz), kinds, strict=True)):
            ax = fig.add_subplot(2, len(sets), i * len(sets) + j + 1, projection="3d")
            if k is None:
                continue
            Z, K = -_mm(e), np.asarray(k, float)
            has = np.isfinite(Z) & np.isfinite(K)
            if not has.any():
                continue
            lo, hi = np.nanpercentile(K[has], [2, 98])
            norm = Normalize(lo, hi if hi > lo else lo + 1)
            zf = Z[has]  # at least 1 mm of height range, so mm-sized bumps read as bumps
            zc, zr = 0.5 * (zf.max() + zf.min()), max(0.5, 0.6 * (zf.max() - zf.min()))
            floor = zc - zr
            polys, colors = [], []
            for r in range(len(x)):
                xr = 1e3 * x[r]
                q, cells = _lane_polys(xr, 1e3 * half, y, Z[r], has[r], step)
                polys += q
                colors += list(cmap(norm(K[r, cells])))  # one call per lane, not per cell
                lane = np.isfinite(K[r]) | np.isfinite(Z[r])
                gap = np.zeros(len(y), bool)
                if lane.any():  # inside the lane's scanned range only
                    a, b = np.flatnonzero(lane)[[0, -1]]
                    gap[a:b + 1] = ~has[r, a:b + 1]
                q = _floor_polys(xr, 1e3 * half, y, gap, floor, step)
                polys += q
                colors += [(0.75, 0.75, 0.75, 1.0)] * len(q)
                if src != "R":
                    gaps["apart"] += int((gap & apart[r]).sum())
                    gaps["other"] += int((gap & ~apart[r]).sum())
                else:
                    gaps["other"] += int(gap.sum())
            # one collection: mplot3d depth-sorts polygons within a collection, not across them
            ax.add_collection3d(Poly3DCollection(polys, facecolors=colors, edgecolors="none",
                                                 linewidths=0, antialiased=False), autolim=False)
            ax.set_xlim(1e3 * (x.min() - half), 1e3 * (x.max() + half))
            ax.set_ylim(y[0] - step / 2, y[-1] + step / 2)
            ax.set_zlim(zc - zr, zc + zr)
            if core.true_nodule is not None:  # a pin from the floor to above the surface
                nx, ny = 1e3 * core.true_nodule[0], 1e3 * core.true_nodule[1]
                ax.plot([nx, nx], [ny, ny], [zc - zr, zc + zr], color="r", linewidth=1, zorder=10)
                ax.scatter([nx], [ny], [zc + zr], color="r", s=30, marker="o", depthshade=False, zorder=11)
            ax.set_box_aspect((1.0, 2.5, 0.7), zoom=0.85)  # room for the x_t label
            ax.zaxis.set_major_locator(MaxNLocator(4))
            ax.xaxis.set_major_locator(MaxNLocator(3))
            ax.yaxis.set_major_locator(MaxNLocator(4))
            ax.view_init(elev=30, azim=-55)
            ax.set_xlabel("x_t [mm]", fontsize=7, labelpad=2)
            ax.set_ylabel("y_t [mm]", fontsize=7)
            ax.set_zlabel("height [mm]", fontsize=7)
            ax.tick_params(labelsize=6)
            ax.set_title(f"{lab}\nheight: −e; colour: {kname} [N/m]", fontsize=8)
            # horizontal, under the axes: not to be read as the vertical height axis
            fig.colorbar(ScalarMappable(norm, cmap), ax=ax, orientation="horizontal",
                         shrink=0.7, pad=0.02, aspect=30,
                         label=f"colour: {kname} [N/m] ({kword})")
    fig.suptitle("Surface profile (vertical axis: height above the plane, −e, in mm) "
                 "coloured by stiffness (colour bars under each panel), one ribbon per pass lane",
                 fontsize=10)
    handles = []
    if core.true_nodule is not None:
        handles.append(Line2D([], [], color="r", marker="o", linestyle="-", linewidth=1, markersize=6,
                              label="true nodule centre (manifest), a pin through the surface"))
    n_gap = gaps["apart"] + gaps["other"]
    if n_gap:
        why = []
        if gaps["apart"]:
            why.append(f"{100 * gaps['apart'] / n_gap:.0f} % of them: the scenarios' tips were more than "
                       f"{1e3 * s.stiffness.pair_max_dx:g} mm apart in x_t (pushed sideways over the nodule),\n"
                       "so no two runs touched the same point (setting stiffness.pair_max_dx)")
        if gaps["other"]:
            why.append(f"{100 * gaps['other'] / n_gap:.0f} % of them: the runs' indentations differ by less "
                       f"than {1e3 * s.stiffness.min_delta_indentation:g} mm (stiffness.min_delta_indentation), "
                       "or no sample there")
        handles.append(Patch(color="0.75", label="no value there (grey floor; not drawn as a surface):\n"
                             + ";\n".join(why)))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8, frameon=False)
    return fig
