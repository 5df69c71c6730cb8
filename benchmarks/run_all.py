"""Run every benchmark (each in its own process) and write benchmarks/results.md.

    python benchmarks/run_all.py [--quick] [--full] [--in-process]

The output of each benchmark is shown as it runs; results.md gets the latest figures
and the machine, for the README. ``--in-process`` (smoke runs: the test suite) runs them
one after the other in this one interpreter, which imports numpy, numba and the kernels once
instead of once per benchmark; the CPU affinity and the environment are put back after
each. The figures of ``make bench`` come from a fresh process each.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

HERE = Path(__file__).parent
#: results.md from this line on is kept as it is
HISTORY = "<!-- history: hand-written, kept as it is by run_all.py -->"
#: every benchmark (``make bench``); each takes ``--quick`` (a smoke run) and ``--json PATH``
BENCHES = ["bench_estimate", "bench_stream", "bench_shooting", "bench_startup", "bench_estimate_e2e", "bench_live",
           "bench_uncertainty", "bench_simulate", "bench_study", "bench_csv_format", "bench_control"]


#: the benchmarks that launch numba's thread pool on more than one thread
THREADED = ("bench_estimate_e2e",)


def run_bench(name: str, quick: bool, tmp: Path, extra=()) -> dict | None:
    out = tmp / f"{name}.json"
    cmd = [sys.executable, str(HERE / f"{name}.py"), "--json", str(out), *extra]
    if quick:
        cmd.append("--quick")
    print(f"\n$ {' '.join(cmd[1:])}", flush=True)
    t0 = time.perf_counter()
    rc = subprocess.run(cmd).returncode
    print(f"({name}: {time.perf_counter() - t0:.0f} s, exit {rc})", flush=True)
    if rc != 0 or not out.exists():
        return None
    return json.loads(out.read_text())


def _pin_numba_threads() -> None:
    """Once numba's thread pool is launched (by any earlier benchmark), every later compile
    re-reads ``NUMBA_NUM_THREADS`` and refuses another value: hold it at the pool's size."""
    par = sys.modules.get("numba.np.ufunc.parallel")
    if par is not None and getattr(par, "_is_initialized", False):
        import os

        os.environ["NUMBA_NUM_THREADS"] = str(par.get_thread_count())


def run_bench_here(name: str, quick: bool, tmp: Path, extra=()) -> dict | None:
    """:func:`run_bench` in this process: the benchmark's ``main`` called with the same
    arguments; a failure (an exception or a non-zero return) gives None, as a failed process."""
    import importlib
    import os
    import traceback

    out = tmp / f"{name}.json"
    argv = ["--json", str(out), *extra] + (["--quick"] if quick else [])
    print(f"\n$ {name}.py {' '.join(argv)} (in process)", flush=True)
    env, argv0 = dict(os.environ), sys.argv
    cpus = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    t0 = time.perf_counter()
    rc = 1
    try:
        _pin_numba_threads()
        if str(HERE) not in sys.path:
            sys.path.insert(0, str(HERE))
        main = importlib.import_module(name).main
        sys.argv = [str(HERE / f"{name}.py"), *argv]  # bench_study's main reads sys.argv
        rc = main(argv) if main.__code__.co_argcount else main()
        rc = 0 if rc is None else int(rc)
    except SystemExit as e:
        rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    except Exception:  # noqa: BLE001 - reported like a failed process, the others still run
        traceback.print_exc()
    finally:
        sys.argv = argv0
        os.environ.clear()
        os.environ.update(env)
        if cpus is not None:
            os.sched_setaffinity(0, cpus)
    print(f"({name}: {time.perf_counter() - t0:.0f} s, exit {rc})", flush=True)
    if rc != 0 or not out.exists():
        return None
    return json.loads(out.read_text())


def machine(res: dict) -> dict:
    """The machine as the first pinned benchmark saw it, or as seen here (simulate and study
    report it only in brief); the versions without importing them (no thread settings)."""
    import os
    import platform
    from importlib.metadata import version

    some = next((r["machine"] for r in res.values() if r and "numba" in r.get("machine", {})), None)
    if some is not None:
        return some
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                   if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return dict(cpu=cpu, mhz=None, cores=os.cpu_count(), platform=platform.platform(),
                python=platform.python_version(), numpy=version("numpy"), scipy=version("scipy"),
                numba=version("numba"), loadavg=list(os.getloadavg()) if hasattr(os, "getloadavg") else None)


def _e(x, unit=""):
    return f"{x:.1e}{unit}"


def write_md(res: dict, quick: bool, path: Path) -> None:
    m = machine(res)
    L = ["# Benchmark results", "",
         f"Latest run: {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}"
         f"{' (--quick: small sizes, indicative only)' if quick else ''}, `python benchmarks/run_all.py`.", "",
         f"Machine: {m['cpu']}" + (f" @ {m['mhz']:.0f} MHz" if m.get("mhz") else "")
         + f", {m['cores']} cores (benchmarks pinned to one); {m['platform']}; "
         f"Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, numba {m['numba']}"
         + (f"; load average at the start {m['loadavg'][0]:.2f} (the machine was shared, so "
            "timings carry some noise)" if m.get("loadavg") and m["loadavg"][0] > 0.3 else "") + ".", "",
         "STIFF-FLOP config (`configs/stiff-flop.toml`), default tolerances (rtol 1e-6, atol 1e-9). "
         "Inputs: base readings made by shooting random tip loads |F| ≤ 1 N at random pressures "
         "in [−0.1, 0.7] atm per pair; non-converged cases (the section balloons when "
         "p1+p2+p3 ≳ 1.6 atm) dropped. Baseline: `palpate.rod.reference` (plain "
         "`scipy.integrate.solve_ivp`, Python right-hand side, literal walk-out stretch rule), "
         "run in the same process at the fastest setting whose max errors against a tight "
         "(rtol 1e-12) reference are all at most ours.", "",
         "| quantity | palpate | target | scipy baseline | ratio |", "|---|---|---|---|---|"]
    e = res.get("bench_estimate")
    if e:
        b = e["baseline"]
        L.append(f"| batch forward estimation | **{e['rate']:,.0f} samples/s** ({e['us_per_sample']:.1f} µs) "
                 f"| ≥ 50,000 (goal 200,000) | {e['baseline_rate']:,.0f} samples/s ({b['method']} rtol "
                 f"{b['rtol']:g}) | **{e['ratio']:,.0f}×** ({e['baseline_newton']['ratio']:,.0f}× vs a "
                 f"warm-Newton stretch baseline) |")
    s = res.get("bench_stream")
    if s:
        u, b = s["update_us"], s["baseline"]["us"]
        L.append(f"| streaming `Estimator.update` | median **{u['median']:.1f} µs**, p90 {u['p90']:.1f}, "
                 f"p99 {u['p99']:.1f} | ≤ 100 µs (goal 20) | median {b['median'] / 1e3:.2f} ms, p90 "
                 f"{b['p90'] / 1e3:.2f}, p99 {b['p99'] / 1e3:.2f} | {s['ratio_median']:,.0f}× |")
    sh = res.get("bench_shooting")
    if sh:
        w, c, b = sh["warm"], sh["cold_newton"] or sh["cold"], sh["baseline"]
        L.append(f"| shooting `solve`, warm start | median **{w['median']:.2f} ms**, p99 {w['p99']:.2f} "
                 f"({sh['warm_iterations']:.1f} Newton its) | ≤ 2 ms | median {b['warm']['median']:.0f} ms "
                 f"(`root` hybr, {b['method']} rtol {b['rtol']:g}, {b['warm_nfev']:.0f} forward evals) "
                 f"| {sh['ratio_warm']:,.0f}× |")
        L.append(f"| shooting `solve`, cold | median {c['median']:.2f} ms (Newton cases), all cases "
                 f"mean {sh['cold']['mean']:.2f} ms; {sh['cold_converged']}/{sh['cold_n']} converged | – "
                 f"| median {b['cold']['median']:.0f} ms ({b.get('cold_converged', '?')}/{b.get('cold_n', '?')} "
                 f"converged) | {sh['ratio_cold']:,.0f}× |")
    st = res.get("bench_startup")
    if st:
        L.append(f"| kernel compile (no numba cache) | {st['compile_s']:.1f} s "
                 f"(process {st['no_cache']['wall_s']:.1f} s) "
                 f"| reported | – | – |")
        L.append(f"| fresh process to first estimate + solve, cache present | {st['cache']['wall_s']:.2f} s | – "
                 f"| {st['baseline']['wall_s']:.2f} s to one reference sample | {st['ratio']:.2f}× |")
        L.append(f"| `palpate estimate` on {st['cli']['rows']} samples, start to finish | "
                 f"**{st['cli']['warm_s']:.2f} s** (first ever: {st['cli']['cold_s']:.1f} s) | about 1 s | – | – |")
        inst = st["cli"].get("installed")
        if inst:
            L.append(f"| first `palpate estimate` on {st['cli']['rows']} samples after `make install` (kernels "
                     f"compiled at install: {inst['precompile_s']:.0f} s, {inst['cache_mb']:.1f} MB) | "
                     f"**{inst['first_s']:.2f} s** (a plain pip install, nothing compiled: "
                     f"{st['cli']['cold_s']:.1f} s) | ≤ 3 s | – | – |")
    e2e = res.get("bench_estimate_e2e")
    if e2e:
        stages = e2e.get("stages_cpu_s") or {}
        cpu = ", ".join(f"{k} {v:.1f}" for k, v in stages.items())
        L.append(f"| `palpate estimate` end to end, {e2e['settings']['rows']:,}-row CSV, fresh process, all cores "
                 f"({e2e['threads']} threads) | **{e2e['rate']:,.0f} samples/s** ({e2e['wall_s']:.1f} s, "
                 f"{e2e.get('cpu_s', float('nan')):.1f} s of CPU; CPU s by stage: {cpu or 'n/a'}); peak memory "
                 f"{e2e['peak_mb']:,.0f} MB | ≥ 200,000 | {e2e['baseline_rate']:,.0f} samples/s (no I/O) "
                 f"| {e2e['ratio']:,.0f}× (≥ 1500×) |")
        fu = e2e.get("full")
        if fu:
            L.append(f"| the same, {fu['rows']:,}-row CSV ({fu['csv_bytes'] / 1e9:.1f} GB, `--full`) | "
                     f"**{fu['rate']:,.0f} samples/s** ({fu['wall_s']:.0f} s); peak memory **{fu['peak_mb']:,.0f} MB** "
                     f"| ≤ 1 GB, same throughput | – | – |")
    cf = res.get("bench_csv_format")
    if cf:
        w = cf["writer_wall"]
        per = cf["rows"] * 10 / 1e9  # float values, in ns
        L.append(f"| CSV float formatting, {cf['rows']:,} rows × 12 columns | **{cf['palpate_s'] / per:.0f} ns** "
                 f"a float (pyarrow {cf['pyarrow_s'] / per:.0f} ns; file writer on {w['cores']} cores "
                 f"{w['palpate']:.2f} s vs {w['pyarrow']:.2f} s), bytes identical: {cf['identical']} "
                 f"| several × pyarrow | Python `str` {cf['python_s'] / per:.0f} ns "
                 f"| {cf['ratio']:.1f}× pyarrow, {cf['python_s'] / cf['palpate_s']:.0f}× Python |")
    lv = res.get("bench_live")
    if lv:
        w = lv["written_us"]
        rt = " (--realtime)" if lv["settings"].get("realtime") else ""
        L.append(f"| live, 1 kHz over loopback, arrival → written{rt} "
                 f"| median **{w['median']:.0f} µs**, p99 {w['p99']:.0f} µs; {lv['received']}/{lv['sent']} received, "
                 f"{lv['lost']} lost | ≤ 150 µs, p99 ≤ 1 ms, none lost | {lv['baseline_us'] / 1e3:.1f} ms per sample "
                 f"| {lv['ratio_median']:,.0f}× |")
    un = res.get("bench_uncertainty")
    if un:
        L.append(f"| `estimate_uncertainty` (σ by linearisation), per sample | **{un['uncertainty_us']:.1f} µs** "
                 f"({un['ratio']:.2f}× the plain estimate's {un['plain_us']:.1f} µs) "
                 "| ≤ 10× the plain estimate (issue 12) "
                 f"| {un['baseline_ms']:.1f} ms (central differences of the reference) "
                 f"| {un['speedup_vs_baseline']:,.0f}× |")
    cf = res.get("bench_csv_format")
    if cf:
        nv = cf["rows"] * 10
        L.append(f"| CSV float formatting ({cf['rows']:,} rows × 10 floats, one thread) | "
                 f"**{cf['palpate_s'] / nv * 1e9:.0f} ns a value** (bytes identical to pyarrow's: "
                 f"{cf['identical']}) | – | pyarrow {cf['pyarrow_s'] / nv * 1e9:.0f} ns, Python "
                 f"{cf['python_s'] / nv * 1e9:.0f} ns a value | {cf['ratio']:.1f}× pyarrow |")
    sm = res.get("bench_simulate")
    if sm:
        st_ = sm["settings"]
        base = (f"{sm['baseline_ms']:.0f} ms per sample ({sm['baseline_converged']}/{sm['baseline_samples']} "
                "converged)") if sm.get("baseline_ms") else "–"
        ratio = f"{sm['ratio']:,.0f}×" if sm.get("ratio") else "–"
        L.append(f"| twin: the paper's probing set ({sm['runs']} runs, {st_['duration_s']:g} s each at "
                 f"{st_['sample_rate']:g} Hz, {st_['workers']} process) | **{sm['elapsed_s']:.1f} s** "
                 f"({sm['ms_per_continuum_sample']:.2f} ms per continuum sample) | ≤ {sm['target_s']:g} s "
                 f"| {base} | {ratio} |")
        if sm.get("elapsed_all_s") is not None:
            L.append(f"| twin: the same set on every core ({sm['all_workers']} processes; files the "
                     f"same bytes: {sm['all_files_identical']}) | **{sm['elapsed_all_s']:.1f} s** | "
                     f"≤ {sm['target_all_s']:g} s | – | – |")
    sy = res.get("bench_study")
    if sy:
        runs = {str(k): v for k, v in sy["runs"].items()}  # JSON keys are text
        r1, r2 = runs["1"], runs["2"]
        L.append(f"| `palpate study`, {sy['settings']['phantoms']} phantoms, 1 and 2 workers | "
                 f"{r1['study_elapsed_s']:.0f} s and **{r2['study_elapsed_s']:.0f} s** "
                 f"({r1['cpu_s_per_phantom']:.1f} core-s per phantom; rows equal: {sy['rows_equal']}) "
                 f"| speed-up with 2 workers | – | {sy['speedup']:.2f}× |")
    ct = res.get("bench_control")
    if ct:
        L.append(f"| control step (estimate + Jacobian ∂(c, F_n)/∂p + command), tracking | median "
                 f"**{ct['median_us']:.0f} µs**, p99 {ct['p99_us']:.0f} µs | p99 ≤ 1 ms (1 kHz) | "
                 f"{ct['scipy_median_us'] / 1e3:.0f} ms (scipy estimator + 9 differences) | {ct['ratio']:,.0f}× |")
    L += [""]
    if e:
        L += ["Accuracy (max over the accuracy samples, against the tight reference): "
              f"ours at defaults contact {_e(e['ours_errors']['contact_max'], ' m')}, force "
              f"{_e(e['ours_errors']['force_max'], ' N')}, moment {_e(e['ours_errors']['moment_max'], ' N·m')}; "
              f"baseline contact {_e(e['baseline']['errors']['contact_max'], ' m')}, moment "
              f"{_e(e['baseline']['errors']['moment_max'], ' N·m')}. Tight compiled vs tight scipy "
              f"reference: {_e(e['cross_check']['contact'], ' m')}, {_e(e['cross_check']['moment'], ' N·m')}.", ""]
    if sh:
        L += [f"Shooting base-reading error: ours {_e(sh['ours_errors']['moment_max'], ' N·m')}, baseline "
              f"{_e(sh['baseline']['cold_errors']['moment_max'], ' N·m')} (force errors ~1e-16 N: the "
              f"force balance is exact).", ""]
    if st:
        c, w = st["no_cache"], st["cache"]
        L += [f"Start-up phases (fresh process): no cache — import {c['import_s']:.2f} s, first estimate "
              f"{c['estimate_s']:.2f} s, first update {c['update_s']:.2f} s, first solve {c['solve_s']:.2f} s; "
              f"cache present — import {w['import_s']:.2f} s, first estimate {w['estimate_s']:.2f} s, "
              f"first update {w['update_s']:.3f} s, first solve {w['solve_s']:.3f} s.", ""]
    missing = [k for k, v in res.items() if not v]
    if missing:
        L += [f"Failed or skipped: {', '.join(missing)}.", ""]
    # the hand-written history at the end of the file survives a rerun
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    if HISTORY in old:
        L += [old[old.index(HISTORY):].rstrip("\n"), ""]
    path.write_text("\n".join(L))
    print(f"\nwrote {path}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="pass --quick to every benchmark")
    p.add_argument("--only", nargs="*", choices=BENCHES, help="run only these")
    p.add_argument("--full", action="store_true",
                   help="also the long cases: bench_estimate_e2e on a 10,000,000-row file (peak memory; minutes)")
    p.add_argument("-o", "--output", default=str(HERE / "results.md"))
    p.add_argument("--in-process", action="store_true",
                   help="run them all in this process (smoke runs; not for the figures of make bench)")
    args = p.parse_args(argv)
    res = {}
    run = run_bench_here if args.in_process else run_bench
    with tempfile.TemporaryDirectory() as d:
        names = list(args.only or BENCHES)
        if args.in_process:
            # numba's thread pool, once launched by the 2-thread end-to-end benchmark, refuses
            # any later compile under another NUMBA_NUM_THREADS: run it last
            names.sort(key=lambda n: n in THREADED)
        for name in names:
            extra = ("--full",) if args.full and name == "bench_estimate_e2e" else ()
            res[name] = run(name, args.quick, Path(d), extra)
    write_md(res, args.quick, Path(args.output))
    return 0 if all(res.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
