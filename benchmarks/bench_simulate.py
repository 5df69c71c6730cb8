"""Benchmark: the paper's probing set simulated by the digital twin.

The set of Sadati et al. (RA-L 2020): scenarios I, II, III x 3 repeats with the
continuum appendage, plus the rigid probe (scenario IV, 3 repeats x 4 indentations),
each run with ~20 s of probing at 50 Hz. Target: <= 20 s on the project's 2-core
machine.

    .venv/bin/python benchmarks/bench_simulate.py [--probing 20] [--repeats 3] [--out DIR]

``--probing`` is the probing time per run after the 1 s approach; for more than the
default config's 15 s, the tissue block is lengthened in y so that every contact stays
on the phantom (the physics per sample is unchanged). The numba kernels are compiled
(or loaded from the cache) by a warm-up run before the timer starts.
"""

from __future__ import annotations

import argparse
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
    args = ap.parse_args(argv)

    t_import = time.perf_counter()
    from palpate.config import load_robot
    from palpate.sim import load_phantom, simulate_experiment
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
          f"block {1e3 * size[1]:.0f} mm long, seed {args.seed}, sensor noise on")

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
                                      force=args.out is not None)
        elapsed = time.perf_counter() - t0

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
    target = 20.0
    print(f"target:   <= {target:g} s -> {'PASS' if elapsed <= target else 'FAIL'}")
    return 0 if elapsed <= target else 1


if __name__ == "__main__":
    sys.exit(main())
