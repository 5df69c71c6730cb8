"""`palpate estimate` end to end on a large run CSV (read, estimate on all cores, write), vs scipy.

A run file of 1,000,000 rows (``--quick``: 20,000) is made from realistic base readings
(shot from random tip loads, tiled), then ``palpate estimate RUN -o OUT`` is timed as a
fresh process, start to finish (the numba cache is warmed first by a small file). The
breakdown (read / estimate / write) comes from the same run in this process. Baseline:
the plain scipy estimator (palpate.rod.reference.reference_forward, one sample at a
time) on a subsample, its I/O not counted (which favours it). Target: >= 100,000
samples/s end to end on this 2-core machine and >= 1000x the baseline.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
# all cores here (_common defaults the one-core benchmarks to one thread)
os.environ.setdefault("NUMBA_NUM_THREADS", str(os.cpu_count() or 1))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402

TARGET_RATE, TARGET_RATIO = 100_000, 1000


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    p.add_argument("--rows", type=int, default=None, help="rows of the run file (default 1,000,000)")
    p.add_argument("--baseline", metavar="METHOD:RTOL", default="DOP853:1e-6",
                   help="solve_ivp setting of the baseline (default DOP853:1e-6, bench_estimate's pick)")
    args = p.parse_args(argv)
    args.no_pin = True  # all cores
    info = cm.start(args, "bench_estimate_e2e: palpate estimate end to end")
    from palpate.estimation import estimate_file
    from palpate.estimation.stream import STREAM_MIN_BYTES
    from palpate.io import write_run

    n = args.rows or (20_000 if args.quick else 1_000_000)
    rob = cm.robot()
    W, P, _, dropped = cm.realistic_inputs(rob, 300, args.seed)
    env = dict(os.environ)
    env.pop("OMP_NUM_THREADS", None)
    import numba

    with tempfile.TemporaryDirectory() as d:
        run = Path(d) / "run.csv"
        t0 = time.perf_counter()
        write_run(run, np.arange(n) * 1e-3, cm.tiled(P, n), cm.tiled(W, n))
        t_make = time.perf_counter() - t0
        size = run.stat().st_size
        print(f"settings: {n:,} rows ({len(W)} unique inputs tiled), {size / 1e6:.0f} MB CSV written in "
              f"{t_make:.1f} s; default tolerances; {os.cpu_count()} cores")
        small = Path(d) / "small.csv"
        write_run(small, np.arange(50) * 1e-3, P[:50], W[:50])
        cmd = [sys.executable, "-m", "palpate", "estimate"]
        subprocess.run([*cmd, str(small), "-o", str(Path(d) / "s.csv"), "-q", "--force"], check=True, env=env)
        t0 = time.perf_counter()
        subprocess.run([*cmd, str(run), "-o", str(Path(d) / "out.csv"), "-q", "--force",
                        "--progress", "never"], check=True, env=env)
        wall = time.perf_counter() - t0
        rate = n / wall
        import resource

        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        print(f"palpate estimate, fresh process, start to finish: {wall:.2f} s = {rate:,.0f} samples/s "
              f"(target >= {TARGET_RATE:,}: {'PASS' if rate >= TARGET_RATE else 'FAIL'}); peak memory "
              f"{peak_mb:,.0f} MB ({'streamed' if size >= STREAM_MIN_BYTES else 'whole file'}: files of "
              f">= {STREAM_MIN_BYTES >> 20} MB are streamed; --rows 10000000 for the 10M-row case)")
        # breakdown, in this process (numba threads: what this process got)
        t0 = time.perf_counter()
        s = estimate_file(run, Path(d) / "out2.csv", rob, force=True)
        total = time.perf_counter() - t0
        io_s = s.elapsed - s.estimate_time
        print(f"  in-process breakdown: total {total:.2f} s; estimation {s.estimate_time:.2f} s "
              f"({n / s.estimate_time:,.0f}/s on {numba.get_num_threads()} threads); read + write "
              f"{io_s:.2f} s; status {s.status_counts}")

    nb = 5 if args.quick else 50
    method, rtol_b, dt = cm.baseline_times(rob, W, P, args.baseline, nb)
    base_rate = 1.0 / float(np.mean(dt))
    ratio = rate / base_rate
    print(f"baseline: scipy reference_forward ({method} rtol {rtol_b:g}) on {nb} samples: "
          f"{base_rate:,.0f} samples/s (no I/O); ratio end to end / baseline {ratio:,.0f}x "
          f"(target >= {TARGET_RATIO}x: {'PASS' if ratio >= TARGET_RATIO else 'FAIL'})")
    cm.write_json(args, dict(bench="estimate_e2e", machine=info, quick=args.quick,
                             settings=dict(rows=n, unique=len(W), dropped=dropped, csv_bytes=size),
                             wall_s=wall, rate=rate, peak_mb=peak_mb, estimate_s=s.estimate_time, io_s=io_s,
                             threads=numba.get_num_threads(), baseline_rate=base_rate, ratio=ratio))


if __name__ == "__main__":
    main()
