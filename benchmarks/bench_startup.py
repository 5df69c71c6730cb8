"""Start-up: kernel compile time (no numba cache vs cache present) and ``palpate estimate`` start to finish.

Every measurement is a fresh Python process. The numba cache is redirected with
``NUMBA_CACHE_DIR`` to a temporary directory, so "no cache" is a true first compile
and the repository's own ``__pycache__`` is left alone. Phases timed inside the
process: ``import palpate.rod``, first ``estimate`` (1 sample), first
``Estimator.update``, first ``solve``. Then the CLI, ``palpate estimate`` on a small run
file (500 samples), start to finish, with the cache present (target: about a
second once compiled). Baseline: a fresh process that imports the plain scipy
reference and estimates one sample with it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402

PROBE = r"""
import json, time
t0 = time.perf_counter()
import numpy as np
import palpate.rod as rod
from palpate.config import load_robot
t1 = time.perf_counter()
robot = load_robot("stiff-flop")
wb = np.array([0.0, 0.1, 0.3, 0.0, 0.0, 0.0]); p = np.array([20000.0, 0.0, 10000.0])
rod.estimate(robot, wb, p)
t2 = time.perf_counter()
rod.Estimator(robot).update(0.0, p, wb)
t3 = time.perf_counter()
rod.solve(robot, p, [0.0, 0.1, -0.2, 0, 0, 0])
t4 = time.perf_counter()
print(json.dumps(dict(import_s=t1 - t0, estimate_s=t2 - t1, update_s=t3 - t2, solve_s=t4 - t3,
                      total_s=t4 - t0)))
"""

BASELINE = r"""
import json, time
t0 = time.perf_counter()
import numpy as np
from palpate.config import load_robot
from palpate.rod.reference import reference_forward
robot = load_robot("stiff-flop")
t1 = time.perf_counter()
reference_forward(robot, [0.0, 0.1, 0.3, 0, 0, 0], [20000.0, 0.0, 10000.0], rtol=1e-6, atol=1e-9)
t2 = time.perf_counter()
print(json.dumps(dict(import_s=t1 - t0, first_s=t2 - t1, total_s=t2 - t0)))
"""


def run(cmd, env, cwd=None):
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"{cmd} failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")
    return wall, out.stdout


def probe(env):
    wall, out = run([sys.executable, "-c", PROBE], env)
    d = json.loads(out.strip().splitlines()[-1])
    d["wall_s"] = wall
    return d


def fmt_phases(d):
    return (f"process {d['wall_s']:.2f} s = interpreter + import {d['import_s']:.2f} s, first estimate "
            f"{d['estimate_s']:.3f} s, first update {d['update_s']:.3f} s, first solve "
            f"{d['solve_s']:.3f} s")


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    args = p.parse_args(argv)
    info = cm.start(args, "bench_startup: compile time and CLI start-up")
    reps = 1 if args.quick else 5
    n_rows = 801  # issue 20's first-run figure
    tmp = Path(tempfile.mkdtemp(prefix="palpate-bench-"))
    try:
        cache = tmp / "numba-cache"
        if args.quick:
            # a smoke run checks the path, not the compile (about 20 s): it uses the cache
            # that `make install` filled, so its "no cache" figures are warm ones
            env = dict(os.environ)
            print(f"settings (--quick): fresh processes with the installed numba cache, so the "
                  f"'no cache' line measures no compile; {reps} repeat; CLI on a {n_rows}-sample "
                  "run file")
        else:
            env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
            print(f"settings: fresh processes, NUMBA_CACHE_DIR={cache} (temporary); {reps} repeats "
                  f"with the cache (median); CLI on a {n_rows}-sample run file")
        wall_py, _ = run([sys.executable, "-c", "pass"], env)
        cold = probe(env)  # empty cache dir: compiles and writes the cache
        print(f"no cache (compile):   {fmt_phases(cold)}")
        warm_runs = [probe(env) for _ in range(reps)]
        warm = {k: float(np.median([w[k] for w in warm_runs])) for k in warm_runs[0]}
        print(f"cache present:        {fmt_phases(warm)}")
        compile_s = (cold["total_s"] - warm["total_s"])
        print(f"compile time of the kernels: {compile_s:.2f} s (first-call difference); interpreter "
              f"start alone {wall_py:.2f} s")

        # a small run file, from the realistic inputs
        from palpate.rod import solve

        rob = cm.robot()
        Pr, T = cm.random_loads(50, args.seed)
        res = solve(rob, Pr, T, warm_start=False)
        ok = res.converged
        W, Pr = cm.tiled(res.base_wrench[ok], n_rows), cm.tiled(Pr[ok], n_rows)
        t = np.arange(n_rows) / 50.0
        run_csv = tmp / "run.csv"
        np.savetxt(run_csv, np.column_stack([t, Pr, W]), delimiter=",", comments="",
                   header="t,p1,p2,p3,base_fx,base_fy,base_fz,base_mx,base_my,base_mz")
        exe = Path(sys.executable).with_name("palpate")
        cli = [str(exe)] if exe.exists() else [sys.executable, "-m", "palpate"]
        cmd = cli + ["estimate", str(run_csv), "-o", str(tmp / "out.csv"), "--force", "-q"]
        cache2 = tmp / "numba-cache-cli"
        # --quick (a smoke run) compiles once: the CLI's "first time" then has the cache
        env2 = env if args.quick else dict(os.environ, NUMBA_CACHE_DIR=str(cache2))
        cli_cold, _ = run(cmd, env2)
        cli_runs = [run(cmd, env2)[0] for _ in range(reps)]
        cli_warm = float(np.median(cli_runs))
        wall_help, _ = run(cli + ["--help"], env2)
        print(f"palpate estimate ({n_rows} samples), start to finish: {cli_warm:.2f} s with the cache "
              f"(runs " + ", ".join(f"{x:.2f}" for x in cli_runs) + f"); {cli_cold:.2f} s the first "
              f"time (no cache); 'palpate --help' {wall_help:.2f} s")
        print(f"  target about 1 s once compiled: {'PASS' if cli_warm <= 1.5 else 'FAIL'}")
        installed = None
        if not args.quick:
            # what a user gets: `make install` compiles the kernels (palpate.rod.precompile) into an
            # empty cache, then the first `palpate estimate` loads them
            cache3 = tmp / "numba-cache-installed"
            env3 = dict(os.environ, NUMBA_CACHE_DIR=str(cache3))
            install_s, _ = run([sys.executable, "-c", "from palpate.rod.precompile import precompile; precompile()"],
                               env3)
            size_mb = sum(f.stat().st_size for f in cache3.rglob("*") if f.is_file()) / 1e6
            first_s, _ = run(cmd, env3)
            installed = dict(precompile_s=install_s, cache_mb=size_mb, first_s=first_s)
            print(f"installed (make install's precompile: {install_s:.1f} s, {size_mb:.1f} MB of cache): the first "
                  f"palpate estimate ({n_rows} samples) {first_s:.2f} s (target <= 3 s: "
                  f"{'PASS' if first_s <= 3.0 else 'FAIL'}); with no precompile (a plain pip install) "
                  f"{cli_cold:.1f} s")

        # baseline: plain scipy reference, fresh process to first result
        b_runs = []
        for _ in range(reps):
            wall, out = run([sys.executable, "-c", BASELINE], env)
            d = json.loads(out.strip().splitlines()[-1])
            d["wall_s"] = wall
            b_runs.append(d)
        base = {k: float(np.median([b[k] for b in b_runs])) for k in b_runs[0]}
        print(f"baseline (scipy reference, 1 sample): process {base['wall_s']:.2f} s = interpreter + "
              f"import {base['import_s']:.2f} s, first sample {base['first_s']:.3f} s")
        ratio = base["wall_s"] / warm["wall_s"]
        print(f"ratio baseline / ours, fresh process to first result (cache present): {ratio:.2f}x; "
              f"without a cache ours is {cold['wall_s'] / base['wall_s']:.1f}x slower")
        cm.write_json(args, dict(bench="startup", machine=info, quick=args.quick, python_start_s=wall_py,
                                 no_cache=cold, cache=warm, compile_s=compile_s,
                                 cli=dict(rows=n_rows, warm_s=cli_warm, runs=cli_runs, cold_s=cli_cold,
                                          help_s=wall_help, installed=installed),
                                 baseline=base, ratio=ratio))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
