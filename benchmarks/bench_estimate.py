"""Batch forward estimation throughput (samples/s, one core) vs a plain scipy baseline.

STIFF-FLOP config, default tolerances. Inputs: base readings made by shooting random
tip loads (|F| <= 1 N) at random pressures in [-0.1, 0.7] atm; the unique cases are
tiled to the batch size. The baseline is palpate.rod.reference (solve_ivp, Python
right-hand side, literal walk-out stretch rule) run in this process with the
fastest tolerance setting whose max errors (contact, force, moment) against a tight
reference are all at most ours. Target: floor 50,000/s, goal 200,000/s,
ratio target >= 200x.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402

FLOOR, GOAL, RATIO_TARGET = 50_000, 200_000, 200


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    p.add_argument("--baseline", metavar="METHOD:RTOL", default=None,
                   help="skip the search and use this solve_ivp setting (atol = rtol*1e-3)")
    args = p.parse_args(argv)
    info = cm.start(args, "bench_estimate: batch forward estimation")
    from palpate.rod import DEFAULT_ATOL, DEFAULT_RTOL, estimate

    n_unique = 50 if args.quick else 1000
    n_batch = 5_000 if args.quick else 200_000
    n_acc = 6 if args.quick else 100
    repeats = 2 if args.quick else 5
    rob = cm.robot()
    W, P, T, dropped = cm.realistic_inputs(rob, n_unique, args.seed)
    print(f"settings: rtol {DEFAULT_RTOL:g}, atol {DEFAULT_ATOL:g} (defaults); batch {n_batch} "
          f"samples ({len(W)} unique, tiled); best of {repeats}; accuracy on {n_acc} samples "
          f"against scipy DOP853 rtol {cm.TIGHT_REF['rtol']:g}")

    # --- ours: throughput
    t0 = time.perf_counter()
    estimate(rob, W[:1], P[:1])
    first_call = time.perf_counter() - t0
    Wb, Pb = cm.tiled(W, n_batch), cm.tiled(P, n_batch)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        est = estimate(rob, Wb, Pb)
        times.append(time.perf_counter() - t0)
    best = min(times)
    rate = n_batch / best
    n_fail = int(np.sum(est.status != 0))
    print(f"ours: {rate:,.0f} samples/s ({best / n_batch * 1e6:.2f} µs/sample; runs "
          + ", ".join(f"{n_batch / t:,.0f}" for t in times) + f"/s); mean {est.n_steps.mean():.2f} "
          f"accepted steps/sample; {n_fail} failed samples; first call {first_call:.3f} s")
    print(f"  floor {FLOOR:,}/s: {'PASS' if rate >= FLOOR else 'FAIL'}; goal {GOAL:,}/s: "
          f"{'met' if rate >= GOAL else f'{rate / GOAL:.0%} of it'}")

    # --- accuracy
    Wa, Pa = W[:n_acc], P[:n_acc]
    C0, W0, cross = cm.tight_truth(rob, Wa, Pa)
    print(f"tight reference: scipy DOP853 rtol 1e-12 vs ours rtol 1e-12 differ by at most "
          f"{cross['contact']:.1e} m, {cross['force']:.1e} N, {cross['moment']:.1e} N·m")
    e = estimate(rob, Wa, Pa)
    ours_err = cm.errors(e.contact, e.tip_wrench, C0, W0)
    print(f"ours at defaults: {cm.fmt_err(ours_err)}")

    # --- baseline
    fixed = cm.parse_baseline(args.baseline)
    if fixed:
        m, r = fixed
        C, Wt, dt, nfev, bad = cm.run_reference(rob, Wa, Pa, m, r, r * 1e-3)
        eb = cm.errors(C, Wt, C0, W0)
        base = dict(method=m, rtol=r, atol=r * 1e-3, sec_per_sample=dt, nfev=nfev, errors=eb,
                    failures=bad, meets=cm.no_worse(eb, ours_err))
        tried = [base]
    else:
        print("baseline search (fastest solve_ivp setting at least as accurate as ours):")
        base, tried = cm.choose_baseline(rob, Wa, Pa, C0, W0, ours_err)
    if base is None:
        print("no baseline setting was as accurate as ours; using the most accurate one tried")
        base = min((c for c in tried if c["errors"]), key=lambda c: c["errors"]["contact_max"])
    # time the chosen baseline again on the same samples, and its 'newton' stretch variant
    C, Wt, dt_b, nfev_b, _ = cm.run_reference(rob, Wa, Pa, base["method"], base["rtol"], base["atol"])
    Cn, Wn, dt_n, _, _ = cm.run_reference(rob, Wa, Pa, base["method"], base["rtol"], base["atol"],
                                          stretch="newton")
    en = cm.errors(Cn, Wn, C0, W0)
    base_rate = 1.0 / dt_b
    ratio = rate / base_rate
    ratio_n = rate * dt_n
    print(f"baseline: scipy solve_ivp {base['method']} rtol {base['rtol']:g} atol {base['atol']:g}: "
          f"{dt_b * 1e3:.2f} ms/sample ({base_rate:,.0f} samples/s, {nfev_b:.0f} rhs evals); "
          f"{cm.fmt_err(base['errors'])}")
    print(f"ratio ours / baseline: {ratio:,.0f}x (target >= {RATIO_TARGET}x: "
          f"{'PASS' if ratio >= RATIO_TARGET else 'FAIL'})")
    print(f"  with the baseline's stretch solved by warm Newton instead of the walk-out rule: "
          f"{dt_n * 1e3:.2f} ms/sample, ratio {ratio_n:,.0f}x (errors: {cm.fmt_err(en)})")
    print(f"  (paper, Matlab ode113: 7.3 ms/sample -> ours is {7.3e-3 * rate:,.0f}x)")

    cm.write_json(args, dict(bench="estimate", machine=info, quick=args.quick,
                             settings=dict(rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, batch=n_batch,
                                           unique=len(W), dropped=dropped, accuracy_samples=n_acc),
                             rate=rate, us_per_sample=best / n_batch * 1e6, runs=times,
                             mean_steps=float(est.n_steps.mean()), failed=n_fail,
                             first_call=first_call, ours_errors=ours_err, cross_check=cross,
                             baseline=dict(base, sec_per_sample=dt_b, nfev=nfev_b),
                             baseline_rate=base_rate, ratio=ratio,
                             baseline_newton=dict(sec_per_sample=dt_n, errors=en, ratio=ratio_n),
                             candidates=tried))


if __name__ == "__main__":
    main()
