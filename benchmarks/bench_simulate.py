"""Benchmark: the paper's probing set simulated by the digital twin.

The set of Sadati et al. (RA-L 2020): scenarios I, II, III x 3 repeats with the
continuum appendage, plus the rigid probe (scenario IV, 3 repeats x 4 indentations),
each run with ~20 s of probing at 50 Hz. Targets on the project's 2-core machine:
<= 20 s in one process, and (issue 20) <= 5 s on every core (``--all-workers``, default
the machine's cores: the default of ``palpate simulate``; the files must be the same
bytes as the one-process run's, checked).

    .venv/bin/python benchmarks/bench_simulate.py [--probing 20] [--repeats 3] [--out DIR] [--quick] [--json OUT]

``--probing`` is the probing time per run after the 1 s approach; for more than the
default config's 15 s, the tissue block is lengthened in y so that every contact stays
on the phantom (the physics per sample is unchanged). The numba kernels are compiled
(or loaded from the cache) by a warm-up run before the timer starts.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path


def _machine() -> str:
    import numba
    import numpy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{platform.system()} {platform.release()}, {cpu}, {os.cpu_count()} cores; "
            f"Python {platform.python_version()}, numpy {numpy.__version__}, "
            f"numba {numba.__version__}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--probing", type=float, default=20.0, help="s of probing per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="output directory (default: a temporary one)")
    ap.add_argument("--workers", type=int, default=1,
                    help="processes simulating runs side by side (the files do not depend on it)")
    ap.add_argument("--all-workers", type=int, default=None,
                    help="processes of the second timed run (default: every core, 1 with --quick; "
                    "1: skip it)")
    ap.add_argument("--baseline-samples", type=int, default=None,
                    help="samples for the plain-scipy baseline (default 10, quick 2; 0: skip)")
    ap.add_argument("--quick", action="store_true",
                    help="a smoke run: 1 s of probing, 1 repeat, 2 baseline samples (indicative only)")
    ap.add_argument("--json", metavar="PATH", default=None, help="also write the results as JSON")
    ap.add_argument("--no-pin", action="store_true", help="accepted for run_all (this benchmark is not pinned)")
    args = ap.parse_args(argv)
    if args.quick:
        args.probing, args.repeats = min(args.probing, 1.0), 1
    if args.baseline_samples is None:
        args.baseline_samples = 2 if args.quick else 10
    if args.all_workers is None:
        args.all_workers = 1 if args.quick else (os.cpu_count() or 1)

    t_import = time.perf_counter()
    from palpate.app.simulate import simulate_experiment
    from palpate.config import load_robot
    from palpate.sim import load_phantom
    t_import = time.perf_counter() - t_import

    robot = load_robot("stiff-flop")
    ph = load_phantom("phantom")
    su = ph.setup
    duration = su.approach_time + args.probing
    travel = su.slider_speed * duration
    size = list(ph.tissue.size)
    # room for the slide plus the largest tip swing of the scenarios (~35 mm)
    size[1] = max(size[1], travel + 0.045)
    ph = ph.model_copy(update={
        "setup": su.model_copy(update={"duration": duration}),
        "tissue": ph.tissue.model_copy(update={"size": tuple(size)}),
    })
    scen = ("I", "II", "III", "IV")

    print(f"machine:  {_machine()}")
    print(f"settings: scenarios {' '.join(scen)}, {args.repeats} repeats, 1 pass, "
          f"{duration:g} s per run ({args.probing:g} s probing) at {su.sample_rate:g} Hz, "
          f"block {1e3 * size[1]:.0f} mm long, seed {args.seed}, sensor noise on, "
          f"{args.workers} worker process(es); load average {os.getloadavg()[0]:.1f}")

    with tempfile.TemporaryDirectory() as tmp:
        warm = time.perf_counter()
        warm_ph = ph.model_copy(update={"setup": ph.setup.model_copy(update={"duration": 0.5})})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            simulate_experiment(Path(tmp) / "warm", scenarios=scen, repeats=1, phantom=warm_ph,
                                robot=robot, progress=False)
        warm = time.perf_counter() - warm
        out = Path(args.out) if args.out else Path(tmp) / "bench"
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = simulate_experiment(out, scenarios=scen, repeats=args.repeats, phantom=ph,
                                      robot=robot, seed=args.seed, progress=False,
                                      force=args.out is not None, workers=args.workers)
        elapsed = time.perf_counter() - t0
        elapsed_all = same = None
        if args.all_workers > 1:
            out_all = Path(tmp) / "bench-all"
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                simulate_experiment(out_all, scenarios=scen, repeats=args.repeats, phantom=ph,
                                    robot=robot, seed=args.seed, progress=False,
                                    workers=args.all_workers)
            elapsed_all = time.perf_counter() - t0
            same = all((out / f.name).read_bytes() == f.read_bytes() for f in out_all.iterdir())

    s = res.summary
    n_cont = sum(r["probe"] == "continuum" for r in res.manifest["runs"])
    print(f"result:   {s['runs']} runs ({n_cont} continuum, {s['runs'] - n_cont} rigid), "
          f"{s['samples']} samples; invalid {s['invalid_samples']} (solver failures "
          f"{s['solver_failures']}, saturated {s['saturated_samples']}, off the block "
          f"{s['off_phantom_samples']}); {len(caught)} warnings")
    for w in caught:
        print(f"          warning: {w.message}")
    cont_samples = n_cont * ph.setup.n_samples
    print(f"time:     {elapsed:.2f} s ({1e3 * elapsed / max(cont_samples, 1):.3f} ms per "
          f"continuum sample; import {t_import:.2f} s, warm-up/JIT {warm:.2f} s not counted)")
    target, target_all = 20.0, 5.0
    print(f"target:   <= {target:g} s -> {'PASS' if elapsed <= target else 'FAIL'}"
          + (" (--quick: not the benchmark set)" if args.quick else ""))
    if elapsed_all is not None:
        print(f"all cores: {elapsed_all:.2f} s with {args.all_workers} processes (files the same "
              f"bytes as the one-process run's: {same}); target <= {target_all:g} s -> "
              f"{'PASS' if elapsed_all <= target_all else 'FAIL'}; load average now "
              f"{os.getloadavg()[0]:.1f}")
    ours_ms = base_ms = None
    n_ok = 0
    if args.baseline_samples > 0:
        ours_ms, base_ms, n_ok = _baseline(robot, ph, args.baseline_samples)
        print(f"baseline: plain scipy (root/hybr over solve_ivp DOP853 rtol 1e-7, the same contact "
              f"law), {n_ok}/{args.baseline_samples} samples converged: {base_ms:.1f} ms per "
              f"sample vs ours {ours_ms:.2f} ms on the same samples -> {base_ms / ours_ms:.0f}x; "
              f"the whole set would take ~{base_ms * cont_samples / 6e4:.0f} min")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(
            bench="simulate", quick=args.quick, machine=dict(text=_machine(), loadavg=list(os.getloadavg())),
            settings=dict(scenarios=scen, repeats=args.repeats, duration_s=duration, probing_s=args.probing,
                          sample_rate=su.sample_rate, workers=args.workers, seed=args.seed),
            runs=s["runs"], samples=s["samples"], continuum_samples=cont_samples, invalid=s["invalid_samples"],
            elapsed_s=elapsed, ms_per_continuum_sample=1e3 * elapsed / max(cont_samples, 1), target_s=target,
            all_workers=args.all_workers if elapsed_all is not None else None, elapsed_all_s=elapsed_all,
            all_files_identical=same, target_all_s=target_all,
            baseline_ms=base_ms, ours_ms=ours_ms, baseline_converged=n_ok, baseline_samples=args.baseline_samples,
            ratio=(base_ms / ours_ms) if base_ms and ours_ms else None), indent=2))
    # a benchmark reports its target; it does not fail on it (the machine may be loaded)
    return 0


def _baseline(robot, ph, n):
    """Per-sample time of one quasi-static contact solve, ours vs plain scipy, on ``n``
    consecutive samples of scenario III crossing the nut (settled pressures, warm starts)."""
    import numpy as np
    from scipy.optimize import root

    from palpate.rod import solve
    from palpate.rod.reference import ReferenceModel, reference_forward
    from palpate.sim import ContactLaw

    su = ph.setup
    p = np.array([-0.1, 0.0, 0.05]) * 101325.0  # III*, docs/model.md §10
    law = ContactLaw.from_phantom(ph, robot.tip.sphere_radius)
    # over the nut (y_t = c_y + s_y near its centre), where every sample changes the solution
    laws = [law.at(slider_y=0.092 + su.slider_speed * k / su.sample_rate) for k in range(n)]
    x = solve(robot, p, contact_law=laws[0]).base_wrench
    ours, X = [], []
    for b in laws:
        t0 = time.perf_counter()
        r = solve(robot, p, contact_law=b, x0=x)
        ours.append(time.perf_counter() - t0)
        x = r.base_wrench
        X.append(x)
    mdl = ReferenceModel(robot)
    base, n_ok = [], 0
    x = X[0]
    for k, b in enumerate(laws):
        x0 = np.asarray(x, dtype=float)

        def f(z, b=b, x0=x0):
            out = reference_forward(robot, x0 + z, p, rtol=1e-7, atol=1e-10, method="DOP853",
                                    model=mdl)
            if out["status"] != "ok":
                return np.full(6, 1e3)
            return out["tip_wrench"] - b(out["contact"], out["tip_frame"])

        t0 = time.perf_counter()
        sol = root(f, np.zeros(6), method="hybr", options=dict(xtol=1e-12, eps=1e-14))
        base.append(time.perf_counter() - t0)
        x = x0 + sol.x
        n_ok += bool(np.abs(x - X[k]).max() < 1e-6)
    return 1e3 * float(np.median(ours)), 1e3 * float(np.median(base)), n_ok


if __name__ == "__main__":
    sys.exit(main())
