"""Map stage of the imaging: profiles and pairs combined into maps over (x_t, y_t),
one row per pass, with the standard error of each value (paper §III, Fig. 9).
"""

from __future__ import annotations

import math

import numpy as np

from .settings import ImagingSettings
from .stats import mstd, nanmean
from .types import ALL_SCENARIOS, Maps, PairProfile, RunProfile, Source, sem_key

__all__ = ["combine_profiles", "build_maps", "truth_maps"]


def _rigid_truth(quantity: str) -> str:
    """Name of the truth map that goes with the rigid probe's ``quantity`` map."""
    return Source.TRUE.key(Source.R.key(quantity))


def combine_profiles(items: list[tuple[int | np.ndarray, str, np.ndarray]], P: int, G: int,
                     weights: dict | None = None, min_runs: int = 1
                     ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Map of profiles grouped by map row and by group (scenario, indentation...).

    Each item is ``(row, group, values)``: ``row`` is the map row of the whole profile
    (an int: its pass), or one row per point (an int array shaped like ``values``, -1
    for none: the x_t bin of each sample when the map follows the tip).

    Within a group the repeats are averaged; the groups of a pass are combined with
    inverse-variance weights ``w = R / MSTD²`` (MSTD of the group's repeats), so a noisy
    scenario (a shallow, ill-conditioned one) does not swamp the good ones. Groups
    without repeats get equal weights. ``weights`` reuses the weights of another map
    (the truth is combined like the estimate it is compared with). A cell with fewer
    than ``min_runs`` finite profiles is NaN (a tip-following map's sparse cells, which
    one wandering run alone would fill).

    Returns
    -------
    mean (P, G), sem (P, G) standard error of the mean map, weights {(pass, group): w}
    """
    mean = np.full((P, G), np.nan)
    sem = np.full((P, G), np.nan)
    used: dict = {}
    # rows per point: a group's noise (MSTD of its repeats) is taken over all its points,
    # not per bin, where a bin may hold a few points of one repeat only
    per_point = any(isinstance(p, np.ndarray) for p, _, _ in items)
    gv_all: dict[str, float] = {}
    if per_point:
        whole: dict[str, list[np.ndarray]] = {}
        for _, key, a in items:
            whole.setdefault(key, []).append(np.atleast_2d(np.asarray(a, float)))
        for key, rows in whole.items():
            st = np.concatenate(rows, 0)
            ms = mstd(st) if st.shape[0] >= 2 else math.nan
            gv_all[key] = ms**2 / st.shape[0] if math.isfinite(ms) and ms > 0 else math.nan
    for pi in range(P):
        groups: dict[str, list[np.ndarray]] = {}
        for p, key, a in items:
            a = np.atleast_2d(np.asarray(a, float))
            if isinstance(p, np.ndarray):
                sel = np.broadcast_to(np.atleast_2d(p), a.shape) == pi
                if not (sel & np.isfinite(a)).any():
                    continue
                groups.setdefault(key, []).append(np.where(sel, a, np.nan))
            elif p == pi:
                groups.setdefault(key, []).append(a)
        if not groups:
            continue
        gm, gv, w = {}, {}, {}
        for key, rows in groups.items():
            st = np.concatenate(rows, 0)
            gm[key] = nanmean(st, axis=0)
            if per_point:
                # the repeats at each point: the group's variance over its points scaled
                # to the number of runs present there is approximated by the whole-map one
                gv[key] = gv_all[key]
                continue
            ms = mstd(st) if st.shape[0] >= 2 else math.nan
            gv[key] = ms**2 / st.shape[0] if math.isfinite(ms) and ms > 0 else math.nan
        if weights is not None:
            w = {k: weights.get((pi, k), 1.0) for k in groups}
        elif all(math.isfinite(v) for v in gv.values()):
            w = {k: 1.0 / gv[k] for k in groups}
        else:
            w = {k: 1.0 for k in groups}
        num = np.zeros(G)
        den = np.zeros(G)
        var = np.zeros(G)
        runs_here = sum(np.isfinite(np.concatenate(rows, 0)).sum(0) for rows in groups.values())
        for key in groups:
            m = np.isfinite(gm[key])
            num += np.where(m, w[key] * gm[key], 0.0)
            den += np.where(m, w[key], 0.0)
            var += np.where(m, w[key] ** 2 * (gv[key] if math.isfinite(gv[key]) else np.nan), 0)
        ok = (den > 0) & (runs_here >= min_runs)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean[pi] = np.where(ok, num / den, np.nan)
            sem[pi] = np.where(ok, np.sqrt(var) / den, np.nan)
        used.update({(pi, k): w[k] for k in groups})
    return mean, sem, used


def x_bins(passes: np.ndarray, xs: list[np.ndarray], step: float | None
           ) -> tuple[np.ndarray, float]:
    """Centres of the x_t bins of a tip-following map, and their width.

    The bins are centred on the pass lines and spaced by ``step`` (None: the lines'
    spacing, 4 mm with one line), extended to cover every finite x_t in ``xs``.
    """
    passes = np.asarray(passes, float)
    if step is None:
        d = np.diff(np.sort(passes))
        d = d[d > 1e-6]
        step = float(np.median(d)) if d.size else 4e-3
    x0 = float(passes[0]) if passes.size else 0.0
    allx = np.concatenate([np.ravel(x)[np.isfinite(np.ravel(x))] for x in xs] or [np.zeros(0)])
    lo = min(int(np.floor((allx.min() - x0) / step + 0.5)), 0) if allx.size else 0
    hi = max(int(np.floor((allx.max() - x0) / step + 0.5)),
             int(round((passes[-1] - x0) / step)) if passes.size else 0) if allx.size else 0
    return x0 + step * np.arange(lo, hi + 1), step


def _bin_of(x: np.ndarray, centres: np.ndarray, step: float) -> np.ndarray:
    """Bin index of each x_t (-1 where x_t is not finite)."""
    x = np.asarray(x, float)
    idx = np.floor((x - centres[0]) / step + 0.5)
    ok = np.isfinite(idx) & (idx >= 0) & (idx < len(centres))
    return np.where(ok, np.where(ok, idx, 0), -1).astype(int)


def build_maps(runs: list[RunProfile], pairs: list[PairProfile], passes: np.ndarray,
               grid: np.ndarray, s: ImagingSettings, only: set[str] | None = None) -> Maps:
    """Maps over (x_t, y_t) of the runs' and pairs' channels (see :class:`Maps`).

    With ``settings.maps.follow_tip`` each grid point lands in the x_t bin of its own
    estimated contact point (the pairs: the mean of their runs'), so a tip pushed
    sideways maps where it went; otherwise each profile is one row, its pass.
    A bin that no sample reached is a row of NaN. ``only``: build just these maps.
    """
    G = len(grid)
    vals: dict[str, np.ndarray] = {}
    cont = [r for r in runs if r.used and r.run.probe == "continuum"]
    rig = [r for r in runs if r.used and r.run.probe == "rigid"]
    wts: dict[str, dict] = {}
    follow = s.maps.follow_tip and any("x" in r.channels for r in runs if r.used)
    if follow:
        centres, step = x_bins(passes, [r.channels["x"] for r in runs
                                        if r.used and "x" in r.channels], s.maps.x_step)
        P = len(centres)

        def row_of(prof, x_name="x"):
            return _bin_of(prof.channels[x_name], centres, step)
    else:
        P = len(passes)

        def row_of(prof, x_name="x"):
            return prof.pass_index

    def put(name, items, like=None):
        if only is not None and name not in only:
            return
        if items:
            m, se, w = combine_profiles(items, P, G, wts.get(like) if like else None,
                                        s.maps.min_runs if follow else 1)
            vals[name], vals[sem_key(name)] = m, se
            wts[name] = w

    def ritems(rr, chn):
        # group by scenario (continuum) or by set indentation (rigid probe)
        return [(row_of(r), r.run.scenario if r.run.probe == "continuum"
                 else f"{r.run.indentation}", r.channels[chn]) for r in rr if chn in r.channels]

    B, T, TRUE = Source.B, Source.T, Source.TRUE
    for chn in (B.key("kz"), B.key("ky"), T.key("kz"), T.key("ky")):
        put(chn, ritems(cont, chn))
    put(B.key("d"), ritems(cont, "d"), like=B.key("kz"))
    for q in ("kz", "ky"):
        put(TRUE.key(q), ritems(cont, TRUE.key(q)), like=B.key(q))
    put("surface_true", ritems(cont, "surface_true"), like=B.key("kz"))
    # the rigid probe's loads come from its sensor (channels _T), its maps are _R
    for q in ("kz", "ky"):
        put(Source.R.key(q), ritems(rig, T.key(q)))
    for chn, nm, like in ((TRUE.key("kz"), _rigid_truth("kz"), Source.R.key("kz")),
                          (TRUE.key("ky"), _rigid_truth("ky"), Source.R.key("ky")),
                          ("surface_true", _rigid_truth("surface"), Source.R.key("kz"))):
        put(nm, ritems(rig, chn), like=like)
    cpairs = [p for p in pairs if p.name not in (s.experiment.rigid_scenario, ALL_SCENARIOS)]
    allfit = [p for p in pairs if p.name == ALL_SCENARIOS]
    if allfit:  # the fit over all scenarios weighs each by its indentation spread
        cpairs = allfit
    rpairs = [p for p in pairs if p.name == s.experiment.rigid_scenario]

    def pitems(pp, chn):
        return [(row_of(p) if "x" in p.channels or not follow else -1, p.name, p.channels[chn])
                for p in pp if chn in p.channels]

    for src in (B, T):
        for q in ("kz_star", "ky_star", "e"):
            put(src.key(q), pitems(cpairs, src.key(q)))
    for chn, nm, like in ((TRUE.key("kz"), TRUE.key("kz_star"), B.key("kz_star")),
                          (TRUE.key("ky"), TRUE.key("ky_star"), B.key("ky_star")),
                          ("surface_true", TRUE.key("e"), B.key("e")),
                          ("e_ideal", "e_ideal", B.key("e"))):
        put(nm, pitems(cpairs, chn), like=like)
    for chn, nm in ((T.key("kz_star"), Source.R.key("kz_star")),
                    (T.key("ky_star"), Source.R.key("ky_star")), (T.key("e"), Source.R.key("e")),
                    (TRUE.key("kz"), _rigid_truth("kz_star")), ("surface_true", _rigid_truth("e"))):
        put(nm, pitems(rpairs, chn))
    if follow:
        # x_t of each bin: the mean x_t of the run samples in it; empty bins dropped
        xs = np.array(centres, float)
        for pi in range(P):
            xx = np.concatenate([r.channels["x"][row_of(r) == pi] for r in runs
                                 if r.used and "x" in r.channels])
            xx = xx[np.isfinite(xx)]
            if xx.size:
                xs[pi] = float(xx.mean())
        # every bin is kept (rows are bin indices); an empty one is NaN
        return Maps(xs, grid, vals, x_bins=np.array(centres, float), x_step=step)
    # x_t of each pass: the mean contact x over its runs (pass_x + c_x)
    xs = np.array(passes, float)
    for pi in range(P):
        xx = [nanmean(r.channels["x"]) for r in runs if r.used and r.pass_index == pi]
        xx = [v for v in xx if math.isfinite(v)]
        if xx:
            xs[pi] = float(np.mean(xx))
    return Maps(xs, grid, vals)


def truth_maps(maps: Maps) -> Maps:
    """The truth maps under the estimate's names, for the ideal-sensor detection."""
    v = maps.values
    ren = {"kz_true": "kz_B", "ky_true": "ky_B", "kz_star_true": "kz_star_B",
           "ky_star_true": "ky_star_B", "e_true": "e_B"}
    return Maps(maps.x, maps.y, {new: v[old] for old, new in ren.items() if old in v})
