"""Live latency: packet arrival → estimate written, at 1 kHz over loopback (palpate live's loop).

A fake Net F/T (``palpate sim-sensor --rate 1000``, its own process) streams RDT records
and pressure lines on 127.0.0.1; this process runs the live pipeline (NetFTSource +
PressureListener → Estimator.update → CSV file) exactly as ``palpate live`` does, without
the terminal status or the view. Latency per row: the kernel's receive timestamp of the
record (SO_TIMESTAMPNS) → the row's ``write`` having returned. Targets (issue 20): median
≤ 150 µs, p99 ≤ 1 ms, no sample lost that was not lost on the wire (received = sent by the
simulator, and the sequence tracker counts 0 lost). Baseline: the plain scipy estimator
(palpate.rod.reference.reference_forward) per sample, timed in this process.
"""

from __future__ import annotations

import gc
import os
import re
import select
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402

MEDIAN_US, P99_US = 150.0, 1000.0  # issue 20 item 5 (issue 16 had 200 µs / 2 ms)


def sensor_port(sim: subprocess.Popen, timeout: float = 60.0) -> int:
    """The port the simulator bound (it binds port 0 and prints its address first).

    Letting the simulator pick the port leaves no window in which another process on the
    machine can take a port chosen here; a simulator that dies before it prints is an
    error naming its own message, not a minute of silence.
    """
    ready, _, _ = select.select([sim.stderr], [], [], timeout)
    line = sim.stderr.readline() if ready else ""
    m = re.search(r"as a Net F/T on [\d.]+:(\d+)", line)
    if m is None:
        sim.kill()
        rest = sim.communicate(timeout=10)[1]
        raise SystemExit(f"bench_live: the simulated sensor did not start within {timeout:g} s "
                         f"(exit code {sim.returncode}); it printed: {(line + rest).strip() or 'nothing'}")
    return int(m.group(1))


def _realtime_child() -> None:
    # a real Net F/T is hardware: with --realtime the simulated one is not starved either
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except (AttributeError, OSError):
        pass


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=None, help="stream length (default 20 s, quick 2 s)")
    p.add_argument("--rate", type=float, default=1000.0, help="sensor rate [Hz] (default 1000)")
    p.add_argument("--realtime", action="store_true",
                   help="as palpate live --realtime: SCHED_FIFO for the receiving thread (and for the "
                        "simulated sensor, which stands for hardware)")
    p.add_argument("--baseline", metavar="METHOD:RTOL", default="DOP853:1e-6",
                   help="solve_ivp setting of the scipy baseline (default DOP853:1e-6, the one "
                        "bench_estimate picks)")
    args = p.parse_args(argv)
    args.no_pin = True  # two processes: the sender must not share the receiver's core
    info = cm.start(args, "bench_live: live latency at 1 kHz over loopback")
    from palpate.io import write_run
    from palpate.live import CsvSink, LivePipeline, NetFTSource, PressureListener
    from palpate.rod import Estimator

    seconds = args.seconds or (2.0 if args.quick else 20.0)
    n = int(seconds * args.rate)
    rob = cm.robot()
    W, P, _, dropped = cm.realistic_inputs(rob, 200, args.seed)
    Wt, Pt = cm.tiled(W, n), cm.tiled(P, n)
    print(f"settings: {n} samples at {args.rate:g} Hz ({seconds:g} s), {len(W)} unique inputs cycled, "
          "default tolerances, no shape, no view, no terminal status")
    print(f"sender: palpate sim-sensor in its own process on this same {os.cpu_count()}-core machine "
          f"({'SCHED_FIFO 10' if args.realtime else 'normal priority'}), over 127.0.0.1: it competes with "
          "the receiver for the CPU, unlike a real Net F/T")
    with tempfile.TemporaryDirectory() as d:
        run = write_run(Path(d) / "run.csv", np.arange(n) / args.rate, Pt, Wt)
        pl = PressureListener("127.0.0.1", 0)
        pp = pl.address[1]
        Estimator(rob).update(0.0, P[0], W[0])  # load the kernel
        sim = subprocess.Popen([sys.executable, "-m", "palpate", "sim-sensor", "--run", str(run),
                                "--netft-port", "0", "--pressure-to", f"127.0.0.1:{pp}",
                                "--rate", str(args.rate), "--wait", "60"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               preexec_fn=_realtime_child if args.realtime else None)
        try:
            src = NetFTSource("127.0.0.1", sensor_port(sim), pressure=pl)
            pipe = LivePipeline(src, Estimator(rob), CsvSink(Path(d) / "live.csv"), idle_timeout=1.0,
                                start_timeout=60.0)
            if args.realtime:
                from palpate.app.live import set_realtime

                note = set_realtime()
                print(f"scheduling: {note or 'SCHED_FIFO 10 (palpate live --realtime)'}")
            else:
                print("scheduling: normal (SCHED_OTHER)")
            gc_before = sum(g["collections"] for g in gc.get_stats())
            try:
                st = pipe.run()
            finally:
                if args.realtime:
                    set_realtime(False)
            gc_runs = sum(g["collections"] for g in gc.get_stats()) - gc_before
            err = sim.communicate(timeout=30)[1]
        finally:
            if sim.poll() is None:
                sim.kill()
                sim.wait()
    if st.rows == 0:
        raise SystemExit(f"bench_live: no record arrived from the simulated sensor (exit code "
                         f"{sim.returncode}); it printed: {err.strip() or 'nothing'}")
    m = re.search(r"sent (\d+) records", err)
    sent = int(m.group(1)) if m else -1
    ss = src.stats
    w = np.asarray(st.written_ns, dtype=float) / 1e3
    r = np.asarray(st.ready_ns, dtype=float) / 1e3
    warm = slice(min(len(w) // 20, 500), None)  # the first packets pay for waking caches up

    def stats(a):
        return dict(median=float(np.median(a)), p90=cm.pct(a, 90), p99=cm.pct(a, 99),
                    max=float(np.max(a)), n=len(a))

    sw, sr, sall = stats(w[warm]), stats(r[warm]), stats(w)
    rate = st.rows / st.elapsed
    print(f"rows {st.rows} in {st.elapsed:.2f} s ({rate:,.0f}/s incl. start and idle stop); "
          f"{st.estimated} estimated, {st.failed} failed")
    print(f"simulator sent {sent} records; received {ss.received}; tracker: {ss.lost} lost, "
          f"{ss.duplicates} duplicated, {ss.reordered} late; pressure lines {ss.pressure_lines}, "
          f"{ss.stale_pressure} stale")
    print(f"latency arrival -> written (after the first {warm.start} rows): median {sw['median']:.1f} µs, "
          f"p90 {sw['p90']:.1f}, p99 {sw['p99']:.1f}, max {sw['max']:.0f} µs")
    print(f"  all rows: median {sall['median']:.1f} µs, p99 {sall['p99']:.1f}, max {sall['max']:.0f}")
    print(f"  arrival -> estimate ready: median {sr['median']:.1f} µs, p99 {sr['p99']:.1f}")
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    print(f"  garbage collections during the run: {gc_runs}; load average after the run: "
          + (f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}" if load else "n/a"))
    lost_wire = sent - ss.received
    ok_med, ok_p99 = sw["median"] <= MEDIAN_US, sw["p99"] <= P99_US
    ok_loss = ss.lost == 0 and lost_wire == 0
    print(f"  targets: median <= {MEDIAN_US:.0f} µs {'PASS' if ok_med else 'FAIL'}; p99 <= {P99_US:.0f} µs "
          f"{'PASS' if ok_p99 else 'FAIL'}; no sample lost {'PASS' if ok_loss else 'FAIL'} "
          f"({lost_wire} not received, {ss.lost} counted lost)")

    nb = 5 if args.quick else 60
    method, rtol_b, db = cm.baseline_times(rob, W, P, args.baseline, nb)
    b_med = float(np.median(db)) * 1e6
    print(f"baseline: scipy reference_forward ({method} rtol {rtol_b:g}) median {b_med / 1e3:.2f} ms per "
          f"sample: it could keep up with {1e6 / b_med:,.0f} Hz at most, not {args.rate:g} Hz; "
          f"ratio of median latency {b_med / sw['median']:,.0f}x")
    cm.write_json(args, dict(bench="live", machine=info, quick=args.quick,
                             settings=dict(rate=args.rate, seconds=seconds, n=n, realtime=args.realtime,
                                           unique=len(W), dropped=dropped),
                             written_us=sw, ready_us=sr, all_rows_us=sall, rows=st.rows, sent=sent,
                             received=ss.received, lost=ss.lost, duplicates=ss.duplicates,
                             reordered=ss.reordered, stale=ss.stale_pressure, baseline_us=b_med, gc_runs=gc_runs,
                             loadavg_after=list(load) if load else None,
                             ratio_median=b_med / sw["median"], pass_median=ok_med, pass_p99=ok_p99,
                             pass_loss=ok_loss))


if __name__ == "__main__":
    main()
