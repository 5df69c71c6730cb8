"""``palpate sweep --strategy active``: the active search on the twin (docs/control.md §10).

The twin's fixed-phantom plant and :class:`~palpate.control.press.PressController` run in
one loop; after each two-force press the search (:mod:`palpate.control.search`: a GP over
``ln k*``, UCB then straddle acquisition) chooses the next point, or stops when the
nodule's centre σ is at most 1 mm or the probing-time budget is spent. Writes one run
file per press, ``manifest.json`` and ``sweep.json`` (raster's keys, plus the points
chosen and the search's belief), scored against the twin's truth.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..config import load_robot
from ..io.atomic import write_atomic
from ..io.errors import OutputDirectoryError
from ..io.manifest import MANIFEST_FORMAT, Manifest, ManifestRun, manifest_json
from ..io.table import write_table
from .cli.progress import ProgressBar

__all__ = ["active_experiment"]


def _fin(v, nd: int = 4):
    return None if v is None or not np.isfinite(v) else round(float(v), nd)


def tracking_json(m) -> dict:
    """The tracking keys of ``sweep.json`` shared by both strategies, from a
    :class:`~palpate.control.metrics.TrackingMetrics` (%, mm, s, µs; non-finite → null)."""
    return {
        "force_rms_error_pct": _fin(m.force_rms_error_pct),
        "force_mean_error_pct": _fin(m.force_mean_error_pct),
        "path_error_mm": {"mean": _fin(m.path_error_mean_mm), "p95": _fin(m.path_error_p95_mm)},
        "probing_time_s": _fin(m.probing_time_s),
        "control_step_us": {"median": _fin(m.step_median_us), "p99": _fin(m.step_p99_us)},
    }


def active_experiment(out_dir, *, forces=(0.1, 0.3), budget: float = 30.0, phantom="phantom",
                      robot="stiff-flop", seed: int = 0, noise: bool = True, rate: float = 1000.0,
                      overwrite: bool = False, progress: bool = True, search=None) -> dict:
    """Run the active search on the twin and write it to ``out_dir``; returns sweep.json's dict.

    ``forces`` (F_low, F_high) [N]: each press ramps the normal force to F_high and k* is
    the slope over F_low..F_high; ``budget`` [s] of probing time; ``rate`` [Hz] the
    loop's; ``search`` a :class:`~palpate.control.search.SearchSettings` (default: the
    frozen one, with these forces and budget).
    """
    import dataclasses

    from ..control.controller import Phase
    from ..control.loop import run_loop
    from ..control.metrics import tracking_metrics
    from ..control.press import Press, PressController
    from ..control.search import Searcher, SearchSettings
    from ..sim import load_phantom
    from ..sim.plant import FixedPhantomPlant, PlantSetup

    f_lo, f_hi = (float(forces[0]), float(forces[1]))
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not overwrite)):
        raise OutputDirectoryError(f"{out}: exists and is not an empty directory; pass overwrite=True")
    rob = load_robot(robot) if isinstance(robot, (str, Path)) else robot
    ph = load_phantom(phantom) if isinstance(phantom, (str, Path)) else phantom
    s = search or SearchSettings()
    s = dataclasses.replace(s, force_low=f_lo, force_high=f_hi, budget=float(budget))
    setup = PlantSetup()
    settings = active_control_settings()
    searcher = Searcher(s)
    decide_wall = [0.0]

    def choose(results, t):
        w0 = time.perf_counter()
        try:
            return searcher(results, t)
        finally:
            decide_wall[0] += time.perf_counter() - w0

    plant = FixedPhantomPlant(rob, ph, setup, seed=seed, noise=noise)
    ctl = PressController(rob, Press(s.first, f_hi, f_lo), choose, setup.surface_height, settings)
    dt = 1.0 / rate
    max_time = budget + 10.0  # the last press and lift-off after the budget is reached
    bar = ProgressBar("always" if progress else "never", width=24)
    n_max = int(np.ceil(max_time / dt))
    t0 = time.perf_counter()
    try:
        trace = run_loop(ctl, plant, dt=dt, max_time=max_time,
                         on_step=lambda k: bar.update(k, n_max, description="active") if k % 200 == 0 else None)
        bar.finish()
    finally:
        bar.close()
    cols = plant.columns()
    set_fn = np.where(trace.target_kind == 3, trace.target[:, 2], np.nan)
    cols.update(set_x=trace.target[:, 0], set_y=trace.target[:, 1], set_fn=set_fn,
                control_phase=trace.phase.astype(np.int64))
    # scored: the force while held at F_high, the contact point while pressed (truth)
    hold = (trace.phase == int(Phase.SETTLE)) & np.isclose(set_fn, f_hi)
    scored_phase = np.where(hold, int(Phase.TRACK), -1)
    truth_xy = np.column_stack([cols["true_px"], cols["true_py"]])
    m = tracking_metrics(trace.t, scored_phase, trace.target[:, :2], set_fn, truth_xy, plant.normal_force,
                         trace.step_ns)
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for i, pr in enumerate(ctl.plan.lanes):
        rows = trace.lane == i
        if not rows.any():
            continue
        name = f"active-p{i + 1:02d}.csv"
        write_table(out / name, {k: v[rows] for k, v in cols.items()}, force=True)
        runs.append(ManifestRun(file=name, scenario=f"active-{f_lo:g}-{f_hi:g}N", repeat=1, probe="continuum",
                                pass_x=float(setup.origin[0]), line_x=float(pr.start[0] + setup.origin[0]),
                                samples=int(rows.sum())))
    man = Manifest(format=MANIFEST_FORMAT, generator="palpate sweep --strategy active", seed=seed, noise=noise,
                   robot=rob.model_dump(mode="json", exclude_none=True), phantom=ph.to_dict(),
                   surface_height=setup.surface_height, sample_rate=rate,
                   nodule={"x_t": ph.nodule.centre[0], "y_t": ph.nodule.centre[1]} if ph.nodule.enabled else None,
                   runs=runs)
    write_atomic(out / "manifest.json", manifest_json(man))
    doc = _document(ctl, searcher, trace, m, ph, setup, s, (f_lo, f_hi))
    doc.update(rate_hz=rate, seed=seed, noise=noise, decision_wall_s=round(decide_wall[0], 2),
               wall_time_s=round(time.perf_counter() - t0, 1), samples=int(trace.t.size))
    write_atomic(out / "sweep.json", json.dumps(doc, indent=2) + "\n")
    _report(out, doc, searcher, s, trace, set_fn, plant.normal_force, hold, setup.origin, ph)
    return doc


def _report(out: Path, doc, searcher, s, trace, set_fn, fn_true, hold, origin, ph) -> None:
    """index.html: the answer, the presses over the GP's final posterior, the force
    tracking (PNGs in figures/)."""
    from ..plot.active_report import active_html, fig_active_map
    from ..plot.figures import save_figure
    from ..plot.sweep_report import fig_force_tracking

    ox, oy = origin
    xs, ys, pts = s.grid()
    st = searcher.states[-1] if searcher.states else None
    if st is not None:
        mu, sd = st.posterior.predict(pts)
    else:  # no press finished: the prior
        from ..control.gp import fit_gp

        mu, sd = fit_gp(np.zeros((0, 2)), np.zeros(0), s.prior).predict(pts)
    pts_doc = doc["points"]
    targets = np.array([p["target_m"] for p in pts_doc], float).reshape(-1, 2)
    measured = np.array([p["measured_m"] if p["measured_m"] is not None else [np.nan, np.nan]
                         for p in pts_doc], float).reshape(-1, 2)
    nod = doc["nodule"]
    true_nod = (float(ph.nodule.centre[0]), float(ph.nodule.centre[1])) if ph.nodule.enabled else None
    sig = nod["centre_sigma_mm"]
    rad = nod["footprint_radius_mm"]
    fig = fig_active_map(xs + ox, ys + oy, mu.reshape(len(ys), len(xs)), sd.reshape(len(ys), len(xs)),
                         targets, measured, true_nod, tuple(nod["centre_m"]) if nod["centre_m"] else None,
                         None if sig is None else 1e-3 * sig, None if rad is None else 1e-3 * rad)
    figs = {"map": save_figure(fig, out / "figures" / "active_map")[0],
            "force": save_figure(fig_force_tracking(trace.t, set_fn, fn_true, trace.force, hold),
                                 out / "figures" / "force_tracking")[0]}
    write_atomic(out / "index.html", active_html(doc, figs))


def active_control_settings():
    """The controller's settings for presses (frozen with the search, docs/control.md §10):
    1 mm clearance above the last contact height and 1 mm lift, a 0.25 s ramp, a 0.05 s hold."""
    from ..control.settings import ControlSettings

    return ControlSettings(start_clearance=0.001, lift_height=0.001, force_ramp_time=0.25, settle_time=0.05)


def _document(ctl, searcher, trace, m, ph, setup, s, forces) -> dict:
    """sweep.json's dict (raster's keys, plus the search's)."""
    ox, oy = setup.origin
    st = searcher.states[-1] if searcher.states else None
    detected = bool(st is not None and st.detected)
    centre = None
    err = None
    if detected and st.footprint is not None:
        centre = [round(st.centre[0] + ox, 6), round(st.centre[1] + oy, 6)]
        if ph.nodule.enabled:
            err = round(1e3 * math.hypot(centre[0] - ph.nodule.centre[0], centre[1] - ph.nodule.centre[1]), 3)
    points = [{"target_m": [round(r.target[0] + ox, 6), round(r.target[1] + oy, 6)],
               "measured_m": None if not r.ok else [round(r.xy[0] + ox, 6), round(r.xy[1] + oy, 6)],
               "k_N_per_m": _fin(r.k, 2), "t_end_s": round(r.t_end, 3), "surface_found": r.found}
              for r in ctl.results]
    return {
        "strategy": "active",
        "force_command_N": [forces[0], forces[1]],
        **tracking_json(m),
        "scored_samples": m.tracking_samples,
        "nodule": {"detected": detected, "centre_m": centre, "error_mm": err,
                   "centre_sigma_mm": None if st is None else _fin(1e3 * st.centre_sigma, 3),
                   "footprint_radius_mm": None if st is None or st.footprint is None
                   else _fin(1e3 * st.footprint.theta[4], 3),
                   "contrast_lcb": None if st is None else _fin(st.lcb_max, 4),
                   "baseline_k_N_per_m": None if st is None else _fin(st.baseline_k, 1),
                   "peak_k_N_per_m": None if st is None else _fin(st.peak_k, 1)},
        "stop": searcher.stop_reason or ("vented" if trace.vented else "loop time"),
        "budget_s": s.budget,
        "presses": len(ctl.results),
        "points": points,
        "vented": bool(trace.vented), "flags": int(ctl.flags_latched),
        "lost_samples": int((~trace.received).sum()),
    }
