"""Cost of the per-sample uncertainty (estimate + Jacobian + nonlinearity check) vs the plain
estimate, and vs the plain scipy way (a numerical Jacobian of palpate.rod.reference).

STIFF-FLOP config, default tolerances, the twin's [noise] table. Inputs: base readings
shot from random tip loads (|F| <= 1 N) at random pressures in [-0.1, 0.7] atm, tiled to
the batch size. Target: uncertainty <= 10x the plain estimate per sample. Baseline:
central differences of the scipy reference (solve_ivp RK45 rtol 1e-8, 18 solves + the
nominal one per sample), on a subsample, in the same process. Times are CPU times of this
process (``time.process_time``): on a machine shared with other jobs wall-clock times
swing by 2x from run to run, CPU times by ~10 %.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402

RATIO_TARGET = 10.0
BASE_RTOL = 1e-8


def _ref_jacobian(rob, mdl, w, p, steps):
    from palpate.rod.reference import reference_forward

    def f(wi, pi):
        r = reference_forward(rob, wi, pi, rtol=BASE_RTOL, atol=BASE_RTOL * 1e-3, method="RK45", model=mdl)
        return np.concatenate([r["contact"], r["tip_wrench"]])

    f0 = f(w, p)
    x = np.concatenate([w, p])
    J = np.empty((9, 9))
    for k in range(9):
        xp, xm = x.copy(), x.copy()
        xp[k] += steps[k]
        xm[k] -= steps[k]
        J[:, k] = (f(xp[:6], xp[6:]) - f(xm[:6], xm[6:])) / (2 * steps[k])
    return f0, J


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    args = p.parse_args(argv)
    info = cm.start(args, "bench_uncertainty: per-sample covariance by linearisation")
    from palpate.rod import DEFAULT_ATOL, DEFAULT_RTOL, estimate
    from palpate.rod.reference import ReferenceModel
    from palpate.rod.uncertainty import estimate_uncertainty
    from palpate.sim.phantom import load_phantom
    from palpate.sim.sensors import noise_from_sensors

    rob = cm.robot()
    nz = noise_from_sensors(load_phantom().sensors)
    n_unique = 30 if args.quick else 500
    n_batch = 2_000 if args.quick else 50_000
    n_ref = 2 if args.quick else 20
    repeats = 3
    W, P, _, dropped = cm.realistic_inputs(rob, n_unique, args.seed)
    print(f"settings: rtol {DEFAULT_RTOL:g}, atol {DEFAULT_ATOL:g}; batch {n_batch} samples "
          f"({len(W)} unique, tiled); best of {repeats}; noise: the twin's sensors")
    estimate(rob, W[:1], P[:1])
    estimate_uncertainty(rob, W[:1], P[:1], nz)
    Wb, Pb = cm.tiled(W, n_batch), cm.tiled(P, n_batch)
    tp, tu = [], []
    for _ in range(repeats):
        t0 = time.process_time()
        estimate(rob, Wb, Pb)
        tp.append(time.process_time() - t0)
        t0 = time.process_time()
        u = estimate_uncertainty(rob, Wb, Pb, nz)
        tu.append(time.process_time() - t0)
    plain, unc = min(tp) / n_batch, min(tu) / n_batch
    ratio = unc / plain
    print(f"plain estimate: {plain * 1e6:.1f} µs/sample; with uncertainty: {unc * 1e6:.1f} µs/sample")
    print(f"cost ratio uncertainty / plain: {ratio:.2f}x (target <= {RATIO_TARGET:g}x: "
          f"{'PASS' if ratio <= RATIO_TARGET else 'FAIL'}); flagged nonlinear "
          f"{int(np.sum(u.flag == 1))}, failed {int(np.sum(u.flag == 2))} of {n_batch}")

    # --- the plain scipy way, on a subsample
    mdl = ReferenceModel(rob)
    steps = np.array([1e-3] * 3 + [1e-4] * 3 + [10.0] * 3)
    t0 = time.process_time()
    Jr = [_ref_jacobian(rob, mdl, W[i], P[i], steps)[1] for i in range(n_ref)]
    ref = (time.process_time() - t0) / n_ref
    Jo = estimate_uncertainty(rob, W[:n_ref], P[:n_ref], nz).jacobian
    scale = np.abs(np.array(Jr)).max(axis=2, keepdims=True)
    dev = float(np.max(np.abs(Jo - np.array(Jr)) / np.where(scale > 0, scale, 1)))
    print(f"baseline: central differences of palpate.rod.reference (solve_ivp RK45 rtol {BASE_RTOL:g}, "
          f"19 solves/sample) on {n_ref} samples: {ref * 1e3:.1f} ms/sample")
    print(f"ratio baseline / ours: {ref / unc:,.0f}x; Jacobians agree to {dev:.1e} (row-relative)")
    cm.write_json(args, dict(bench="uncertainty", machine=info, quick=args.quick,
                             settings=dict(rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, batch=n_batch,
                                           unique=len(W), dropped=dropped, reference_samples=n_ref),
                             plain_us=plain * 1e6, uncertainty_us=unc * 1e6, ratio=ratio,
                             baseline_ms=ref * 1e3, speedup_vs_baseline=ref / unc, jacobian_dev=dev))


if __name__ == "__main__":
    main()
