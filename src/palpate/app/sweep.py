"""``palpate sweep``: palpation without the slider, on the twin (docs/control.md).

The twin's fixed-phantom plant (:mod:`palpate.sim.plant`) and the hybrid controller
(:mod:`palpate.control`) run in one loop at ``--rate``; the controller sees only the
noisy base reading and pressures. Writes one run file per lane (today's continuum
columns plus the pump commands and the set-points), ``manifest.json`` and
``sweep.json`` (the figures, scored against the twin's truth). ``--strategy active``
runs the active search instead (:mod:`.sweep_active`).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from ..config import load_robot
from ..io.atomic import write_atomic
from ..io.errors import OutputDirectoryError
from ..io.manifest import MANIFEST_FORMAT, Manifest, ManifestRun, manifest_json
from ..io.table import write_table
from .cli.argtypes import int_at_least, positive_float
from .cli.errors import EXIT_OK, UserError
from .cli.progress import ProgressBar
from .sweep_active import tracking_json

__all__ = ["NAME", "HELP", "configure", "run", "sweep_experiment", "DEFAULT_FORCES"]

#: the default set-points [N]: two that both hold (docs/control.md §6) and whose
#: indentations differ by more than the imaging's 0.3 mm (stiffness.min_delta_indentation)
DEFAULT_FORCES = (0.1, 0.3)

NAME = "sweep"
HELP = "force-controlled sweeps by the appendage's pressures, on the twin (no slider)"
DESCRIPTION = (
    "Palpate a fixed phantom of the twin by the appendage's own pressures: each lane is "
    "approached, swept at a force set-point (hybrid force/position control through the "
    "base-reading estimator) and lifted off. Writes a run file per lane, manifest.json "
    "and sweep.json (force RMS error, path error, probing time, control step time). "
    "See docs/control.md.")


def _lanes(n: int, spacing: float, y_half: float, forces):
    """Raster lanes in the base frame (``palpate control``'s plan): x = (k - (n-1)/2) *
    spacing, each along +y from -y_half to +y_half, once per force."""
    from ..control.settings import raster_plan

    xs = (np.arange(n) - (n - 1) / 2.0) * spacing
    return xs, raster_plan(xs, (-y_half, y_half), forces, 0.0)


def sweep_experiment(out_dir, *, forces=DEFAULT_FORCES, lanes: int = 5, lane_spacing: float = 0.004,
                     y_half: float = 0.016, repeats: int = 2, phantom="phantom", robot="stiff-flop",
                     seed: int = 0, noise: bool = True, rate: float = 1000.0, reality=None,
                     calibration=None, pressure_tare: bool = False, overwrite: bool = False, progress: bool = True,
                     image: bool = True) -> dict:
    """Run a raster sweep on the twin, image it and write it to ``out_dir``; returns
    sweep.json's dict.

    Lanes run along ±y (base frame; phantom ``y_t = c_y + origin_y``), ``lanes`` of them
    ``lane_spacing`` [m] apart, each from ``-y_half`` to ``+y_half`` [m], swept
    ``repeats`` times at every force of ``forces`` [N] (:func:`palpate.control.sweep_lane.lane_plan`);
    ``rate`` [Hz] is the loop's (plant and controller) rate; ``reality`` the twin's
    ``[reality]`` (None: the phantom's; the controller and the imaging are given the
    config). ``calibration``: a calibrated robot config (``palpate calibrate``'s TOML, a
    path or a :class:`RobotConfig`) that the controller, the imaging and the manifest use
    instead of ``robot``: its set-up tables map the raw channels as the estimation stage
    maps a slider run's (docs/control.md §2); the twin still simulates ``robot`` (under
    ``reality``). ``pressure_tare``: the controller zeroes the pressure transmitters at the
    vent while it tares (their per-run offsets; ``ControlSettings.pressure_tare``).
    ``image``: estimate and image the runs (``imaging/``, the nodule answer).
    """
    from ..control.metrics import tracking_metrics
    from ..control.settings import ControlSettings
    from ..control.sweep_lane import lane_runs, lane_time, raster_lanes, sweep_lanes
    from ..sim import load_phantom
    from ..sim.plant import FixedPhantomPlant, PlantSetup

    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not overwrite)):
        raise OutputDirectoryError(f"{out}: exists and is not an empty directory; pass overwrite=True")
    rob = load_robot(robot) if isinstance(robot, (str, Path)) else robot
    cal = _calibrated(calibration, rob)
    est_rob = cal if cal is not None else rob  # what the controller and the imaging are given
    ph = load_phantom(phantom) if isinstance(phantom, (str, Path)) else phantom
    setup = PlantSetup()
    xs = (np.arange(lanes) - (lanes - 1) / 2.0) * lane_spacing
    plan = raster_lanes(xs, (-y_half, y_half), forces, setup.surface_height, repeats=repeats)
    settings = ControlSettings(pressure_tare=pressure_tare)
    plant = FixedPhantomPlant(rob, ph, setup, seed=seed, noise=noise, reality=reality)
    bar = ProgressBar("always" if progress else "never", width=24)
    n_max = int(np.ceil(lane_time(plan.plan, settings) * rate))
    t0 = time.perf_counter()
    try:
        rec = sweep_lanes(est_rob, plant, plan, settings=settings, rate=rate,
                          on_step=lambda k: bar.update(k, n_max, description="sweep") if k % 200 == 0 else None)
        bar.finish()
    finally:
        bar.close()
    trace = rec.trace
    cols = plant.columns()
    runs = lane_runs(rec, cols, setup.origin)
    set_fn = np.where(trace.target_kind == 3, trace.target[:, 2], np.nan)
    truth_xy = np.column_stack([cols["true_px"], cols["true_py"]])
    fn_true = plant.normal_force
    m = tracking_metrics(trace.t, trace.phase, trace.target[:, :2], set_fn, truth_xy, fn_true, trace.step_ns)
    out.mkdir(parents=True, exist_ok=True)
    for r in runs:
        write_table(out / r.info.name, r.columns, force=True)
    true_nod = (float(ph.nodule.centre[0]), float(ph.nodule.centre[1])) if ph.nodule.enabled else None
    rdoc = _reality_doc(ph, reality)
    man = Manifest(format=MANIFEST_FORMAT, generator="palpate sweep", seed=seed, noise=noise,
                   robot=est_rob.model_dump(mode="json", exclude_none=True), phantom=ph.to_dict(),
                   surface_height=setup.surface_height, sample_rate=rate,
                   nodule={"x_t": true_nod[0], "y_t": true_nod[1]} if true_nod else None,
                   **({"reality": rdoc} if rdoc else {}),
                   runs=[ManifestRun(file=r.info.name, scenario=r.info.scenario, repeat=r.info.repeat,
                                     probe="continuum", pass_x=r.info.pass_x, line_x=r.info.line_x,
                                     samples=len(r.columns["t"])) for r in runs])
    write_atomic(out / "manifest.json", manifest_json(man))
    doc = {
        "strategy": "raster",
        "force_command_N": [float(f) for f in forces],
        "repeats": repeats,
        **tracking_json(m),
        "tracking_samples": m.tracking_samples,
        "lanes": len(plan.plan.lanes), "lanes_missed": list(rec.missed_lanes),
        "vented": bool(trace.vented), "flags": int(rec.flags),
        "lost_samples": int((~trace.received).sum()),
        "calibration": None if calibration is None else (
            str(calibration) if isinstance(calibration, (str, Path)) else "<RobotConfig>"),
        "pressure_tare": pressure_tare,
        "pressure_offsets_Pa": [round(v, 1) for v in rec.pressure_offsets] if pressure_tare else None,
        "rate_hz": rate, "seed": seed, "noise": noise, "reality": (rdoc or {}).get("config", {}).get("name", "none"),
        "nodule": {"detected": None, "centre_m": None, "error_mm": None, "true_centre_m": true_nod,
                   "note": "not imaged (image=False)"},
        "samples": int(trace.t.size),
    }
    core = None
    if image:
        core = _image(runs, est_rob, man, out)
        doc["nodule"] = _nodule(core, true_nod)
        doc["imaging_report"] = "imaging/index.html"
    doc["wall_time_s"] = round(time.perf_counter() - t0, 1)
    write_atomic(out / "sweep.json", json.dumps(doc, indent=2) + "\n")
    _report(out, doc, core, rec, runs, cols, set_fn, fn_true, setup.origin, true_nod)
    return doc


def _calibrated(calibration, nominal):
    """The calibrated config (None: none given). A path is read by the one config reader
    (errors name the file and key); it must describe the appendage of ``nominal`` (same
    segment count and lengths), since the twin simulates that one."""
    if calibration is None:
        return None
    from ..config import RobotConfig

    if isinstance(calibration, RobotConfig):
        cal, src = calibration, "calibration"
    else:
        cal, src = load_robot(calibration), str(calibration)
    if abs(cal.straight_length - nominal.straight_length) > 1e-3:
        raise UserError(f"{src}: its appendage is {1e3 * cal.straight_length:.1f} mm long straight, the "
                        f"robot's {1e3 * nominal.straight_length:.1f} mm: a calibration of another robot")
    if tuple(cal.pressure.pairs) != (1, 2, 3):
        raise UserError(f"{src}: [pressure] pairs = {list(cal.pressure.pairs)}: the controller commands the "
                        "pairs in channel order and needs pairs = [1, 2, 3]")
    return cal


def _reality_doc(ph, reality) -> dict | None:
    """The manifest's ``reality`` record (None: the twin is the config)."""
    from ..sim.reality import load_reality

    cfg = ph.reality if reality is None else load_reality(reality)
    return None if cfg.is_none else {"config": cfg.model_dump(mode="json", exclude_none=True)}


def _image(runs, rob, man, out: Path):
    """Estimate the runs (the estimation stage, the config robot) and image them
    (``palpate image``'s job, into ``out/imaging``); returns the imaging core."""
    from ..estimation import estimate_runs
    from ..imaging import ImagingSettings
    from .image import image_estimated

    s = ImagingSettings()
    est, warns = estimate_runs([r.record for r in runs], rob, s.for_estimation)
    res = image_estimated(list(est), man, out / "manifest.json", out / "imaging", s, progress=False,
                          warnings=warns, links=[("the sweep's report", "../index.html")])
    return res.core


def _nodule(core, true_nod) -> dict:
    n = core.nodule
    c = [float(v) for v in n.centre] if n.detected and n.centre is not None else None
    err = (round(1e3 * float(np.hypot(c[0] - true_nod[0], c[1] - true_nod[1])), 3)
           if c is not None and true_nod is not None else None)
    return {"detected": bool(n.detected), "centre_m": c, "error_mm": err, "true_centre_m": true_nod,
            "map": n.map_name, "confidence": round(float(n.confidence), 4), "reason": n.reason}


def _report(out: Path, doc, core, rec, runs, cols, set_fn, fn_true, origin, true_nod) -> None:
    """index.html: the answer, the paths over the maps, the force tracking (PNGs in figures/)."""
    from ..control.controller import Phase
    from ..plot.figures import save_figure
    from ..plot.sweep_report import fig_force_tracking, fig_sweep_paths, sweep_html

    tr = rec.trace
    ox, oy = origin
    trk = tr.phase == int(Phase.TRACK)
    planned = [((ln.start[0] + ox, ln.start[1] + oy), (ln.end[0] + ox, ln.end[1] + oy)) for ln in rec.plan.plan.lanes]
    actual, est = [], []
    for i in range(len(rec.plan.plan.lanes)):
        rows = trk & (tr.lane == i)
        actual.append(np.column_stack([cols["true_px"][rows] + ox, cols["true_py"][rows] + oy]))
        est.append(np.column_stack([tr.contact[rows, 0] + ox, tr.contact[rows, 1] + oy]))
    found = tuple(doc["nodule"]["centre_m"]) if doc["nodule"].get("centre_m") else None
    figs = {"paths": save_figure(fig_sweep_paths(core, planned, actual, est, true_nod, found),
                                 out / "figures" / "sweep_paths")[0],
            "force": save_figure(fig_force_tracking(tr.t, set_fn, fn_true, tr.force, trk),
                                 out / "figures" / "force_tracking")[0]}
    links = [("the imaging report of these runs (maps, k*, C, the detection)", "imaging/index.html")] if core else []
    write_atomic(out / "index.html", sweep_html(doc, figs, links))


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output directory (new or empty)")
    p.add_argument("--strategy", choices=("raster", "active"), default="raster",
                   help="raster lanes (default), or active: two-force presses chosen by a GP search "
                        "(docs/control.md §10)")
    p.add_argument("--force", dest="forces", nargs="+", type=positive_float, default=list(DEFAULT_FORCES),
                   metavar="N", help="normal-force set-points [N]; each lane is swept at each, two or more "
                   f"give the two-force k* (default {' '.join(f'{f:g}' for f in DEFAULT_FORCES)}); active: "
                   "F_LOW F_HIGH of each press")
    p.add_argument("--budget", type=positive_float, default=30.0, metavar="S",
                   help="active: probing time [s] after which the search says 'no nodule' (default 30)")
    p.add_argument("--repeats", type=int_at_least(1, "positive"), default=2,
                   help="sweeps per lane and set-point, alternately along +y and -y (default 2: the C map's "
                   "standard error needs two)")
    p.add_argument("--reality", default=None, metavar="NAME",
                   help="the twin's [reality]: none, a preset (tmtdyn) or a TOML file (docs/simulator.md §7); "
                   "the controller and the imaging are given the robot config (or --calibration)")
    p.add_argument("--calibration", default=None, metavar="TOML",
                   help="a calibrated robot config (palpate calibrate's output, e.g. of palpate simulate-rig's "
                   "recording): the controller and the imaging apply its tables ([bias], [mount], [pressure], "
                   "modulus, ...) while the twin simulates --robot")
    p.add_argument("--pressure-tare", action="store_true",
                   help="zero the pressure transmitters at the vent while taring (their per-run offsets, "
                   "docs/control.md §2)")
    p.add_argument("--no-image", dest="image", action="store_false", help="sweep only: no imaging, no nodule answer")
    p.add_argument("--lanes", type=int_at_least(1, "positive"), default=5, help="number of lanes (default 5)")
    p.add_argument("--lane-spacing", type=positive_float, default=0.004, metavar="M",
                   help="[m] between lanes (default 0.004)")
    p.add_argument("--half-length", type=positive_float, default=0.016, metavar="M",
                   help="[m] each lane runs from -M to +M along y (default 0.016: past the nut's "
                   "7 mm radius by more than its width, the matched filter's background)")
    p.add_argument("--phantom", default="phantom", help="phantom config (default: the built-in)")
    p.add_argument("--robot", default="stiff-flop", help="robot config (default stiff-flop)")
    p.add_argument("--seed", type=int_at_least(0, "non-negative"), default=0)
    p.add_argument("--rate", type=positive_float, default=1000.0, help="loop rate [Hz] (default 1000)")
    p.add_argument("--no-noise", dest="noise", action="store_false", help="ideal sensors")
    p.add_argument("--overwrite", action="store_true", help="write into a non-empty DIR")
    p.add_argument("--quiet", "-q", action="store_true")


def run(args: argparse.Namespace) -> int:
    if args.strategy == "active":
        return _run_active(args)
    doc = sweep_experiment(args.out, forces=tuple(args.forces), lanes=args.lanes,
                           lane_spacing=args.lane_spacing, y_half=args.half_length, repeats=args.repeats,
                           phantom=args.phantom, robot=args.robot, seed=args.seed, noise=args.noise,
                           rate=args.rate, reality=args.reality, calibration=args.calibration,
                           pressure_tare=args.pressure_tare,
                           overwrite=args.overwrite,
                           progress=not args.quiet, image=args.image)
    if not args.quiet:
        print(f"swept {doc['lanes']} lanes in {doc['probing_time_s']} s of probing: force RMS error "
              f"{doc['force_rms_error_pct']} %, path error {doc['path_error_mm']['mean']} mm mean "
              f"({doc['path_error_mm']['p95']} mm p95), control step {doc['control_step_us']['median']} µs "
              f"median, {doc['control_step_us']['p99']} µs p99; {_nodule_words(doc['nodule'])}; "
              f"report: {Path(args.out) / 'index.html'}")
    return EXIT_OK


def _run_active(args: argparse.Namespace) -> int:
    from .sweep_active import active_experiment

    forces = tuple(args.forces)
    if args.calibration is not None or args.pressure_tare:
        raise UserError("--calibration and --pressure-tare are not applied by the active search yet; "
                        "use them with --strategy raster")
    if len(forces) != 2 or not forces[0] < forces[1]:
        raise UserError(f"--force: the active search needs two set-points F_LOW < F_HIGH, got {list(forces)}")
    doc = active_experiment(args.out, forces=forces, budget=args.budget, phantom=args.phantom, robot=args.robot,
                            seed=args.seed, noise=args.noise, rate=args.rate, overwrite=args.overwrite,
                            progress=not args.quiet)
    if not args.quiet:
        nod = doc["nodule"]
        answer = (f"nodule at {nod['centre_m']} m (centre σ {nod['centre_sigma_mm']} mm)" if nod["detected"]
                  else "no nodule")
        print(f"active search: {answer} after {doc['presses']} presses in {doc['probing_time_s']} s of "
              f"probing (stop: {doc['stop']}); force RMS error {doc['force_rms_error_pct']} %, path error "
              f"{doc['path_error_mm']['mean']} mm mean; wrote {args.out}")
    return EXIT_OK


def _nodule_words(n: dict) -> str:
    if n.get("detected") is None:
        return "not imaged"
    if not n["detected"]:
        return "no nodule found"
    c = n["centre_m"]
    err = f", {n['error_mm']:.2f} mm off" if n.get("error_mm") is not None else ""
    return f"nodule at (x_t, y_t) = ({1e3 * c[0]:.1f}, {1e3 * c[1]:.1f}) mm{err}"
