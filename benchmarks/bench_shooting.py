"""Shooting (``solve``): time per solve, warm-started and cold, vs a plain scipy baseline.

STIFF-FLOP config, default tolerances (forward rtol 1e-6, residual 1e-10 N / 1e-11 N·m).

- warm: a probing trajectory sampled at 50 Hz (pressures moving from scenario I to I*
  of docs/model.md §10, a tip load growing smoothly to ~0.9 N with friction and a lateral
  wobble); each case solved from the previous solution (``x0``), one call per case as
  in a live simulation; the batch call ``solve(P, T, warm_start=True)`` too.
- cold: random cases (|F| <= 1 N, p in [-0.1, 0.7] atm) from the straight guess
  (``warm_start=False``), homotopy fallback on.

Baseline: ``scipy.optimize.root(method="hybr")`` (MINPACK, finite-difference
Jacobian) over ``palpate.rod.reference.reference_forward``, from the same starting
points, at the fastest solve_ivp setting whose base-reading errors against a tight
solution are at most ours. Target: <= 2 ms per warm solve.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402

LIMIT_MS = 2.0
P_I = np.array([0.25, 0.42, 0.5])  # scenario I [atm]
P_IS = np.array([0.1, 0.5, 0.7])  # scenario I* (after contact)


def trajectory(n: int, rate: float = 50.0):
    """(P (n,3) [Pa], T (n,6)): a smooth probing sweep at ``rate`` Hz."""
    t = np.arange(n) / rate
    dur = n / rate
    a = np.clip(t / (0.3 * dur), 0.0, 1.0)
    a = 0.5 - 0.5 * np.cos(np.pi * a)
    P = ((1 - a)[:, None] * P_I + a[:, None] * P_IS) * cm.ATM
    fn = 0.8 * (0.5 - 0.5 * np.cos(np.pi * t / dur))  # normal force, grows to 0.8 N
    F = np.stack([0.05 * np.sin(2 * np.pi * t / dur * 3), 0.35 * fn, -fn], axis=1)
    return P, np.concatenate([F, np.zeros((n, 3))], axis=1)


def base_errors(X, X0) -> dict:
    ef = np.linalg.norm(X[:, :3] - X0[:, :3], axis=1)
    em = np.linalg.norm(X[:, 3:] - X0[:, 3:], axis=1)
    return dict(force_max=float(np.max(ef)), moment_max=float(np.max(em)))


def ms_stats(sec) -> dict:
    ms = np.asarray(sec) * 1e3
    return dict(median=float(np.median(ms)), mean=float(np.mean(ms)), p90=cm.pct(ms, 90),
                p99=cm.pct(ms, 99), max=float(np.max(ms)), n=len(ms))


def fmt(s):
    return (f"median {s['median']:.3f} ms, mean {s['mean']:.3f}, p90 {s['p90']:.3f}, "
            f"p99 {s['p99']:.3f}, max {s['max']:.2f} ({s['n']} solves)")


class ScipyShooter:
    """Plain scipy shooting: root(hybr) over the reference forward problem."""

    def __init__(self, rob, method, rtol, atol):
        from palpate.rod.reference import ReferenceModel

        self.rob, self.method, self.rtol, self.atol = rob, method, rtol, atol
        self.mdl = ReferenceModel(rob)

    def solve(self, p, target, x0):
        from scipy.optimize import root

        from palpate.rod.reference import reference_forward

        x0 = np.asarray(x0, dtype=float)

        # unknown z = x - x0 from z = 0: MINPACK's finite-difference step is relative to
        # |x_j|, which breaks on the tiny nonzero moments of a warm start; at z = 0 it is
        # the absolute sqrt(eps) = 1e-7 (N, N·m)
        def f(z):
            r = reference_forward(self.rob, x0 + z, p, rtol=self.rtol, atol=self.atol,
                                  method=self.method, model=self.mdl)
            if r["status"] != "ok":  # e.g. no stretch root at a trial point: push back
                return np.full(6, 1e3)
            return r["tip_wrench"] - target

        s = root(f, np.zeros(6), method="hybr", options=dict(xtol=1e-12, eps=1e-14))
        ok = bool(s.success) and np.all(np.abs(s.fun[:3]) <= 1e-10) and np.all(np.abs(s.fun[3:]) <= 1e-11)
        return x0 + s.x, ok, s.nfev


def run_scipy(sh, P, T, X0, warm: bool):
    from palpate.rod.reference import straight_base_wrench

    X = np.full((len(P), 6), np.nan)
    secs, nfev, conv = [], [], []
    prev = None
    for i in range(len(P)):
        x0 = prev if (warm and prev is not None) else (X0[i] if X0 is not None else
                                                        straight_base_wrench(sh.rob, T[i], model=sh.mdl))
        t0 = time.perf_counter()
        x, ok, nf = sh.solve(P[i], T[i], x0)
        secs.append(time.perf_counter() - t0)
        nfev.append(nf)
        conv.append(ok)
        X[i] = x
        prev = x
    return X, np.array(secs), np.array(nfev), np.array(conv)


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    p.add_argument("--baseline", metavar="METHOD:RTOL", default=None,
                   help="use this solve_ivp setting for the baseline instead of searching")
    args = p.parse_args(argv)
    info = cm.start(args, "bench_shooting: shooting solve, warm and cold")
    from palpate.rod import DEFAULT_ATOL, DEFAULT_RTOL, solve
    from palpate.rod.reference import straight_base_wrench

    n_warm = 30 if args.quick else 1000
    n_cold = 10 if args.quick else 200
    n_bwarm = 3 if args.quick else 40
    n_bcold = 2 if args.quick else 20
    rob = cm.robot()
    tight = dict(rtol=1e-12, atol=1e-15, tol_force=1e-12, tol_moment=1e-13)
    print(f"settings: forward rtol {DEFAULT_RTOL:g}, atol {DEFAULT_ATOL:g}; residual tolerances "
          f"1e-10 N, 1e-11 N·m (defaults); warm: {n_warm}-case 50 Hz trajectory, cold: {n_cold} "
          f"random cases; accuracy of the base reading against solve(rtol 1e-12, tol 1e-12 N)")

    Pw, Tw = trajectory(n_warm)
    solve(rob, Pw[:1], Tw[:1])  # load the kernels
    # warm, one call per case
    secs, its, conv = [], [], []
    X = np.empty((n_warm, 6))
    prev = None
    for i in range(n_warm):
        t0 = time.perf_counter()
        r = solve(rob, Pw[i], Tw[i], x0=prev)
        secs.append(time.perf_counter() - t0)
        its.append(r.iterations)
        conv.append(r.converged)
        X[i] = r.base_wrench
        prev = r.base_wrench if r.converged else None
    s_warm = ms_stats(secs)
    conv = np.array(conv)
    print(f"ours warm (x0 = previous solution): {fmt(s_warm)}; {conv.sum()}/{n_warm} converged; "
          f"iterations mean {np.mean(its):.2f}")
    print(f"  limit {LIMIT_MS} ms: {'PASS' if s_warm['median'] <= LIMIT_MS else 'FAIL'} (median), "
          f"{'PASS' if s_warm['mean'] <= LIMIT_MS else 'FAIL'} (mean)")
    t0 = time.perf_counter()
    rb = solve(rob, Pw, Tw, warm_start=True)
    batch_ms = (time.perf_counter() - t0) / n_warm * 1e3
    print(f"ours warm, one batch call solve(P, T, warm_start=True): {batch_ms:.3f} ms/solve; "
          f"{rb.converged.sum()}/{n_warm} converged")
    # cold
    Pc, Tc = cm.random_loads(n_cold, args.seed + 100)
    secs_c, conv_c, hom_c, its_c = [], [], [], []
    Xc = np.empty((n_cold, 6))
    for i in range(n_cold):
        t0 = time.perf_counter()
        r = solve(rob, Pc[i], Tc[i], warm_start=False)
        secs_c.append(time.perf_counter() - t0)
        conv_c.append(r.converged)
        hom_c.append(r.homotopy)
        its_c.append(r.iterations)
        Xc[i] = r.base_wrench
    conv_c = np.array(conv_c)
    hom_c = np.array(hom_c)
    secs_c = np.array(secs_c)
    s_cold = ms_stats(secs_c)
    s_cold_ok = ms_stats(secs_c[conv_c & ~hom_c]) if np.any(conv_c & ~hom_c) else None
    print(f"ours cold (straight guess): {fmt(s_cold)}; {conv_c.sum()}/{n_cold} converged, "
          f"{hom_c.sum()} used the homotopy ({(conv_c & hom_c).sum()} of them converged)")
    if s_cold_ok:
        print(f"  cold, plain Newton cases only: {fmt(s_cold_ok)}; iterations mean "
              f"{np.mean(np.array(its_c)[conv_c & ~hom_c]):.2f}")
    n_nc = int((~conv_c).sum())
    if n_nc:
        S = Pc[~conv_c].sum(axis=1) / cm.ATM
        print(f"  the {n_nc} non-converged cases have p1+p2+p3 in [{S.min():.2f}, {S.max():.2f}] atm "
              f"(the section balloons above ~1.6 atm: no stretch root)")

    # accuracy of ours on the baseline's cases
    iw = np.arange(n_bwarm)
    ic = np.flatnonzero(conv_c)[:n_bcold]
    Xw_t = solve(rob, Pw[iw], Tw[iw], x0=X[iw], **tight).base_wrench
    Xc_t = solve(rob, Pc[ic], Tc[ic], x0=Xc[ic], **tight).base_wrench
    ours_err = base_errors(np.concatenate([X[iw], Xc[ic]]), np.concatenate([Xw_t, Xc_t]))
    print(f"ours base-reading error: force {ours_err['force_max']:.2e} N, moment "
          f"{ours_err['moment_max']:.2e} N·m (max over {len(iw) + len(ic)} cases)")

    # baseline: choose the setting on the cold cases
    fixed = cm.parse_baseline(args.baseline)
    cands = [fixed] if fixed else [("RK45", 1e-6), ("RK45", 1e-7), ("DOP853", 1e-6), ("DOP853", 1e-7)]
    X0c = np.array([straight_base_wrench(rob, t) for t in Tc[ic]])
    chosen = None
    print("baseline: scipy.optimize.root(hybr, xtol 1e-12) over reference_forward")
    for method, rt in cands:
        sh = ScipyShooter(rob, method, rt, rt * 1e-3)
        Xb, sb, nfb, cb = run_scipy(sh, Pc[ic], Tc[ic], X0c, warm=False)
        if not np.any(cb):
            print(f"  {method:6s} rtol {rt:.0e}: no case converged")
            continue
        # accuracy over the cases the baseline solved (its failures are counted, not timed out)
        eb = base_errors(Xb[cb], Xc_t[cb])
        good = eb["force_max"] <= ours_err["force_max"] and eb["moment_max"] <= ours_err["moment_max"]
        print(f"  {method:6s} rtol {rt:.0e}: cold {np.median(sb) * 1e3:.1f} ms/solve median, "
              f"{np.mean(nfb):.1f} forward evals, {cb.sum()}/{len(cb)} converged; error (converged "
              f"cases) force "
              f"{eb['force_max']:.2e} N, moment {eb['moment_max']:.2e} N·m"
              + ("  <- as accurate as ours" if good else ""))
        if good and (chosen is None or np.median(sb) < chosen[2]["median"] / 1e3):
            chosen = (method, rt, ms_stats(sb), eb, nfb, cb)
        if fixed:
            chosen = chosen or (method, rt, ms_stats(sb), eb, nfb, cb)
    if chosen is None:
        print("  no baseline setting was as accurate as ours; using the last one tried")
        chosen = (method, rt, ms_stats(sb), eb, nfb, cb)
    method, rt, sb_cold, eb_cold, nfb_cold, cb_cold = chosen
    sh = ScipyShooter(rob, method, rt, rt * 1e-3)
    # warm baseline: same trajectory, x0 = its previous solution (first from our solution)
    # warm baseline: case 0 from the straight guess (not timed), then each case from the
    # baseline's previous solution
    Xbw, sbw, nfbw, cbw = run_scipy(sh, Pw[iw], Tw[iw], None, warm=True)
    Xbw, sbw, nfbw, cbw = Xbw[1:], sbw[1:], nfbw[1:], cbw[1:]
    sb_warm = ms_stats(sbw)
    eb_warm = base_errors(Xbw[cbw], Xw_t[1:][cbw]) if np.any(cbw) else dict(force_max=np.nan, moment_max=np.nan)
    print(f"baseline {method} rtol {rt:g}: warm {fmt(sb_warm)}, {np.mean(nfbw):.1f} forward "
          f"evals, {cbw.sum()}/{len(cbw)} converged, error force {eb_warm['force_max']:.1e} N, "
          f"moment {eb_warm['moment_max']:.1e} N·m")
    print(f"baseline {method} rtol {rt:g}: cold {fmt(sb_cold)}, {int(np.sum(cb_cold))}/{len(cb_cold)} "
          f"converged (hybr from the straight guess)")
    ratio_w = sb_warm["median"] / s_warm["median"]
    ratio_c = sb_cold["median"] / (s_cold_ok or s_cold)["median"]
    print(f"ratio baseline / ours (median): warm {ratio_w:,.0f}x, cold {ratio_c:,.0f}x")

    cm.write_json(args, dict(bench="shooting", machine=info, quick=args.quick,
                             warm=s_warm, warm_batch_ms=batch_ms, warm_converged=int(conv.sum()),
                             warm_n=n_warm, warm_iterations=float(np.mean(its)),
                             cold=s_cold, cold_newton=s_cold_ok, cold_converged=int(conv_c.sum()),
                             cold_n=n_cold, cold_homotopy=int(hom_c.sum()), ours_errors=ours_err,
                             baseline=dict(method=method, rtol=rt, warm=sb_warm, cold=sb_cold,
                                           warm_errors=eb_warm, cold_errors=eb_cold,
                                           warm_nfev=float(np.mean(nfbw)),
                                           cold_nfev=float(np.mean(nfb_cold)),
                                           cold_converged=int(np.sum(cb_cold)), cold_n=len(cb_cold),
                                           warm_converged=int(np.sum(cbw)), warm_n=len(cbw)),
                             ratio_warm=ratio_w, ratio_cold=ratio_c))


if __name__ == "__main__":
    main()
