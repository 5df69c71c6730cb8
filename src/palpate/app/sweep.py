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

__all__ = ["NAME", "HELP", "configure", "run", "sweep_experiment"]

NAME = "sweep"
HELP = "force-controlled sweeps by the appendage's pressures, on the twin (no slider)"
DESCRIPTION = (
    "Palpate a fixed phantom of the twin by the appendage's own pressures: each lane is "
    "approached, swept at a force set-point (hybrid force/position control through the "
    "base-reading estimator) and lifted off. Writes a run file per lane, manifest.json "
    "and sweep.json (force RMS error, path error, probing time, control step time). "
    "See docs/control.md.")


def _lanes(n: int, spacing: float, y_half: float, forces):
    """Raster lanes in the base frame: x = (k - (n-1)/2) * spacing, y from -y_half to +y_half."""
    from ..control.settings import raster_plan

    xs = (np.arange(n) - (n - 1) / 2.0) * spacing
    return xs, raster_plan(xs, (-y_half, y_half), forces, 0.0)


def sweep_experiment(out_dir, *, forces=(0.3,), lanes: int = 5, lane_spacing: float = 0.003,
                     y_half: float = 0.008, phantom="phantom", robot="stiff-flop", seed: int = 0,
                     noise: bool = True, rate: float = 1000.0, overwrite: bool = False,
                     progress: bool = True) -> dict:
    """Run a raster sweep on the twin and write it to ``out_dir``; returns sweep.json's dict.

    Lanes run along +y (base frame; phantom ``y_t = c_y + origin_y``), ``lanes`` of them
    ``lane_spacing`` [m] apart, each from ``-y_half`` to ``+y_half`` [m], once per force
    of ``forces`` [N]; ``rate`` [Hz] is the loop's (plant and controller) rate.
    """
    from ..control.controller import HybridController
    from ..control.loop import run_loop
    from ..control.metrics import tracking_metrics
    from ..control.settings import ControlSettings, SweepPlan
    from ..sim import load_phantom
    from ..sim.plant import FixedPhantomPlant, PlantSetup

    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not overwrite)):
        raise OutputDirectoryError(f"{out}: exists and is not an empty directory; pass overwrite=True")
    rob = load_robot(robot) if isinstance(robot, (str, Path)) else robot
    ph = load_phantom(phantom) if isinstance(phantom, (str, Path)) else phantom
    setup = PlantSetup()
    _, plan0 = _lanes(lanes, lane_spacing, y_half, forces)
    plan = SweepPlan(plan0.lanes, setup.surface_height)
    settings = ControlSettings()
    plant = FixedPhantomPlant(rob, ph, setup, seed=seed, noise=noise)
    ctl = HybridController(rob, plan, settings)
    dt = 1.0 / rate
    lane_time = 1.0 + sum(ln.length / settings.sweep_speed + 6.0 for ln in plan.lanes)
    bar = ProgressBar("always" if progress else "never", width=24)
    n_max = int(np.ceil(lane_time / dt))
    t0 = time.perf_counter()
    try:
        trace = run_loop(ctl, plant, dt=dt, max_time=lane_time,
                         on_step=lambda k: bar.update(k, n_max, description="sweep") if k % 200 == 0 else None)
        bar.finish()
    finally:
        bar.close()
    cols = plant.columns()
    n = trace.t.size
    set_fn = np.where(trace.target_kind == 3, trace.target[:, 2], np.nan)
    cols.update(set_x=trace.target[:, 0], set_y=trace.target[:, 1], set_fn=set_fn,
                control_phase=trace.phase.astype(np.int64))
    truth_xy = np.column_stack([cols["true_px"], cols["true_py"]])
    fn_true = plant.normal_force
    m = tracking_metrics(trace.t, trace.phase, trace.target[:, :2], set_fn, truth_xy, fn_true, trace.step_ns)
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for i, ln in enumerate(plan.lanes):
        rows = trace.lane == i
        if not rows.any():
            continue
        name = f"sweep-l{i + 1:02d}-F{ln.force:g}.csv"
        write_table(out / name, {k: v[rows] for k, v in cols.items()}, force=True)
        runs.append(ManifestRun(file=name, scenario=f"sweep-{ln.force:g}N", repeat=1, probe="continuum",
                                pass_x=float(setup.origin[0]), line_x=float(ln.start[0] + setup.origin[0]),
                                samples=int(rows.sum())))
    man = Manifest(format=MANIFEST_FORMAT, generator="palpate sweep", seed=seed, noise=noise,
                   robot=rob.model_dump(mode="json", exclude_none=True), phantom=ph.to_dict(),
                   surface_height=setup.surface_height, sample_rate=rate,
                   nodule={"x_t": ph.nodule.centre[0], "y_t": ph.nodule.centre[1]} if ph.nodule.enabled else None,
                   runs=runs)
    write_atomic(out / "manifest.json", manifest_json(man))
    fin = lambda v: None if not np.isfinite(v) else round(float(v), 4)  # noqa: E731
    doc = {
        "strategy": "raster",
        "force_command_N": [float(f) for f in forces],
        "force_rms_error_pct": fin(m.force_rms_error_pct),
        "force_mean_error_pct": fin(m.force_mean_error_pct),
        "path_error_mm": {"mean": fin(m.path_error_mean_mm), "p95": fin(m.path_error_p95_mm)},
        "probing_time_s": fin(m.probing_time_s),
        "control_step_us": {"median": fin(m.step_median_us), "p99": fin(m.step_p99_us)},
        "tracking_samples": m.tracking_samples,
        "lanes": len(plan.lanes), "lanes_missed": list(ctl.missed_lanes),
        "vented": bool(trace.vented), "flags": int(ctl.flags_latched),
        "lost_samples": int((~trace.received).sum()),
        "rate_hz": rate, "seed": seed, "noise": noise,
        # imaging from sweeps (issue 21 item 3) is not built: no nodule answer is made up
        "nodule": {"detected": None, "centre_m": None, "error_mm": None,
                   "note": "imaging from sweeps is not built yet"},
        "wall_time_s": round(time.perf_counter() - t0, 1),
        "samples": n,
    }
    write_atomic(out / "sweep.json", json.dumps(doc, indent=2) + "\n")
    return doc


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output directory (new or empty)")
    p.add_argument("--strategy", choices=("raster", "active"), default="raster",
                   help="raster lanes (default), or active: two-force presses chosen by a GP search "
                        "(docs/control.md §9)")
    p.add_argument("--force", dest="forces", nargs="+", type=positive_float, default=[0.3], metavar="N",
                   help="normal-force set-points [N]; each lane is swept at each (default 0.3); active: "
                        "F_LOW F_HIGH of each press (default 0.1 0.3)")
    p.add_argument("--budget", type=positive_float, default=30.0, metavar="S",
                   help="active: probing time [s] after which the search says 'no nodule' (default 30)")
    p.add_argument("--lanes", type=int_at_least(1, "positive"), default=5, help="number of lanes (default 5)")
    p.add_argument("--lane-spacing", type=positive_float, default=0.003, metavar="M",
                   help="[m] between lanes (default 0.003)")
    p.add_argument("--half-length", type=positive_float, default=0.008, metavar="M",
                   help="[m] each lane runs from -M to +M along y (default 0.008)")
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
                           lane_spacing=args.lane_spacing, y_half=args.half_length, phantom=args.phantom,
                           robot=args.robot, seed=args.seed, noise=args.noise, rate=args.rate,
                           overwrite=args.overwrite, progress=not args.quiet)
    if not args.quiet:
        print(f"swept {doc['lanes']} lanes in {doc['probing_time_s']} s of probing: force RMS error "
              f"{doc['force_rms_error_pct']} %, path error {doc['path_error_mm']['mean']} mm mean "
              f"({doc['path_error_mm']['p95']} mm p95), control step {doc['control_step_us']['median']} µs "
              f"median, {doc['control_step_us']['p99']} µs p99; wrote {args.out}")
    return EXIT_OK


def _run_active(args: argparse.Namespace) -> int:
    from .sweep_active import active_experiment

    forces = tuple(args.forces) if args.forces != [0.3] else (0.1, 0.3)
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
