"""Streaming latency: ``Estimator.update`` per sample (median / p90 / p99) vs the scipy baseline.

STIFF-FLOP config, default tolerances, one sample per call as at the 50 Hz sensor
rate (but back to back). Inputs as in bench_estimate (shot from random tip loads).
Target: median <= 100 µs, goal 20 µs. The baseline is
palpate.rod.reference.reference_forward per sample, at the solve_ivp setting that
bench_estimate picks (the fastest one at least as accurate as ours), searched here on
a few samples unless ``--baseline`` is given.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402

LIMIT_US, GOAL_US = 100.0, 20.0


def stats_us(ns: np.ndarray) -> dict:
    us = ns / 1e3
    return dict(median=float(np.median(us)), p90=cm.pct(us, 90), p99=cm.pct(us, 99),
                mean=float(np.mean(us)), max=float(np.max(us)), min=float(np.min(us)), n=len(us))


def fmt(s: dict, unit="µs", scale=1.0) -> str:
    return (f"median {s['median'] * scale:.2f} {unit}, p90 {s['p90'] * scale:.2f}, "
            f"p99 {s['p99'] * scale:.2f}, mean {s['mean'] * scale:.2f}, max {s['max'] * scale:.1f} "
            f"({s['n']} samples)")


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    p.add_argument("--baseline", metavar="METHOD:RTOL", default=None,
                   help="use this solve_ivp setting for the baseline instead of searching")
    args = p.parse_args(argv)
    info = cm.start(args, "bench_stream: streaming Estimator.update latency")
    from palpate.rod import DEFAULT_ATOL, DEFAULT_RTOL, Estimator, estimate
    from palpate.rod.reference import ReferenceModel, reference_forward

    n_unique = 50 if args.quick else 500
    n_stream = 2_000 if args.quick else 50_000
    n_base = 10 if args.quick else 200
    n_acc = 5 if args.quick else 30
    rob = cm.robot()
    W, P, _, dropped = cm.realistic_inputs(rob, n_unique, args.seed)
    Ws, Ps = cm.tiled(W, n_stream), cm.tiled(P, n_stream)
    print(f"settings: rtol {DEFAULT_RTOL:g}, atol {DEFAULT_ATOL:g} (defaults); {n_stream} updates "
          f"({len(W)} unique inputs cycled), timed one by one with perf_counter_ns; no shape")

    est = Estimator(rob)
    for i in range(200):  # warm up
        est.update(1e-3 * i, Ps[i], Ws[i])
    est = Estimator(rob)
    dt_ns = np.empty(n_stream, dtype=np.int64)
    clock = time.perf_counter_ns
    bad = 0
    for i in range(n_stream):
        pi, wi = Ps[i], Ws[i]
        t = 0.02 * i
        a = clock()
        out = est.update(t, pi, wi)
        dt_ns[i] = clock() - a
        bad += out.status != 0
    s_upd = stats_us(dt_ns)
    print(f"ours Estimator.update: {fmt(s_upd)}; {bad} failed")
    print(f"  limit {LIMIT_US:.0f} µs median: {'PASS' if s_upd['median'] <= LIMIT_US else 'FAIL'}; "
          f"goal {GOAL_US:.0f} µs: {'met' if s_upd['median'] <= GOAL_US else 'not met'}")

    # breakdown: the compiled kernel alone (called from Python, preallocated arrays), and
    # the batch per-sample cost, to separate the Python shell's overhead. Uses the private
    # kernel signature; skipped if it has changed.
    s_k, batch_us = None, None
    try:
        from palpate.rod.forward import WORK_SIZE, forward_sample

        Pv = est._P
        bp, ch, oi = est._bp, est._ch, est._oi
        contact, wrench, frame = np.empty(3), np.empty(6), np.empty(9)
        shape = np.empty((0, 3))
        mh, ms = np.empty(0), np.empty(0, dtype=np.int64)
        cnt = np.zeros(3, dtype=np.int64)
        y = np.empty(18)
        work = np.empty(WORK_SIZE)
        n_k = min(n_stream, 20_000)
        dk = np.empty(n_k, dtype=np.int64)
        rtol, atol = float(DEFAULT_RTOL), float(DEFAULT_ATOL)
        for i in range(n_k):
            pi, wi = Ps[i], Ws[i]
            a = clock()
            forward_sample(Pv, bp, ch, oi, pi, wi, rtol, atol, contact, wrench, frame, shape, mh, ms,
                           cnt, y, work)
            dk[i] = clock() - a
        s_k = stats_us(dk)
        estimate(rob, Ws[:2], Ps[:2])  # load the batch kernel first
        t0 = time.perf_counter()
        estimate(rob, Ws[:n_k], Ps[:n_k])
        batch_us = (time.perf_counter() - t0) / n_k * 1e6
        print(f"  breakdown: forward_sample called directly from Python: {fmt(s_k)}")
        print(f"             batch estimate per sample: {batch_us:.2f} µs; the Python shell of update "
              f"(argument copies, result objects) costs ~{s_upd['median'] - s_k['median']:.1f} µs of the "
              f"median")
    except Exception as exc:  # noqa: BLE001
        print(f"  breakdown skipped ({type(exc).__name__}: {exc})")

    # baseline
    fixed = cm.parse_baseline(args.baseline)
    if fixed:
        method, rtol_b = fixed
    else:
        print(f"baseline search on {n_acc} samples:")
        C0, W0, _ = cm.tight_truth(rob, W[:n_acc], P[:n_acc])
        e = estimate(rob, W[:n_acc], P[:n_acc])
        ours_err = cm.errors(e.contact, e.tip_wrench, C0, W0)
        print(f"  ours at defaults: {cm.fmt_err(ours_err)}")
        best, tried = cm.choose_baseline(rob, W[:n_acc], P[:n_acc], C0, W0, ours_err)
        if best is None:
            best = min((c for c in tried if c["errors"]), key=lambda c: c["errors"]["contact_max"])
        method, rtol_b = best["method"], best["rtol"]
    atol_b = rtol_b * 1e-3
    mdl = ReferenceModel(rob)
    db = np.empty(n_base, dtype=np.int64)
    for i in range(n_base):
        a = clock()
        reference_forward(rob, Ws[i], Ps[i], rtol=rtol_b, atol=atol_b, method=method, model=mdl)
        db[i] = clock() - a
    s_b = stats_us(db)
    print(f"baseline reference_forward, solve_ivp {method} rtol {rtol_b:g} atol {atol_b:g}: "
          f"{fmt(s_b, 'ms', 1e-3)}")
    ratio = s_b["median"] / s_upd["median"]
    print(f"ratio baseline / ours (median latency): {ratio:,.0f}x")

    cm.write_json(args, dict(bench="stream", machine=info, quick=args.quick,
                             settings=dict(rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, n=n_stream,
                                           unique=len(W), dropped=dropped),
                             update_us=s_upd, kernel_direct_us=s_k, batch_us_per_sample=batch_us,
                             baseline=dict(method=method, rtol=rtol_b, atol=atol_b, us=s_b),
                             ratio_median=ratio))


if __name__ == "__main__":
    main()
