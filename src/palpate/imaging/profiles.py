"""Per-run stage of the imaging: exclusion, contact window, smoothing, phantom
coordinates, and the run's channels resampled onto the common ``y_t`` grid
(paper §III; docs/model.md §9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..estimation.onset import ContactWindow, detect_contact
from ..estimation.types import EstimatedRun
from ..io.columns import TRACK_PHASE
from ..notices import Notice, NoticeKind, Notices
from .confidence import add_sigma_k, smooth_run
from .estimates import flat_stiffness, phantom_coordinates
from .preprocess import resample, smooth, spatial_mean
from .settings import ImagingSettings
from .types import RunProfile, Source

__all__ = ["PreparedRun", "prepare_run", "grid_channels", "pass_groups", "stack_channel",
           "check_profiles", "LOAD_COMPONENTS"]

#: the six components of a tip load, in column order
LOAD_COMPONENTS = ("fx", "fy", "fz", "mx", "my", "mz")
_BASE_CHANNELS = ("fbx", "fby", "fbz", "mbx", "mby", "mbz")
# the true_* columns resampled onto the grid, and their channel names there
_TRUTH_CHANNEL = {"true_fx": "fx_true", "true_fy": "fy_true", "true_fz": "fz_true",
                  "true_mx": "mx_true", "true_my": "my_true", "true_mz": "mz_true",
                  "true_kz": "kz_true", "true_ky": "ky_true"}
_TRUTH_NOT_RESAMPLED = ("true_px", "true_py", "true_pz", "true_surface", "true_indentation")


@dataclass(frozen=True)
class PreparedRun:
    """One run after exclusion, trimming and smoothing, before resampling.

    Attributes
    ----------
    run : the input
    valid : (N,) bool, samples kept by the exclusion
    counts : excluded-sample counts by reason (``sim_status``, ``est_status``,
        ``non_finite``, ``trimmed``)
    window : the contact window the run was trimmed to
    y_t : (M,) m, phantom y of the kept samples
    channels : name -> (M,) sample-wise channels (see :class:`RunProfile`)
    y_true : (M,) m, y_t of the true contact point, or None without truth
    truth : ``true_*`` column -> (M,) (plus ``d_true``, ``surface_true``)
    y_range : (min, max) of ``y_t`` [m] (NaN when fewer than two finite samples)
    line_key : m, the phantom line x_t the run follows (groups it into a pass)
    pass_index : index of its pass (given, with :func:`dataclasses.replace`, once all
        runs are grouped)
    """

    run: EstimatedRun
    valid: np.ndarray
    counts: dict[str, int]
    window: ContactWindow
    y_t: np.ndarray
    channels: dict[str, np.ndarray]
    y_true: np.ndarray | None
    truth: dict[str, np.ndarray]
    y_range: tuple[float, float]
    line_key: float
    pass_index: int = 0


def _exclusion(run: EstimatedRun) -> tuple[np.ndarray, dict[str, int]]:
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


def _window(run: EstimatedRun, valid: np.ndarray, s: ImagingSettings) -> ContactWindow:
    t = np.asarray(run.t, float)
    n = len(t)
    if run.name in s.trim.manual:
        a, b = s.trim.manual[run.name]
        i0 = int(np.searchsorted(t, a))
        i1 = int(np.searchsorted(t, b, side="right"))
        return ContactWindow(None, i0, i0, i1, "manual",
                             f"manual trim t = {a:g}–{b:g} s (settings.trim.manual)")
    phase = run.run.control_phase
    if phase is not None:
        return _tracking_window(t, np.asarray(phase))
    if not s.trim.detect:
        return ContactWindow(None, 0, 0, n, "none", "contact detection off: whole run used")
    prim = run.primary
    force = (_masked(prim[:, :3], valid) if prim is not None
             else np.zeros((n, 3)))
    p = _masked(run.pressures, valid) if run.probe == "continuum" else None
    return detect_contact(
        t, force, p, baseline_s=s.estimation.baseline_s, sigma=s.estimation.onset_sigma,
        force_floor=s.estimation.onset_force_floor, pressure_floor=s.estimation.onset_pressure_floor,
        persist_s=s.estimation.onset_persist_s, settle_window_s=s.trim.settle_window_s,
        settle_pressure_tol=s.trim.settle_pressure_tol, settle_force_tol=s.trim.settle_force_tol,
        transient_min_s=s.trim.transient_min_s, transient_extra_s=s.trim.transient_extra_s,
        trim_end_s=s.trim.end_s)


def _tracking_window(t: np.ndarray, phase: np.ndarray) -> ContactWindow:
    """A force-controlled sweep's run (docs/control.md §4): its tracking samples, the
    controller's own record of when the force was held and the contact point moved along
    the lane (the approach, the force ramp and the lift-off are no imaging data)."""
    trk = np.flatnonzero(phase == TRACK_PHASE)
    if trk.size == 0:
        return ContactWindow(None, 0, 0, 0, "control_phase", "no tracking samples (control_phase): nothing kept")
    a, b = int(trk[0]), int(trk[-1]) + 1
    return ContactWindow(a, a, a, b, "control_phase",
                         f"tracking samples of the sweep (control_phase = {TRACK_PHASE}): "
                         f"t = {t[a]:.2f}–{t[b - 1]:.2f} s")


def _truth_depth(surface: np.ndarray, h: float, mode: str) -> tuple[np.ndarray, str]:
    if mode == "depth":
        return surface, "depth"
    if mode == "z":
        return surface - h, "z"
    med = np.nanmedian(np.abs(surface)) if np.isfinite(surface).any() else 0.0
    # a base-frame z is near h (~0.09 m); a depth below the plane is mm-sized
    return (surface - h, "z") if med > 0.5 * h else (surface, "depth")


def prepare_run(run: EstimatedRun, s: ImagingSettings, h: float) -> tuple[PreparedRun, Notices]:
    """Exclude, trim, smooth; return the sample-wise channels, their y_t, and notices."""
    valid, counts = _exclusion(run)
    n = len(run.t)
    notes = Notices(
        Notice(NoticeKind.SAMPLES_EXCLUDED, f"{run.name}: {counts[key]} of {n} samples excluded ({label})",
               run.name, counts[key])
        for key, label in (("sim_status", "sim_status ≠ 0"), ("est_status", "estimator status ≠ 0"),
                           ("non_finite", "non-finite values")) if counts[key])
    win = _window(run, valid, s)
    sl = slice(win.start, win.stop)
    keep = valid[sl]
    counts["trimmed"] = int(n - (win.stop - win.start))
    if win.method == "none":
        notes += Notices.one(NoticeKind.CONTACT, f"{run.name}: {win.note}", run=run.name)
    w, meth, order = s.smoothing.window, s.smoothing.method, s.smoothing.savgol_order
    if meth in ("kalman", "rts"):
        meth = "moving_average"  # the channels without a covariance
    if run.run.control_phase is not None:
        w = 1  # a sweep is smoothed along y_t on the grid (grid_channels), not in time

    def sm(a):
        if a is None:
            return None
        a = np.array(a[sl], float, copy=True)
        a[~keep] = np.nan
        return smooth(a, w, meth, order)

    sy = np.asarray(run.slider_y, float)[sl]
    conf = smooth_run(run, sl, keep, s, sm)  # kalman / rts, and σ channels (or None)
    c = conf[0] if conf else sm(run.contact)
    x_t, y_t, d = phantom_coordinates(c, sy, run.pass_x, h)
    ch: dict[str, np.ndarray] = {"x": x_t, "d": d}
    for src, load in ((Source.B, run.load_B), (Source.T, run.load_T)):
        L = conf[1] if conf and src is Source.B else sm(load)
        if L is None:
            continue
        for j, nm in enumerate(LOAD_COMPONENTS):
            ch[src.key(nm)] = L[:, j]
    if conf:
        ch.update(conf[2])
    if run.base_wrench is not None:
        bw = sm(run.base_wrench)
        for j, nm in enumerate(_BASE_CHANNELS):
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
            if s.smoothing.truth:
                tr[k] = smooth(tr[k], w, meth, order)
        y_true = (tr["true_py"] + sy) if "true_py" in tr else y_t
        if "true_pz" in tr:
            tr["d_true"] = tr["true_pz"] - h
        if "true_surface" in tr:
            tr["surface_true"], _how = _truth_depth(tr["true_surface"], h, s.experiment.truth_surface)
    fin = np.isfinite(y_t)
    rng = (float(y_t[fin].min()), float(y_t[fin].max())) if fin.sum() >= 2 else (math.nan,) * 2
    # the phantom line this run follows: the manifest's line_x, else its median x_t
    xs = ch["x"][np.isfinite(ch["x"])]
    line = (run.line_x if run.line_x is not None else
            (float(np.median(xs)) if xs.size else run.pass_x))
    return PreparedRun(run, valid, counts, win, y_t, ch, y_true, tr, rng, line), notes


def _flat(ch: dict[str, np.ndarray], s: ImagingSettings) -> None:
    for src in (Source.B, Source.T):
        if src.key("fz") in ch:
            f = np.stack([ch[src.key("fx")], ch[src.key("fy")], ch[src.key("fz")]], axis=-1)
            ky, kz = flat_stiffness(f, ch["d"], s.stiffness.min_indentation)
            ch[src.key("ky")], ch[src.key("kz")] = ky, kz


def grid_channels(p: PreparedRun, grid: np.ndarray, s: ImagingSettings
                  ) -> tuple[dict[str, np.ndarray], Notices]:
    """Resample a prepared run onto the ``y_t`` grid and add its flat-surface k; returns
    (channels, notices)."""
    y_t, ch, tr = p.y_t, p.channels, p.truth
    y_inc = np.diff(y_t[np.isfinite(y_t)])
    notes = Notices()
    # against the run's own direction (a sweep along -y is monotonic too)
    back = min((y_inc < 0).mean(), (y_inc > 0).mean()) if y_inc.size else 0.0
    if back > 0.01 and p.run.run.control_phase is None:  # a sweep's samples are binned in y_t
        notes = Notices.one(NoticeKind.GRID, f"{p.run.name}: y_t is not monotonic in "
                            f"{100 * back:.0f} % of the samples (slider stopped or "
                            "reversed?); resampled after sorting by y_t", run=p.run.name)
    gch: dict[str, np.ndarray] = {}
    names = list(ch)
    if names:
        X = np.stack([ch[k] for k in names], 1)
        res = (spatial_mean(y_t, X, grid, s.smoothing.sweep_length, s.grid.max_gap)
               if p.run.run.control_phase is not None else resample(y_t, X, grid, s.grid.max_gap))
        gch = {k: res[:, j] for j, k in enumerate(names)}
    tnames = [k for k in tr if k not in _TRUTH_NOT_RESAMPLED]
    if tnames:
        res = resample(p.y_true, np.stack([tr[k] for k in tnames], 1), grid, s.grid.max_gap)
        for j, k in enumerate(tnames):
            gch[_TRUTH_CHANNEL.get(k, k)] = res[:, j]
    _flat(gch, s)
    add_sigma_k(gch, s)
    # judge the flat-surface k like with like: the truth gets the same d mask
    if "d_true" in gch:
        low = ~(gch["d_true"] >= s.stiffness.min_indentation)
        for k in (Source.TRUE.key("kz"), Source.TRUE.key("ky")):
            if k in gch:
                gch[k] = np.where(low, np.nan, gch[k])
    return gch, notes


def check_profiles(profiles: list[RunProfile], s: ImagingSettings
                   ) -> tuple[list[RunProfile], Notices]:
    """Runs whose estimates are all NaN become unused (a new profile each); notices where
    flat k is mostly undefined. Returns (profiles, notices)."""
    out: list[RunProfile] = []
    notes = Notices()
    for p in profiles:
        src = Source.B if p.run.probe == "continuum" else Source.T
        prim = src.key("fz")
        kzB = Source.B.key("kz")
        if p.used and prim in p.channels and not np.isfinite(p.channels[prim]).any():
            notes += Notices.one(NoticeKind.UNDEFINED, f"{p.run.name}: every estimate is NaN on the y_t grid; "
                                 "run not used", run=p.run.name)
            p = replace(p, used=False)
        elif p.used and kzB in p.channels:
            k = p.channels[kzB]
            frac = 1 - np.isfinite(k).mean()
            if frac > 0.5:
                dmed = float(np.nanmedian(p.channels["d"])) if np.isfinite(p.channels["d"]).any() \
                    else math.nan
                # Say what it costs and what to do: a tilted tip's axis point sits above the
                # plane (expected with contact_point="axis"); otherwise the probe barely pressed.
                if dmed < 0 and s.stiffness.contact_point == "axis":
                    why = (" — expected for a tilted tip with stiffness.contact_point = \"axis\": the axis "
                           "point (docs/model.md §7) lies above the plane; use the sphere's lowest "
                           "point (stiffness.contact_point = \"sphere\", the default, docs/model.md §9.1)")
                elif dmed < 0:
                    why = " — the estimated contact lies above the nominal plane (check experiment.surface_height)"
                else:
                    why = (" — the probe barely indented; lower stiffness.min_indentation to use these "
                           "samples")
                notes += Notices.one(
                    NoticeKind.UNDEFINED, f"{p.run.name}: flat-surface k_z = -F_tz/d undefined at "
                    f"{100 * frac:.0f} % of the y_t grid: d below {1e3 * s.stiffness.min_indentation:.2f} mm "
                    f"(median d = {1e3 * dmed:.2f} mm); this run adds nothing to the flat k_z (Table I, "
                    f"map), every other quantity is unaffected{why}", run=p.run.name)
        out.append(p)
    return out, notes


def pass_groups(line_x: list[float], tol: float = 5e-4) -> tuple[np.ndarray, list[int]]:
    """Group runs that follow the same phantom line x_t (within ``tol``).

    Returns the sorted line centres (P,) [m] and each run's pass index.
    """
    uniq: list[list[float]] = []
    idx = []
    for px in line_x:
        for i, u in enumerate(uniq):
            if abs(px - float(np.mean(u))) <= tol:
                u.append(px)
                idx.append(i)
                break
        else:
            uniq.append([px])
            idx.append(len(uniq) - 1)
    centres = [float(np.mean(u)) for u in uniq]
    order = np.argsort(centres)
    remap = {int(o): i for i, o in enumerate(order)}
    return np.array(centres)[order], [remap[i] for i in idx]


def stack_channel(profs: list[RunProfile], name: str, G: int) -> np.ndarray:
    """(R, G) stack of channel ``name`` over the profiles (NaN where a run lacks it)."""
    rows = [p.channels.get(name, np.full(G, np.nan)) for p in profs]
    return np.array(rows, float).reshape(len(rows), G)
