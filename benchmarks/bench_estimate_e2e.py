"""`palpate estimate` end to end on a large run CSV (read, estimate on all cores, write), vs scipy.

A run file of 1,000,000 rows (``--quick``: 50,000) is made from realistic base readings
(shot from random tip loads, tiled), then ``palpate estimate RUN -o OUT`` is timed as a
fresh process, start to finish (the numba cache is warmed first by a small file), with its
peak memory (the child's own maximum resident set). The breakdown (CPU seconds of parsing,
estimation and formatting, the start-up) comes from the same run in this process.
``--full`` adds the 10,000,000-row file (about 1.9 GB, written block by block and deleted
afterwards; a few minutes): peak memory at most 1 GB and the same throughput. Baseline:
the plain scipy estimator (palpate.rod.reference.reference_forward, one sample at a time)
on a subsample, its I/O not counted (which favours it). Targets (issue 20): >= 200,000
samples/s end to end on this 2-core machine and >= 1500x the baseline.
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

TARGET_RATE, TARGET_RATIO, TARGET_PEAK_MB = 200_000, 1500, 1024


def write_big_run(path: Path, n: int, W: np.ndarray, P: np.ndarray, block: int = 500_000) -> None:
    """A run file of ``n`` rows (``W``, ``P`` tiled, t = row · 1 ms) written block by block."""
    from palpate.io.arrow import csv_header
    from palpate.io.columns import REQUIRED_COLUMNS
    from palpate.io.csvfast import format_rows, plan_rows

    with open(path, "wb") as f:
        f.write(csv_header(REQUIRED_COLUMNS))
        for lo in range(0, n, block):
            hi = min(n, lo + block)
            idx = np.arange(lo, hi) % len(W)
            cols = [np.arange(lo, hi) * 1e-3, *(P[idx, k] for k in range(3)), *(W[idx, k] for k in range(6))]
            f.write(format_rows(plan_rows(cols), 0, hi - lo))


def timed_child(cmd: list[str], env: dict) -> tuple[float, float, float]:
    """(wall s, CPU s, peak resident MB) of one child process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    p.add_argument("--rows", type=int, default=None, help="rows of the run file (default 1,000,000)")
    p.add_argument("--full", action="store_true", help="also the 10,000,000-row file (peak memory, a few minutes)")
    p.add_argument("--baseline", metavar="METHOD:RTOL", default="DOP853:1e-6",
                   help="solve_ivp setting of the baseline (default DOP853:1e-6, bench_estimate's pick)")
    args = p.parse_args(argv)
    args.no_pin = True  # all cores
    info = cm.start(args, "bench_estimate_e2e: palpate estimate end to end")
    from palpate.estimation import estimate_file
    from palpate.estimation.stream import STREAM_MIN_BYTES
    from palpate.io import write_run

    n = args.rows or (50_000 if args.quick else 1_000_000)  # quick: still the pipeline (>= 8 MB)
    rob = cm.robot()
    W, P, _, dropped = cm.realistic_inputs(rob, 300, args.seed)
    env = dict(os.environ)
    env.pop("OMP_NUM_THREADS", None)
    import numba

    cmd = [sys.executable, "-m", "palpate", "estimate"]
    full = None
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
        subprocess.run([*cmd, str(small), "-o", str(Path(d) / "s.csv"), "-q", "--force"], check=True, env=env)
        load0 = os.getloadavg()[0]
        wall, cpu, peak_mb = timed_child([*cmd, str(run), "-o", str(Path(d) / "out.csv"), "-q", "--force",
                                          "--progress", "never"], env)
        rate = n / wall
        how = "streamed in blocks" if size >= STREAM_MIN_BYTES else "whole file"
        print(f"palpate estimate, fresh process, start to finish: {wall:.2f} s = {rate:,.0f} samples/s "
              f"(target >= {TARGET_RATE:,}: {'PASS' if rate >= TARGET_RATE else 'FAIL'}); {cpu:.1f} s of CPU "
              f"({cpu / wall:.2f} cores busy); peak memory {peak_mb:,.0f} MB ({how}; load {load0:.1f} at the start)")
        # breakdown, in this process
        t0 = time.perf_counter()
        s = estimate_file(run, Path(d) / "out2.csv", rob, force=True)
        total = time.perf_counter() - t0
        stages = {k: round(v, 3) for k, v in s.stages.items()}
        print(f"  in-process: total {total:.2f} s; start-up (kernels loading, while the first blocks are "
              f"parsed) {s.startup_time:.2f} s; CPU seconds by stage {stages} on "
              f"{numba.config.NUMBA_NUM_THREADS} threads; kernel {1e6 * stages.get('estimate', np.nan) / n:.2f} µs "
              f"of CPU a sample; status {s.status_counts}")
        same = (Path(d) / "out.csv").read_bytes() == (Path(d) / "out2.csv").read_bytes()
        print(f"  the two outputs are byte for byte the same: {same}")
    if args.full:
        full = run_full(cmd, env, W, P)

    nb = 5 if args.quick else 50
    method, rtol_b, dt = cm.baseline_times(rob, W, P, args.baseline, nb)
    base_rate = 1.0 / float(np.mean(dt))
    ratio = rate / base_rate
    print(f"baseline: scipy reference_forward ({method} rtol {rtol_b:g}) on {nb} samples: "
          f"{base_rate:,.0f} samples/s (no I/O); ratio end to end / baseline {ratio:,.0f}x "
          f"(target >= {TARGET_RATIO}x: {'PASS' if ratio >= TARGET_RATIO else 'FAIL'})")
    cm.write_json(args, dict(bench="estimate_e2e", machine=info, quick=args.quick,
                             settings=dict(rows=n, unique=len(W), dropped=dropped, csv_bytes=size),
                             wall_s=wall, cpu_s=cpu, rate=rate, peak_mb=peak_mb, load_start=load0,
                             estimate_s=s.estimate_time, io_s=s.elapsed - s.estimate_time,
                             startup_s=s.startup_time, stages_cpu_s=s.stages,
                             threads=numba.config.NUMBA_NUM_THREADS, baseline_rate=base_rate, ratio=ratio,
                             full=full))


def run_full(cmd, env, W, P, n: int = 10_000_000) -> dict:
    """The 10M-row file: written under the system's temporary folder, estimated as a fresh
    process, both files deleted at the end."""
    with tempfile.TemporaryDirectory() as d:
        run = Path(d) / "run10m.csv"
        t0 = time.perf_counter()
        write_big_run(run, n, W, P)
        size = run.stat().st_size
        print(f"--full: {n:,} rows, {size / 1e9:.2f} GB written in {time.perf_counter() - t0:.0f} s")
        load0 = os.getloadavg()[0]
        wall, cpu, peak = timed_child([*cmd, str(run), "-o", str(Path(d) / "out.csv"), "-q", "--force",
                                       "--progress", "never"], env)
        rate = n / wall
        print(f"  palpate estimate, fresh process: {wall:.1f} s = {rate:,.0f} samples/s, {cpu:.0f} s of CPU; "
              f"peak memory {peak:,.0f} MB (target <= {TARGET_PEAK_MB} MB: "
              f"{'PASS' if peak <= TARGET_PEAK_MB else 'FAIL'}); load {load0:.1f} at the start")
    return dict(rows=n, csv_bytes=size, wall_s=wall, cpu_s=cpu, rate=rate, peak_mb=peak, load_start=load0)


if __name__ == "__main__":
    main()
