"""The functional core of stiffness imaging: per-run arrays in, profiles, pairs,
tables, maps and the nodule detection out. No file I/O, no plotting.

Data flow (paper §II-B, §III; model.md §9):

1. per run: exclude invalid samples (``sim_status`` ≠ 0, estimator status ≠ 0,
   non-finite) -> contact onset and transient -> trim -> smooth -> phantom
   coordinates ``(x_t, y_t, d)``;
2. a common ``y_t`` grid; every run resampled onto it;
3. flat-surface ``k_y, k_z`` per run; ``k*_y, k*_z`` and the surface ``e`` per
   scenario pair (and from the rigid probe's several indentations);
4. Table-I statistics, maps over (x_t, y_t), the nodule detection, and the headline
   errors against the ground truth where the runs carry it.

Sources: "B" = tip load estimated from the base readings (the paper's method), "T" =
the tip sensor transformed to the base frame with the estimated tip frame, "true" =
the simulator's ground truth. A rigid probe (scenario IV, "R") has only "T".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .detect import NoduleDetection, detect_nodule
from .estimates import flat_stiffness, indentation_fit, pair_stiffness, phantom_coordinates
from .preprocess import ContactWindow, common_grid, detect_contact, resample, smooth
from .settings import ImagingSettings
from .stats import Stat, channel_stats, mean_abs_error, nanmean

__all__ = ["RunData", "RunProfile", "PairProfile", "Maps", "TableRow", "ImagingCore",
           "process_runs", "TRUTH_COLUMNS"]

TRUTH_COLUMNS = ("true_px", "true_py", "true_pz", "true_fx", "true_fy", "true_fz",
                 "true_mx", "true_my", "true_mz", "true_kz", "true_ky", "true_surface")


@dataclass
class RunData:
    """One probing run as arrays (the input of the core). SI units, base frame.

    Attributes
    ----------
    name : str, run file name (used in messages)
    scenario : str, e.g. ``"I"``; repeat : int; probe : ``"continuum" | "rigid"``
    pass_x : float, m, offset of the pass across the phantom
    t : (N,) s
    slider_y : (N,) m, phantom displacement ``s_y``
    contact : (N, 3) m, contact point ``c`` (estimated; the probe tip for a rigid probe)
    load_B : (N, 6) or None, tip load [F_t (N), M_t (N·m about c)] from the base readings
    load_T : (N, 6) or None, tip load from the tip sensor, in the base frame
    pressures : (N, 3) Pa or None;  base_wrench : (N, 6) or None (raw base readings)
    sim_status, est_status : (N,) int or None; non-zero samples are excluded and counted
    truth : dict column name -> (N,) for the ``true_*`` columns present
    indentation : m, the rigid probe's set indentation (manifest), or None
    """

    name: str
    scenario: str
    repeat: int
    probe: str
    pass_x: float
    t: np.ndarray
    slider_y: np.ndarray
    contact: np.ndarray
    load_B: np.ndarray | None = None
    load_T: np.ndarray | None = None
    pressures: np.ndarray | None = None
    base_wrench: np.ndarray | None = None
    sim_status: np.ndarray | None = None
    est_status: np.ndarray | None = None
    truth: dict[str, np.ndarray] = field(default_factory=dict)
    indentation: float | None = None

    @property
    def primary(self) -> np.ndarray | None:
        """The tip load the imaging uses: B for a continuum probe, T for a rigid one."""
        return self.load_B if self.probe == "continuum" else self.load_T


@dataclass
class RunProfile:
    """One run after pre-processing, on the common grid.

    ``channels`` maps names to (G,) arrays: ``x`` (x_t), ``d`` (indentation), ``fx_B``
    ``fy_B fz_B mx_B my_B mz_B``, the same with ``_T``, ``ky_B kz_B ky_T kz_T``,
    ``fbx fby fbz mbx mby mbz`` (base readings), ``p1 p2 p3``, and truth ``d_true``,
    ``fx_true fy_true fz_true``, ``kz_true ky_true surface_true`` where present.
    """

    run: RunData
    window: ContactWindow
    n_samples: int
    n_excluded: dict[str, int]
    channels: dict[str, np.ndarray]
    y_range: tuple[float, float]
    notes: list[str]
    used: bool = True
    pass_index: int = 0


@dataclass
class PairProfile:
    """``k*`` and ``e`` from two scenarios (or the rigid probe's indentations).

    ``channels`` maps ``ky_star_B kz_star_B e_B`` (and ``_T``), ``kz_true ky_true
    surface_true`` (means of the runs involved) and ``dd`` (indentation difference) to
    (R, G) arrays, one row per matched repeat.
    """

    name: str
    pass_index: int
    pass_x: float
    members: list[tuple[str, ...]]
    channels: dict[str, np.ndarray]
    notes: list[str]


@dataclass
class Maps:
    """Maps over (x_t, y_t): ``values[name]`` is (P, G); ``x`` (P,), ``y`` (G,) in m.

    Names: ``kz_B ky_B kz_T ky_T`` (mean flat-surface k over continuum runs),
    ``kz_star_B ky_star_B e_B`` (+ ``_T``; mean over pairs), ``kz_R ky_R kz_star_R
    ky_star_R e_R`` (rigid probe), truth ``kz_true ky_true surface_true`` (continuum
    runs), ``kz_star_true ky_star_true e_true`` (pairs), ``kz_R_true ...`` (rigid), and
    ``spread_<name>`` (std over runs) for the detection's noise estimate.
    """

    x: np.ndarray
    y: np.ndarray
    values: dict[str, np.ndarray]


@dataclass(frozen=True)
class TableRow:
    """One quantity in one scenario of Table I (SI values; ``unit`` for display)."""

    group: str
    quantity: str
    unit: str
    scenario: str
    stat: Stat


@dataclass
class ImagingCore:
    """Everything the core computes (see :func:`process_runs`)."""

    settings: ImagingSettings
    surface_height: float
    grid: np.ndarray
    passes: np.ndarray
    runs: list[RunProfile]
    pairs: list[PairProfile]
    table: list[TableRow]
    pair_table: list[TableRow]
    maps: Maps
    nodule: NoduleDetection
    true_nodule: tuple[float, float] | None
    metrics: dict[str, Any]
    warnings: list[str]
    excluded: dict[str, int]


# ----------------------------------------------------------------------------------
# per run


def _exclusion(run: RunData) -> tuple[np.ndarray, dict[str, int]]:
    n = len(run.t)
    valid = np.ones(n, bool)
    counts = {"sim_status": 0, "est_status": 0, "non_finite": 0}
    if run.sim_status is not None:
        bad = np.asarray(run.sim_status) != 0
        counts["sim_status"] = int(bad.sum())
        valid &= ~bad
    if run.est_status is not None:
        bad = (np.asarray(run.est_status) != 0) & valid
        counts["est_status"] = int(bad.sum())
        valid &= ~bad
    prim = run.primary
    fin = np.isfinite(run.contact).all(axis=1) & np.isfinite(run.slider_y)
    if prim is not None:
        fin &= np.isfinite(prim[:, :3]).all(axis=1)
    bad = ~fin & valid
    counts["non_finite"] = int(bad.sum())
    valid &= ~bad
    return valid, counts


def _masked(a: np.ndarray | None, valid: np.ndarray) -> np.ndarray | None:
    if a is None:
        return None
    out = np.array(a, float, copy=True)
    out[~valid] = np.nan
    return out


def _window(run: RunData, valid: np.ndarray, s: ImagingSettings) -> ContactWindow:
    t = np.asarray(run.t, float)
    n = len(t)
    if run.name in s.manual_trim:
        a, b = s.manual_trim[run.name]
        i0 = int(np.searchsorted(t, a))
        i1 = int(np.searchsorted(t, b, side="right"))
        return ContactWindow(None, i0, i0, i1, "manual",
                             f"manual trim t = {a:g}–{b:g} s (settings.manual_trim)")
    if not s.contact_detection:
        return ContactWindow(None, 0, 0, n, "none", "contact detection off: whole run used")
    prim = run.primary
    force = (_masked(prim[:, :3], valid) if prim is not None
             else np.zeros((n, 3)))
    p = _masked(run.pressures, valid) if run.probe == "continuum" else None
    return detect_contact(
        t, force, p, baseline_s=s.baseline_s, sigma=s.onset_sigma,
        force_floor=s.onset_force_floor, pressure_floor=s.onset_pressure_floor,
        persist_s=s.onset_persist_s, settle_window_s=s.settle_window_s,
        settle_pressure_tol=s.settle_pressure_tol, settle_force_tol=s.settle_force_tol,
        transient_min_s=s.transient_min_s, transient_extra_s=s.transient_extra_s,
        trim_end_s=s.trim_end_s)


def _truth_depth(surface: np.ndarray, h: float, mode: str) -> tuple[np.ndarray, str]:
    if mode == "depth":
        return surface, "depth"
    if mode == "z":
        return surface - h, "z"
    med = np.nanmedian(np.abs(surface)) if np.isfinite(surface).any() else 0.0
    # a base-frame z is near h (~0.09 m); a depth below the plane is mm-sized
    return (surface - h, "z") if med > 0.5 * h else (surface, "depth")


def _prepare(run: RunData, s: ImagingSettings, h: float):
    """Exclude, trim, smooth; return sample-wise channels and their y_t."""
    notes: list[str] = []
    valid, counts = _exclusion(run)
    n = len(run.t)
    for key, label in (("sim_status", "sim_status ≠ 0"), ("est_status", "estimator status ≠ 0"),
                       ("non_finite", "non-finite values")):
        if counts[key]:
            notes.append(f"{run.name}: {counts[key]} of {n} samples excluded ({label})")
    win = _window(run, valid, s)
    sl = slice(win.start, win.stop)
    keep = valid[sl]
    counts["trimmed"] = int(n - (win.stop - win.start))
    if win.method == "none":
        notes.append(f"{run.name}: {win.note}")
    w, meth, order = s.smoothing_window, s.smoothing, s.savgol_order

    def sm(a):
        if a is None:
            return None
        a = np.array(a[sl], float, copy=True)
        a[~keep] = np.nan
        return smooth(a, w, meth, order)

    sy = np.asarray(run.slider_y, float)[sl]
    c = sm(run.contact)
    x_t, y_t, d = phantom_coordinates(c, sy, run.pass_x, h)
    ch: dict[str, np.ndarray] = {"x": x_t, "d": d}
    for src, load in (("B", run.load_B), ("T", run.load_T)):
        L = sm(load)
        if L is None:
            continue
        for j, nm in enumerate(("fx", "fy", "fz", "mx", "my", "mz")):
            ch[f"{nm}_{src}"] = L[:, j]
    if run.base_wrench is not None:
        bw = sm(run.base_wrench)
        for j, nm in enumerate(("fbx", "fby", "fbz", "mbx", "mby", "mbz")):
            ch[nm] = bw[:, j]
    if run.pressures is not None:
        pp = sm(run.pressures)
        for j in range(3):
            ch[f"p{j + 1}"] = pp[:, j]
    # truth lives at the true contact point: its own y_t
    tr = {k: np.asarray(v, float)[sl].copy() for k, v in run.truth.items()}
    y_true = None
    if tr:
        tkeep = keep if run.sim_status is None else (np.asarray(run.sim_status)[sl] == 0)
        for k in tr:
            tr[k][~tkeep] = np.nan
            if s.smooth_truth:
                tr[k] = smooth(tr[k], w, meth, order)
        y_true = (tr["true_py"] + sy) if "true_py" in tr else y_t
        if "true_pz" in tr:
            tr["d_true"] = tr["true_pz"] - h
        if "true_surface" in tr:
            tr["surface_true"], how = _truth_depth(tr["true_surface"], h, s.truth_surface)
    return valid, counts, win, y_t, ch, y_true, tr, notes


def _flat(ch: dict[str, np.ndarray], s: ImagingSettings) -> None:
    for src in ("B", "T"):
        if f"fz_{src}" in ch:
            f = np.stack([ch[f"fx_{src}"], ch[f"fy_{src}"], ch[f"fz_{src}"]], axis=-1)
            ky, kz = flat_stiffness(f, ch["d"], s.min_indentation)
            ch[f"ky_{src}"], ch[f"kz_{src}"] = ky, kz


# ----------------------------------------------------------------------------------
# the whole experiment


def _pass_groups(pass_x: list[float], tol: float = 1e-4) -> tuple[np.ndarray, list[int]]:
    uniq: list[float] = []
    idx = []
    for px in pass_x:
        for i, u in enumerate(uniq):
            if abs(px - u) <= tol:
                idx.append(i)
                break
        else:
            uniq.append(px)
            idx.append(len(uniq) - 1)
    order = np.argsort(uniq)
    remap = {int(o): i for i, o in enumerate(order)}
    return np.array(uniq)[order], [remap[i] for i in idx]


def _stack(profs: list[RunProfile], name: str, G: int) -> np.ndarray:
    rows = [p.channels.get(name, np.full(G, np.nan)) for p in profs]
    return np.array(rows, float).reshape(len(rows), G)


def _match_repeats(a: list[RunProfile], b: list[RunProfile]):
    ra = {p.run.repeat: p for p in a}
    rb = {p.run.repeat: p for p in b}
    common = sorted(set(ra) & set(rb))
    if common:
        return [(ra[r], rb[r]) for r in common]
    return [(pa, pb) for pa in a for pb in b]


def _pair_profiles(runs: list[RunProfile], s: ImagingSettings, G: int, n_pass: int,
                   passes: np.ndarray, warnings: list[str]) -> list[PairProfile]:
    out: list[PairProfile] = []
    cont = [r for r in runs if r.used and r.run.probe == "continuum"]
    for (A, B) in s.pairs:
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
            ch: dict[str, list[np.ndarray]] = {}
            notes: list[str] = []
            for pa, pb in matched:
                ca, cb = pa.channels, pb.channels
                dd = ca["d"] - cb["d"]
                ch.setdefault("dd", []).append(dd)
                for src in ("B", "T"):
                    if f"fz_{src}" not in ca or f"fz_{src}" not in cb:
                        continue
                    fa = np.stack([ca[f"fx_{src}"], ca[f"fy_{src}"], ca[f"fz_{src}"]], -1)
                    fb = np.stack([cb[f"fx_{src}"], cb[f"fy_{src}"], cb[f"fz_{src}"]], -1)
                    ky, kz = pair_stiffness(fa, ca["d"], fb, cb["d"], s.min_delta_indentation)
                    with np.errstate(invalid="ignore", divide="ignore"):
                        # e is the same from either run; average the two for less noise
                        e = 0.5 * (ca["d"] + fa[:, 2] / kz + cb["d"] + fb[:, 2] / kz)
                    ch.setdefault(f"ky_star_{src}", []).append(ky)
                    ch.setdefault(f"kz_star_{src}", []).append(kz)
                    ch.setdefault(f"e_{src}", []).append(e)
                for tname in ("kz_true", "ky_true", "surface_true"):
                    if tname in ca and tname in cb:
                        ch.setdefault(tname, []).append(0.5 * (ca[tname] + cb[tname]))
            arr = {k: np.array(v, float).reshape(len(v), G) for k, v in ch.items()}
            fin = np.isfinite(arr["dd"])
            small = fin & (np.abs(arr["dd"]) < s.min_delta_indentation)
            if fin.any() and small.sum() > 0.5 * fin.sum():
                med = float(np.nanmedian(np.abs(arr["dd"])))
                msg = (f"pair {name} at x = {1e3 * passes[pi]:.1f} mm: the two scenarios' "
                       f"indentations are nearly equal (median |d_A − d_B| = {1e3 * med:.3f} mm "
                       f"< {1e3 * s.min_delta_indentation:.3f} mm at {small.sum()} of "
                       f"{fin.sum()} points): k* and e undefined there")
                warnings.append(msg)
                notes.append(msg)
            members = [(a.run.name, b.run.name) for a, b in matched]
            out.append(PairProfile(name, pi, float(passes[pi]), members, arr, notes))
    # rigid probe: several indentations of the same pass and repeat
    rig = [r for r in runs if r.used and r.run.probe == "rigid"]
    for pi in range(n_pass):
        rp = [r for r in rig if r.pass_index == pi]
        if not rp:
            continue
        by_rep: dict[int, list[RunProfile]] = {}
        for r in rp:
            by_rep.setdefault(r.run.repeat, []).append(r)
        ch: dict[str, list[np.ndarray]] = {}
        members = []
        for rep, group in sorted(by_rep.items()):
            if len(group) < 2:
                continue
            F = np.stack([np.stack([g.channels["fx_T"], g.channels["fy_T"],
                                    g.channels["fz_T"]], -1) for g in group])
            D = np.stack([g.channels["d"] for g in group])
            ky, kz, e = indentation_fit(F, D, s.min_delta_indentation)
            ch.setdefault("ky_star_T", []).append(ky)
            ch.setdefault("kz_star_T", []).append(kz)
            ch.setdefault("e_T", []).append(e)
            ch.setdefault("dd", []).append(np.nanmax(D, 0) - np.nanmin(D, 0))
            for tname in ("kz_true", "ky_true", "surface_true"):
                if all(tname in g.channels for g in group):
                    ch.setdefault(tname, []).append(
                        np.nanmean(np.stack([g.channels[tname] for g in group]), 0))
            members.append(tuple(g.run.name for g in group))
        if not members:
            warnings.append(f"rigid probe at x = {1e3 * passes[pi]:.1f} mm: fewer than two "
                            "indentations per repeat; no k* for the rigid probe")
            continue
        arr = {k: np.array(v, float).reshape(len(v), G) for k, v in ch.items()}
        out.append(PairProfile(s.rigid_scenario, pi, float(passes[pi]), members, arr, []))
    return out


# quantities of Table I: (group, label, channel, unit, T reference, truth reference)
_TABLE_ROWS = [
    ("exp.", "f_bx", "fbx", "N", None, None),
    ("exp.", "f_by", "fby", "N", None, None),
    ("exp.", "f_bz", "fbz", "N", None, None),
    ("exp.", "τ_bx", "mbx", "N·m", None, None),
    ("exp.", "τ_by", "mby", "N·m", None, None),
    ("exp.", "τ_bz", "mbz", "N·m", None, None),
    ("exp.", "f_txT", "fx_T", "N", None, "fx_true"),
    ("exp.", "f_tyT", "fy_T", "N", None, "fy_true"),
    ("exp.", "f_tzT", "fz_T", "N", None, "fz_true"),
    ("sim.", "f_txB", "fx_B", "N", "fx_T", "fx_true"),
    ("sim.", "f_tyB", "fy_B", "N", "fy_T", "fy_true"),
    ("sim.", "f_tzB", "fz_B", "N", "fz_T", "fz_true"),
    ("sim.", "d_B", "d", "m", None, "d_true"),
    ("k flat surface", "k_yT", "ky_T", "N/m", None, "ky_true"),
    ("k flat surface", "k_zT", "kz_T", "N/m", None, "kz_true"),
    ("k flat surface", "k_yB", "ky_B", "N/m", "ky_T", "ky_true"),
    ("k flat surface", "k_zB", "kz_B", "N/m", "kz_T", "kz_true"),
]

_PAIR_ROWS = [
    ("k* pairs", "k*_yT", "ky_star_T", "N/m", None, "ky_true"),
    ("k* pairs", "k*_zT", "kz_star_T", "N/m", None, "kz_true"),
    ("k* pairs", "e_T", "e_T", "m", None, "surface_true"),
    ("k* pairs", "k*_yB", "ky_star_B", "N/m", "ky_star_T", "ky_true"),
    ("k* pairs", "k*_zB", "kz_star_B", "N/m", "kz_star_T", "kz_true"),
    ("k* pairs", "e_B", "e_B", "m", "e_T", "surface_true"),
]


def _table(runs: list[RunProfile], scenarios: list[str], G: int, n_pass: int) -> list[TableRow]:
    rows: list[TableRow] = []
    for group, label, chn, unit, refT, reft in _TABLE_ROWS:
        for sc in scenarios:
            profs = [r for r in runs if r.used and r.run.scenario == sc]
            if not profs or not any(chn in r.channels for r in profs):
                continue
            groups, gT, gt = [], [], []
            for pi in range(n_pass):
                pp = [r for r in profs if r.pass_index == pi and chn in r.channels]
                if not pp:
                    continue
                groups.append(_stack(pp, chn, G))
                gT.append(_stack(pp, refT, G) if refT and all(refT in r.channels for r in pp)
                          else None)
                gt.append(_stack(pp, reft, G) if reft and all(reft in r.channels for r in pp)
                          else None)
            st = channel_stats(groups, gT if refT else None, gt if reft else None)
            rows.append(TableRow(group, label, unit, sc, st))
    return rows


def _pair_table(pairs: list[PairProfile]) -> list[TableRow]:
    rows: list[TableRow] = []
    names = list(dict.fromkeys(p.name for p in pairs))
    for group, label, chn, unit, refT, reft in _PAIR_ROWS:
        for nm in names:
            pp = [p for p in pairs if p.name == nm and chn in p.channels]
            if not pp:
                continue
            groups = [p.channels[chn] for p in pp]
            gT = [p.channels.get(refT) for p in pp] if refT else None
            gt = [p.channels.get(reft) for p in pp] if reft else None
            if gT is not None and any(g is None for g in gT):
                gT = None
            if gt is not None and any(g is None for g in gt):
                gt = None
            rows.append(TableRow(group, label, unit, nm, channel_stats(groups, gT, gt)))
    return rows


def _mean_map(items: list[tuple[int, np.ndarray]], P: int, G: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std (over runs) per pass of (pass index, (R, G) or (G,)) items."""
    mean = np.full((P, G), np.nan)
    spread = np.full((P, G), np.nan)
    for pi in range(P):
        rows = [np.atleast_2d(a) for p, a in items if p == pi]
        if not rows:
            continue
        st = np.concatenate(rows, 0)
        mean[pi] = nanmean(st, axis=0)
        if st.shape[0] >= 2:
            with np.errstate(invalid="ignore"):
                m = np.isfinite(st)
                n = m.sum(0)
                ss = np.where(m, (st - mean[pi]) ** 2, 0).sum(0)
                spread[pi] = np.where(n >= 2, np.sqrt(ss / np.maximum(n - 1, 1)), np.nan)
    return mean, spread


def _maps(runs: list[RunProfile], pairs: list[PairProfile], passes: np.ndarray,
          grid: np.ndarray, s: ImagingSettings) -> Maps:
    P, G = len(passes), len(grid)
    vals: dict[str, np.ndarray] = {}
    cont = [r for r in runs if r.used and r.run.probe == "continuum"]
    rig = [r for r in runs if r.used and r.run.probe == "rigid"]

    def put(name, items):
        if items:
            m, sp = _mean_map(items, P, G)
            vals[name], vals[f"spread_{name}"] = m, sp

    for chn in ("kz_B", "ky_B", "kz_T", "ky_T", "kz_true", "ky_true", "surface_true", "d"):
        put(chn if chn != "d" else "d_B", [(r.pass_index, r.channels[chn]) for r in cont
                                           if chn in r.channels])
    for chn, nm in (("kz_T", "kz_R"), ("ky_T", "ky_R"), ("kz_true", "kz_R_true"),
                    ("ky_true", "ky_R_true"), ("surface_true", "surface_R_true")):
        put(nm, [(r.pass_index, r.channels[chn]) for r in rig if chn in r.channels])
    cpairs = [p for p in pairs if p.name != s.rigid_scenario]
    rpairs = [p for p in pairs if p.name == s.rigid_scenario]
    for chn in ("kz_star_B", "ky_star_B", "e_B", "kz_star_T", "ky_star_T", "e_T"):
        put(chn, [(p.pass_index, p.channels[chn]) for p in cpairs if chn in p.channels])
    for chn, nm in (("kz_true", "kz_star_true"), ("ky_true", "ky_star_true"),
                    ("surface_true", "e_true")):
        put(nm, [(p.pass_index, p.channels[chn]) for p in cpairs if chn in p.channels])
    for chn, nm in (("kz_star_T", "kz_star_R"), ("ky_star_T", "ky_star_R"), ("e_T", "e_R"),
                    ("kz_true", "kz_star_R_true"), ("surface_true", "e_R_true")):
        put(nm, [(p.pass_index, p.channels[chn]) for p in rpairs if chn in p.channels])
    # x_t of each pass: the mean contact x over its runs (pass_x + c_x)
    xs = np.array(passes, float)
    for pi in range(P):
        xx = [nanmean(r.channels["x"]) for r in runs if r.used and r.pass_index == pi]
        xx = [v for v in xx if math.isfinite(v)]
        if xx:
            xs[pi] = float(np.mean(xx))
    return Maps(xs, grid, vals)


def _map_err(maps: Maps, est: str, ref: str) -> float:
    if est not in maps.values or ref not in maps.values:
        return math.nan
    return mean_abs_error(maps.values[est], maps.values[ref])[1]


def _metrics(core_runs, pairs, maps, table, pair_table, nodule, true_nodule, s) -> dict:
    """Headline numbers (the demo's summary.json draws on these)."""
    nan = math.nan
    out: dict[str, Any] = {}
    # tip force: B vs truth and B vs T, per scenario, on the pre-processed grid
    tf_true: dict[str, dict[str, float]] = {}
    tf_T: dict[str, dict[str, float]] = {}
    for sc in sorted({r.run.scenario for r in core_runs if r.used and r.run.probe == "continuum"}):
        pr = [r for r in core_runs if r.used and r.run.scenario == sc]
        for ref, dest in (("true", tf_true), ("T", tf_T)):
            if not all(f"fz_{ref}" in r.channels and "fz_B" in r.channels for r in pr):
                continue
            d: dict[str, float] = {}
            for comp in ("fx", "fy", "fz"):
                d[comp] = mean_abs_error(_stack(pr, f"{comp}_B", len(maps.y)),
                                         _stack(pr, f"{comp}_{ref}", len(maps.y)))[1]
            # vector: mean |F_B - F_ref| / mean |F_ref|
            FB = np.stack([_stack(pr, f"{c}_B", len(maps.y)) for c in ("fx", "fy", "fz")], -1)
            FR = np.stack([_stack(pr, f"{c}_{ref}", len(maps.y)) for c in ("fx", "fy", "fz")], -1)
            m = np.isfinite(FB).all(-1) & np.isfinite(FR).all(-1)
            if m.any():
                num = np.linalg.norm(FB - FR, axis=-1)[m].mean()
                den = np.linalg.norm(FR, axis=-1)[m].mean()
                d["norm"] = float(100 * num / den) if den > 0 else nan
                d["mean_abs_N"] = float(num)
            dest[sc] = d
    out["tip_force_error_pct"] = tf_true
    out["tip_force_error_pct_vs_T"] = tf_T
    # surface
    surf: dict[str, float] = {}
    for p_name in dict.fromkeys(p.name for p in pairs):
        pp = [p for p in pairs if p.name == p_name and "e_B" in p.channels
              and "surface_true" in p.channels]
        if pp:
            e = np.concatenate([p.channels["e_B"] for p in pp])
            t = np.concatenate([p.channels["surface_true"] for p in pp])
            surf[p_name] = 1e3 * mean_abs_error(e, t)[0]
        ppR = [p for p in pairs if p.name == p_name and "e_T" in p.channels
               and "surface_true" in p.channels and p.name == s.rigid_scenario]
        if ppR:
            e = np.concatenate([p.channels["e_T"] for p in ppR])
            t = np.concatenate([p.channels["surface_true"] for p in ppR])
            surf[p_name] = 1e3 * mean_abs_error(e, t)[0]
    cont_surf = [v for k, v in surf.items() if k != s.rigid_scenario and math.isfinite(v)]
    out["surface_error_mm"] = {
        "map": 1e3 * mean_abs_error(maps.values["e_B"], maps.values["e_true"])[0]
        if "e_B" in maps.values and "e_true" in maps.values else nan,
        "pairs": surf,
        "mean_over_pairs": float(np.mean(cont_surf)) if cont_surf else nan,
    }
    # stiffness maps vs truth maps
    out["kz_error_pct"] = {
        "map": _map_err(maps, "kz_star_B" if s.primary_stiffness == "kz_star" else "kz_B",
                        "kz_star_true" if s.primary_stiffness == "kz_star" else "kz_true"),
        "map_kind": s.primary_stiffness,
        "flat_map": _map_err(maps, "kz_B", "kz_true"),
        "pair_map": _map_err(maps, "kz_star_B", "kz_star_true"),
        "flat_T_map": _map_err(maps, "kz_T", "kz_true"),
        "rigid_map": _map_err(maps, "kz_R", "kz_R_true"),
    }
    out["ky_error_pct"] = {
        "map": _map_err(maps, "ky_star_B" if s.primary_stiffness == "kz_star" else "ky_B",
                        "ky_star_true" if s.primary_stiffness == "kz_star" else "ky_true"),
        "map_kind": s.primary_stiffness.replace("kz", "ky"),
        "flat_map": _map_err(maps, "ky_B", "ky_true"),
        "pair_map": _map_err(maps, "ky_star_B", "ky_star_true"),
        "flat_T_map": _map_err(maps, "ky_T", "ky_true"),
        "rigid_map": _map_err(maps, "ky_R", "ky_R_true"),
    }
    per_sc = {}
    for row in table:
        if row.quantity in ("k_zB", "k_yB") and math.isfinite(row.stat.pct_true):
            per_sc.setdefault(row.scenario, {})[row.quantity] = row.stat.pct_true
    for row in pair_table:
        if row.quantity in ("k*_zB", "k*_yB", "k*_zT") and math.isfinite(row.stat.pct_true):
            per_sc.setdefault(row.scenario, {})[row.quantity] = row.stat.pct_true
    out["stiffness_error_pct_by_scenario"] = per_sc
    nd = nodule.to_dict()
    out["nodule"] = {"detected": nodule.detected, "centre_m": nd["centre"],
                     "extent_m": nd["extent"], "confidence": nodule.confidence,
                     "true_centre_m": list(true_nodule) if true_nodule else None,
                     "ky_precedes_kz": nodule.ky_precedes, "ky_lead_m": nodule.ky_lead,
                     "map": nodule.map_name, "reason": nodule.reason}
    if nodule.detected and true_nodule is not None:
        dx = nodule.centre[0] - true_nodule[0]
        dy = nodule.centre[1] - true_nodule[1]
        out["nodule_error_mm"] = float(1e3 * math.hypot(dx, dy))
        out["nodule_error_xy_mm"] = [float(1e3 * dx), float(1e3 * dy)]
    else:
        out["nodule_error_mm"] = None
    return out


def process_runs(runs: list[RunData], settings: ImagingSettings | None = None, *,
                 surface_height: float = 0.089,
                 true_nodule: tuple[float, float] | None = None,
                 warnings: list[str] | None = None) -> ImagingCore:
    """Run the imaging core on in-memory runs.

    Parameters
    ----------
    runs : list of :class:`RunData`
    settings : :class:`ImagingSettings` (defaults if None)
    surface_height : m, ``h`` (``settings.surface_height`` wins when set)
    true_nodule : (x_t, y_t) m, the true nodule centre if known
    warnings : messages from earlier stages, carried into the result

    Returns
    -------
    :class:`ImagingCore`. Never raises for bad data: problems become warnings, and the
    affected quantities are NaN or absent.
    """
    s = settings or ImagingSettings()
    h = s.surface_height if s.surface_height is not None else surface_height
    warns: list[str] = list(warnings or [])
    excluded = {"sim_status": 0, "est_status": 0, "non_finite": 0, "trimmed": 0,
                "samples": 0}
    passes, pidx = _pass_groups([r.pass_x for r in runs])
    prepared = []
    for r, pi in zip(runs, pidx):
        valid, counts, win, y_t, ch, y_true, tr, notes = _prepare(r, s, h)
        warns.extend(notes)
        for k in ("sim_status", "est_status", "non_finite", "trimmed"):
            excluded[k] += counts[k]
        excluded["samples"] += len(r.t)
        fin = np.isfinite(y_t)
        rng = (float(y_t[fin].min()), float(y_t[fin].max())) if fin.sum() >= 2 else (math.nan,) * 2
        prepared.append((r, pi, valid, counts, win, y_t, ch, y_true, tr, rng))
    gc = common_grid([p[-1] for p in prepared], s.grid_step, s.grid_range, s.min_overlap,
                     s.y_range, [p[0].name for p in prepared])
    warns.extend(gc.notes)
    grid = gc.grid
    G = len(grid)
    profiles: list[RunProfile] = []
    for i, (r, pi, valid, counts, win, y_t, ch, y_true, tr, rng) in enumerate(prepared):
        if G:
            y_inc = np.diff(y_t[np.isfinite(y_t)])
            if y_inc.size and (y_inc < 0).mean() > 0.01:
                warns.append(f"{r.name}: y_t is not monotonic in {100 * (y_inc < 0).mean():.0f} % "
                             "of the samples (slider stopped or reversed?); resampled after "
                             "sorting by y_t")
        gch: dict[str, np.ndarray] = {}
        if G:
            names = list(ch)
            if names:
                res = resample(y_t, np.stack([ch[k] for k in names], 1), grid, s.max_gap)
                gch = {k: res[:, j] for j, k in enumerate(names)}
            tnames = [k for k in tr if k not in ("true_px", "true_py", "true_pz",
                                                 "true_surface")]
            if tnames:
                res = resample(y_true, np.stack([tr[k] for k in tnames], 1), grid, s.max_gap)
                for j, k in enumerate(tnames):
                    nm = {"true_fx": "fx_true", "true_fy": "fy_true", "true_fz": "fz_true",
                          "true_mx": "mx_true", "true_my": "my_true", "true_mz": "mz_true",
                          "true_kz": "kz_true", "true_ky": "ky_true"}.get(k, k)
                    gch[nm] = res[:, j]
            _flat(gch, s)
        used = i not in gc.excluded and G > 0
        profiles.append(RunProfile(r, win, len(r.t), counts, gch, rng, [], used, pi))
    if G == 0:
        warns.append("no run has usable contact samples: nothing to image")
    # NaN estimates after all that: say so
    for p in profiles:
        prim = "fz_B" if p.run.probe == "continuum" else "fz_T"
        if p.used and prim in p.channels and not np.isfinite(p.channels[prim]).any():
            warns.append(f"{p.run.name}: every estimate is NaN on the y_t grid; run not used")
            p.used = False
        elif p.used and "kz_B" in p.channels:
            k = p.channels["kz_B"]
            frac = 1 - np.isfinite(k).mean()
            if frac > 0.5:
                warns.append(f"{p.run.name}: k_z undefined at {100 * frac:.0f} % of the y_t grid "
                             f"(indentation below {1e3 * s.min_indentation:.2f} mm or no data)")
    pairs = _pair_profiles(profiles, s, G, len(passes), passes, warns)
    scen = list(dict.fromkeys(sorted({r.scenario for r in runs},
                                     key=lambda x: (len(x), x))))
    table = _table(profiles, scen, G, len(passes))
    ptable = _pair_table(pairs)
    maps = _maps(profiles, pairs, passes, grid, s)
    # detection: the primary k_z map, else what there is
    order = (["kz_star_B", "kz_B"] if s.primary_stiffness == "kz_star" else ["kz_B", "kz_star_B"])
    order += ["kz_star_T", "kz_T", "kz_R"]
    mname = next((m for m in order if m in maps.values and np.isfinite(maps.values[m]).any()),
                 None)
    if mname is None:
        nod = detect_nodule(np.zeros((0, 0)), np.zeros(0), np.zeros(0), map_name="none")
    else:
        ky_name = mname.replace("kz", "ky")
        if mname.startswith("kz_star"):
            rp = [(p.pass_index, row) for p in pairs if p.name != s.rigid_scenario
                  and mname in p.channels for row in p.channels[mname]]
        else:
            rp = [(r.pass_index, r.channels[mname]) for r in profiles
                  if r.used and mname in r.channels]
        nod = detect_nodule(maps.values[mname], maps.x, maps.y, maps.values.get(ky_name),
                            rp, maps.values.get(f"spread_{mname}"), sigma=s.detection_sigma,
                            min_rel=s.detection_min_rel, ky_lead_max=s.ky_lead_max,
                            map_name=mname)
    metrics = _metrics(profiles, pairs, maps, table, ptable, nod, true_nodule, s)
    metrics["excluded_samples"] = dict(excluded)
    return ImagingCore(s, h, grid, passes, profiles, pairs, table, ptable, maps, nod,
                       true_nodule, metrics, warns, excluded)
