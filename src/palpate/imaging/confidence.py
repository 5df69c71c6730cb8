"""Confidence of the imaging: per-sample covariance through smoothing to σ maps.

Hooks (docs/uncertainty.md, "Maps with confidence"):

* :func:`palpate.estimation.stage.run_covariance` — in the estimation stage: the per-sample white covariance of the
  base-estimated (contact, tip load), from the robot's ``[noise]`` table (the imaging
  tares the base sensor, which removes its per-run bias; the pressure offsets remain in
  the estimate but are shared by all samples of a run and are not put in a σ map).
* :func:`smooth_run` — in the per-run stage: the Kalman filter or RTS smoother
  (``smoothing = "kalman" | "rts"``) instead of the moving average, and the variance
  channels ``var_fx_B``, ``var_fy_B``, ``var_fz_B``, ``var_pz``, ``cov_fzpz_B``, ``cov_fypz_B`` of the
  smoothed values (for the moving average: the mean variance over the window / its
  length, white noise).
* :func:`add_sigma_k` — on the grid: σ of the flat-surface ``k_z``, ``k_y`` per run.
* :func:`star_sigma` — in the k* fit: σ of ``k*_z``, ``k*_y`` and the surface ``e`` of a
  group of runs (the least-squares line of F over d; for two runs the pair formula).
* :func:`sigma_maps` — σ maps beside the ``kz_B``, ``ky_B``, ``kz_star_B``, ``ky_star_B``,
  ``e_B`` maps: the repeats of a
  scenario averaged (variance / n²), the scenarios combined with inverse-variance weights.
* :func:`detection_scatter` — the per-point scatter the nodule detection judges the peak
  against: the larger of the repeat scatter (``sem_*``) and the σ map, so that a map of
  single runs (no repeat scatter) still has one, and a lucky agreement of three repeats
  does not make a peak look more significant than the sensors allow.
* :func:`model_significance` — the nodule's significance from the σ map: the height of
  the ``k_z`` peak above the map's median in σ of (peak − median).
"""

from __future__ import annotations

import math

import numpy as np

from ..estimation.types import EstimatedRun
from .settings import ImagingSettings
from .types import RunProfile, Source

__all__ = ["smooth_run", "add_sigma_k", "star_sigma", "sigma_maps",
           "model_significance", "detection_scatter", "VAR_CHANNELS", "sigma_key"]

#: variance channels carried per sample (B = the base-estimated tip load)
VAR_CHANNELS = ("var_fx_B", "var_fy_B", "var_fz_B", "var_pz", "cov_fypz_B", "cov_fzpz_B")
# their (row, col) in the 9x9 output covariance [px py pz fx fy fz mx my mz]
_IDX = {"var_fx_B": (3, 3), "var_fy_B": (4, 4), "var_fz_B": (5, 5), "var_pz": (2, 2),
        "cov_fypz_B": (4, 2), "cov_fzpz_B": (5, 2)}


def sigma_key(name: str) -> str:
    """Name of the σ map that goes with map ``name``."""
    return f"sigma_{name}"


def smooth_run(run: EstimatedRun, sl: slice, keep: np.ndarray, s: ImagingSettings, sm):
    """Smoothed contact (M,3), tip load (M,6) and variance channels of one run's window.

    ``sm`` is the per-run stage's smoother for other channels (used for the moving
    average). Returns None when the run has no covariance.
    """
    if run.cov_B is None or run.load_B is None:
        return None
    cov = np.array(run.cov_B[sl, 0], float, copy=True)
    cov[~keep] = np.nan
    bias = np.array(run.cov_B[sl, 1], float, copy=True)
    if s.smoothing.method in ("kalman", "rts"):
        from types import SimpleNamespace

        from ..filtering.estimates import smooth_estimates

        vals = np.concatenate([run.contact[sl], run.load_B[sl]], axis=1)
        vals[~keep] = np.nan
        u = SimpleNamespace(values=vals, cov=cov + bias, cov_white=cov)  # what the smoother reads
        x, P = smooth_estimates(np.asarray(run.t, float)[sl], u, s.smoothing.method, lag=(s.smoothing.window - 1) / 2)
        P = P - bias  # smooth_estimates adds the bias part back; added once below
        x[~keep] = np.nan
        contact, load = x[:, :3], x[:, 3:]
    else:
        contact, load = sm(run.contact), sm(run.load_B)
        # a moving average of w white samples: the window's mean variance / w
        w = 1 if s.smoothing.method == "none" else max(1, s.smoothing.window - (1 - s.smoothing.window % 2))
        full = np.asarray(run.cov_B[:, 0], float)
        P = sm(full.reshape(full.shape[0], -1)).reshape(cov.shape) / w  # sm slices to the window
    # the offset is shared by the run's samples: no average reduces it
    P = P + bias
    ch = {name: P[:, i, j] for name, (i, j) in _IDX.items()}
    return contact, load, ch


def add_sigma_k(gch: dict[str, np.ndarray], s: ImagingSettings) -> None:
    """σ of the flat-surface k_z, k_y on the grid (``sigma_kz_B``, ``sigma_ky_B``).

    k = −F/d with d = c_z − h: δk = −(δF + k δc_z)/d, so
    var k = (var F + k² var c_z + 2 k cov(F, c_z)) / d² (docs/uncertainty.md).
    """
    if "var_fz_B" not in gch:
        return
    d = gch["d"]
    for q, f in (("kz", "fz"), ("ky", "fy")):
        k = gch.get(Source.B.key(q))
        if k is None:
            continue
        var = gch[f"var_{f}_B"] + k**2 * gch["var_pz"] + 2 * k * gch[f"cov_{f}pz_B"]
        with np.errstate(invalid="ignore", divide="ignore"):
            gch[sigma_key(Source.B.key(q))] = np.sqrt(np.maximum(var, 0.0)) / np.abs(d)


def star_sigma(group: list[RunProfile], fit: dict[str, np.ndarray], exponent: float = 1.0
               ) -> dict[str, np.ndarray]:
    """σ of the k* fit over the runs of ``group``: ``sigma_kz_star_B``, ``sigma_ky_star_B``,
    ``sigma_e_B`` (G,) where the fit and the variance channels are there, else {}.

    The fit is the least-squares line F = a + b d through the K runs, k* = −b:
    δk* = −Σ (d_i − d̄)(δF_i + k* δd_i) / S_dd, so var k* = Σ (d_i − d̄)² (var F_i +
    k*² var d_i + 2 k* cov_i) / S_dd² with S_dd = Σ (d_i − d̄)² (for K = 2:
    (V_1 + V_2) / Δd²); the same with F_y for k*_y. The surface ``e = d̄ − ȳ / b`` of the
    line through ``y_i = (−F_z,i)^(1/n)`` (``exponent`` n, :func:`~.estimates.surface_fit`)
    is linearised in each run's (y_i, d_i), with δy_i = y_i / (n F_i) δF_i:
    ∂e/∂y_i = −1/(K b) + ȳ (d_i − d̄) / (S_dd b²),
    ∂e/∂d_i = 1/K + ȳ ((y_i − ȳ) − 2 b (d_i − d̄)) / (S_dd b²); the runs are independent.
    """
    need = ("var_fz_B", "var_pz", "cov_fzpz_B", "d")
    if not all(n in g.channels for g in group for n in need):
        return {}
    out: dict[str, np.ndarray] = {}
    D = np.stack([g.channels["d"] for g in group])
    dev = D - np.nanmean(D, axis=0)
    sdd = np.nansum(dev**2, axis=0)
    for q, f in (("kz_star", "fz"), ("ky_star", "fy")):
        k = fit.get(Source.B.key(q))
        if k is None or not all(f"var_{f}_B" in g.channels and f"cov_{f}pz_B" in g.channels for g in group):
            continue
        V = np.stack([g.channels[f"var_{f}_B"] + k**2 * g.channels["var_pz"] + 2 * k * g.channels[f"cov_{f}pz_B"]
                      for g in group])
        with np.errstate(invalid="ignore", divide="ignore"):
            var = np.nansum(dev**2 * V, axis=0) / sdd**2
        out[sigma_key(Source.B.key(q))] = np.where(np.isfinite(k), np.sqrt(np.maximum(var, 0.0)), np.nan)
    e = fit.get(Source.B.key("e"))
    fz = Source.B.key("fz")
    if e is not None and all(fz in g.channels for g in group):
        F = np.stack([g.channels[fz] for g in group])
        with np.errstate(invalid="ignore", divide="ignore"):
            y = np.where(F < 0, (-F) ** (1.0 / exponent), np.nan)
            use = np.isfinite(y) & np.isfinite(D)
            K = use.sum(0)
            md = np.where(use, D, 0).sum(0) / K
            my = np.where(use, y, 0).sum(0) / K
            dv = np.where(use, D - md, 0.0)
            s_dd = (dv**2).sum(0)
            b = (dv * np.where(use, y - my, 0.0)).sum(0) / s_dd
            de_dy = -1.0 / (K * b) + my * dv / (s_dd * b**2)
            de_dd = 1.0 / K + my * (np.where(use, y - my, 0.0) - 2 * b * dv) / (s_dd * b**2)
            g = y / (exponent * F)  # dy/dF
            vF = np.stack([gr.channels["var_fz_B"] for gr in group])
            vd = np.stack([gr.channels["var_pz"] for gr in group])
            c = np.stack([gr.channels["cov_fzpz_B"] for gr in group])
            terms = (de_dy * g) ** 2 * vF + de_dd**2 * vd + 2 * de_dy * g * de_dd * c
            var = np.where(use, terms, 0.0).sum(0)
        out[sigma_key(Source.B.key("e"))] = np.where(np.isfinite(e), np.sqrt(np.maximum(var, 0.0)), np.nan)
    return out


def sigma_maps(runs: list[RunProfile], P: int, G: int, pairs=(), rigid_scenario: str = "IV"
               ) -> dict[str, np.ndarray]:
    """σ maps (P, G) of ``kz_B``, ``ky_B`` (and ``kz_star_B``, ``ky_star_B``, ``e_B``) from the σ channels.

    Per pass and scenario the repeats are averaged (variance Σσ²/n² over the repeats
    with a value), the scenarios then combined with inverse-variance weights
    (variance 1/Σ(1/var)). This is the error the input noise alone leaves in the map;
    the repeat scatter (``sem_*``) also holds everything else that differs between runs.
    """
    out: dict[str, np.ndarray] = {}
    cont = [r for r in runs if r.used and r.run.probe == "continuum"]
    for q in ("kz", "ky"):
        name = sigma_key(Source.B.key(q))
        if not any(name in r.channels for r in cont):
            continue
        inv = np.zeros((P, G))
        groups: dict[tuple[int, str], list[np.ndarray]] = {}
        for r in cont:
            if name in r.channels:
                groups.setdefault((r.pass_index, r.run.scenario), []).append(r.channels[name] ** 2)
        for (pi, _sc), rows in groups.items():
            st = np.stack(rows)
            n = np.sum(np.isfinite(st), axis=0)
            with np.errstate(invalid="ignore", divide="ignore"):
                var = np.nansum(st, axis=0) / np.where(n > 0, n, np.nan) ** 2
                inv[pi] += np.where(np.isfinite(var) & (var > 0), 1.0 / var, 0.0)
        with np.errstate(divide="ignore"):
            out[name] = np.where(inv > 0, 1.0 / np.sqrt(inv), np.nan)
    # k*: the fits the map uses (over all scenarios if there is one, else the pairs)
    from .types import ALL_SCENARIOS

    fits = [p for p in pairs if p.name == ALL_SCENARIOS] or [
        p for p in pairs if p.name not in (rigid_scenario, ALL_SCENARIOS)]
    for q in ("kz_star", "ky_star", "e"):
        name = sigma_key(Source.B.key(q))
        cp = [p for p in fits if name in p.channels]
        if not cp:
            continue
        inv = np.zeros((P, G))
        for p in cp:
            st = np.atleast_2d(p.channels[name]) ** 2  # one row per repeat
            n = np.sum(np.isfinite(st), axis=0)
            with np.errstate(invalid="ignore", divide="ignore"):
                var = np.nansum(st, axis=0) / np.where(n > 0, n, np.nan) ** 2
                inv[p.pass_index] += np.where(np.isfinite(var) & (var > 0), 1.0 / var, 0.0)
        with np.errstate(divide="ignore"):
            out[name] = np.where(inv > 0, 1.0 / np.sqrt(inv), np.nan)
    return out


def model_significance(kz_map: np.ndarray, sigma_map: np.ndarray) -> dict[str, float]:
    """Significance of the k_z peak from the model σ: (peak − median) / σ(peak − median).

    The median of N map points has σ ≈ 1.25 σ̄ / √N (normal data); the peak's σ is the σ
    map there. Returns ``{"peak", "median", "sigma", "z"}`` (NaN without data).
    """
    k = np.asarray(kz_map, float)
    sg = np.asarray(sigma_map, float)
    fin = np.isfinite(k) & np.isfinite(sg)
    if fin.sum() < 3:
        return {"peak": math.nan, "median": math.nan, "sigma": math.nan, "z": math.nan}
    idx = np.flatnonzero(fin.ravel())[np.argmax(k.ravel()[fin.ravel()])]
    peak, med = float(k.ravel()[idx]), float(np.median(k[fin]))
    s_med = 1.2533 * float(np.sqrt(np.mean(sg[fin] ** 2))) / math.sqrt(fin.sum())
    sig = math.hypot(float(sg.ravel()[idx]), s_med)
    return {"peak": peak, "median": med, "sigma": sig, "z": (peak - med) / sig if sig > 0 else math.nan}


def detection_scatter(values: dict[str, np.ndarray], name: str) -> np.ndarray | None:
    """(P, G) scatter of map ``name`` for the detection: max(repeat sem, σ map), NaN-aware."""
    from .types import sem_key

    se, sg = values.get(sem_key(name)), values.get(sigma_key(name))
    if sg is None:
        return se
    if se is None:
        return sg
    return np.fmax(se, sg)
