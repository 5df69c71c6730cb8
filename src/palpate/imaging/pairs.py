"""Pair stage of the imaging: ``k*`` and the surface ``e`` from runs at different
indentations compared at the same ``y_t`` (docs/model.md §9): scenario pairs, all
continuum scenarios together, and the rigid probe's several indentations.
"""

from __future__ import annotations

import warnings

import numpy as np

from .confidence import star_sigma
from .estimates import indentation_fit, surface_fit
from .settings import ImagingSettings
from .stats import nanmean
from .types import ALL_SCENARIOS, PairProfile, RunProfile, Source

__all__ = ["fit_runs", "pair_profiles", "far_from_median"]


def far_from_median(X: np.ndarray, max_dx: float | None) -> np.ndarray:
    """Runs not compared at a point: ``X`` (K, G) the runs' estimated x_t [m]; True where a
    run lies more than ``max_dx``/2 from the runs' median x_t there, or x_t is NaN
    (``max_dx`` None: only the NaN)."""
    if max_dx is None:
        return np.zeros(X.shape, bool)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return ~(np.abs(X - np.nanmedian(X, 0)) <= 0.5 * max_dx)


def _match_repeats(a: list[RunProfile], b: list[RunProfile]):
    ra = {p.run.repeat: p for p in a}
    rb = {p.run.repeat: p for p in b}
    common = sorted(set(ra) & set(rb))
    if common:
        return [(ra[r], rb[r]) for r in common]
    return [(pa, pb) for pa in a for pb in b]


def fit_runs(group: list[RunProfile], s: ImagingSettings,
             sources: tuple[Source, ...] = (Source.B, Source.T)) -> dict[str, np.ndarray]:
    """k*, e of K >= 2 runs at different indentations, sampled at the same y_t.

    For K = 2 this is docs/model.md §9's pair formula exactly (:func:`indentation_fit`);
    for more runs the least-squares line through all of them. The truth gets the same
    fit applied to the true loads and contact points. With ``settings.stiffness.pair_max_dx`` a
    run whose estimated x_t lies more than half of it from the group's median x_t is
    left out at that point (two runs: compared only where |Δx_t| <= pair_max_dx);
    ``x`` is the mean x_t of the runs compared at each point.
    """
    out: dict[str, np.ndarray] = {}
    # compare the runs only where their tips were close in x_t too: over a nodule the
    # scenarios are pushed sideways differently, and would compare different tissue
    far = np.zeros((len(group), len(group[0].channels["d"])), bool)
    if all("x" in g.channels for g in group):
        X = np.stack([g.channels["x"] for g in group])
        if s.stiffness.pair_max_dx is not None:
            far = far_from_median(X, s.stiffness.pair_max_dx)
        out["x"] = nanmean(np.where(far, np.nan, X), 0)

    def stack(name: str) -> np.ndarray:
        return np.where(far, np.nan, np.stack([g.channels[name] for g in group]))

    D = stack("d")
    fin = np.isfinite(D)
    out["dd"] = np.where(fin.any(0), np.where(fin, D, -np.inf).max(0)
                         - np.where(fin, D, np.inf).min(0), np.nan)
    for src in sources:
        if not all(src.key("fz") in g.channels for g in group):
            continue
        F = np.stack([stack(src.key("fx")), stack(src.key("fy")), stack(src.key("fz"))], -1)
        ky, kz, _ = indentation_fit(F, D, s.stiffness.min_delta_indentation)
        out[src.key("ky_star")], out[src.key("kz_star")] = ky, kz
        out[src.key("e")] = surface_fit(F[..., 2], D, s.stiffness.surface_exponent, s.stiffness.min_delta_indentation)
    out.update(star_sigma(group, out, s.stiffness.surface_exponent))
    # truth of k*: the same fit on the true loads and contact points (the twin's
    # true_kz is the flat-surface secant -F/d, not a two-run k*)
    if all(k in g.channels for g in group for k in ("fy_true", "fz_true", "d_true")):
        Ft = np.stack([stack("fx_true"), stack("fy_true"), stack("fz_true")], -1)
        Dt = stack("d_true")
        out["ky_true"], out["kz_true"], _ = indentation_fit(Ft, Dt, s.stiffness.min_delta_indentation)
        # the method's floor: e from ideal sensors (true loads and contact points)
        out["e_ideal"] = surface_fit(Ft[..., 2], Dt, s.stiffness.surface_exponent,
                                     s.stiffness.min_delta_indentation)
    if all("surface_true" in g.channels for g in group):
        out["surface_true"] = nanmean(stack("surface_true"), 0)
    return out


def _stack_fits(fits: list[dict[str, np.ndarray]], G: int) -> dict[str, np.ndarray]:
    keys = set.intersection(*(set(f) for f in fits)) if fits else set()
    return {k: np.array([f[k] for f in fits], float).reshape(len(fits), G) for k in keys}


def pair_profiles(runs: list[RunProfile], s: ImagingSettings, G: int, n_pass: int,
                   passes: np.ndarray, warnings: list[str]) -> list[PairProfile]:
    out: list[PairProfile] = []
    cont = [r for r in runs if r.used and r.run.probe == "continuum"]
    for (A, B) in s.stiffness.pairs:
        name = f"{A}-{B}"
        for pi in range(n_pass):
            ra = [r for r in cont if r.run.scenario == A and r.pass_index == pi]
            rb = [r for r in cont if r.run.scenario == B and r.pass_index == pi]
            if not ra or not rb:
                if ra or rb:
                    miss = B if ra else A
                    warnings.append(f"pair {name} at x = {1e3 * passes[pi]:.1f} mm: no usable "
                                    f"run of scenario {miss}; no k* from this pair")
                continue
            matched = _match_repeats(ra, rb)
            arr = _stack_fits([fit_runs([a, b], s) for a, b in matched], G)
            notes: list[str] = []
            fin = np.isfinite(arr["dd"])
            small = fin & (np.abs(arr["dd"]) < s.stiffness.min_delta_indentation)
            if fin.any() and small.sum() > 0.5 * fin.sum():
                med = float(np.nanmedian(np.abs(arr["dd"])))
                msg = (f"pair {name} at x = {1e3 * passes[pi]:.1f} mm: the two scenarios' "
                       f"indentations are nearly equal (median |d_A − d_B| = {1e3 * med:.3f} mm "
                       f"< {1e3 * s.stiffness.min_delta_indentation:.3f} mm at {small.sum()} of "
                       f"{fin.sum()} points): k* and e undefined there")
                warnings.append(msg)
                notes.append(msg)
            members = [(a.run.name, b.run.name) for a, b in matched]
            out.append(PairProfile(name, pi, float(passes[pi]), members, arr, notes))
    # all continuum scenarios together: one least-squares fit per repeat
    scen = list(dict.fromkeys(r.run.scenario for r in cont))
    if s.stiffness.combine_scenarios and len(scen) >= 3:
        for pi in range(n_pass):
            by_rep: dict[int, dict[str, RunProfile]] = {}
            for r in cont:
                if r.pass_index == pi:
                    by_rep.setdefault(r.run.repeat, {})[r.run.scenario] = r
            groups = [list(g.values()) for _, g in sorted(by_rep.items()) if len(g) >= 3]
            if groups:
                arr = _stack_fits([fit_runs(g, s) for g in groups], G)
                out.append(PairProfile(ALL_SCENARIOS, pi, float(passes[pi]),
                                       [tuple(r.run.name for r in g) for g in groups], arr, []))
    # rigid probe: several indentations of the same pass and repeat
    rig = [r for r in runs if r.used and r.run.probe == "rigid"]
    for pi in range(n_pass):
        rp = [r for r in rig if r.pass_index == pi]
        if not rp:
            continue
        by_rep: dict[int, list[RunProfile]] = {}
        for r in rp:
            by_rep.setdefault(r.run.repeat, []).append(r)
        groups = [g for _, g in sorted(by_rep.items()) if len(g) >= 2]
        if not groups:
            warnings.append(f"rigid probe at x = {1e3 * passes[pi]:.1f} mm: fewer than two "
                            "indentations per repeat; no k* for the rigid probe")
            continue
        arr = _stack_fits([fit_runs(g, s, (Source.T,)) for g in groups], G)
        out.append(PairProfile(s.experiment.rigid_scenario, pi, float(passes[pi]),
                               [tuple(g.run.name for g in grp) for grp in groups], arr, []))
    return out
