"""Where the forward kernel's time goes (for performance work on rod/; not a benchmark).

Measures, on the STIFF-FLOP config at default tolerances with realistic inputs:
steps / rejections / right-hand-side evaluations per sample; the cost of one ``rhs``
call and of the stretch solve inside it (fast path: Newton + certification; scan
fallback), on states actually visited along the backbone; the split of a sample's
time; and the speed/accuracy trade-off of looser tolerances against the accuracy
requirement (contact 1 µm, tip force 1e-5 N).

    python benchmarks/profile_kernels.py [--quick]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

import _common as cm  # noqa: E402
from palpate.rod import model, params, stretch  # noqa: E402
from palpate.rod.forward import WORK_SIZE, forward_sample  # noqa: E402
from palpate.rod.integrators import integrate_adaptive  # noqa: E402
from palpate.rod.params import breakpoints, pack_params  # noqa: E402

LAM_WORK = getattr(stretch, "LAM_WORK", 1)


@njit(cache=False)
def _time_rhs(P, ch, pk, Y, LW, G, reps, dy):
    """rhs on every state; LW (n, LAM_WORK) the per-sample stretch work arrays (or (n, 1)),
    G (n,) the warm-start lambda put into LW[:, 0] before each call."""
    lam = np.empty(LW.shape[1])
    acc = 0.0
    for _ in range(reps):
        for i in range(Y.shape[0]):
            for k in range(LW.shape[1]):
                lam[k] = LW[i, k]
            lam[0] = G[i]
            model.rhs(P, ch[i], pk[i], Y[i], lam, dy)
            acc += dy[0]
    return acc


@njit(cache=False)
def _time_prepare(P, PK, N0, reps):
    lw = np.empty(LAM_WORK)
    acc = 0.0
    for _ in range(reps):
        for i in range(PK.shape[0]):
            stretch.prepare_stretch(P, PK[i], N0[i], lw)
            acc += lw[1]
    return acc


@njit(cache=False)
def _time_bracket(P, ch, N3, S, G, LW, reps):
    acc = 0.0
    for _ in range(reps):
        for i in range(N3.shape[0]):
            b = 1 if ch[i] else 4
            acc += stretch._newton_in_bracket(stretch.stretch_law(P, ch[i]), N3[i], S[i], G[i], LW[i, b + 1],
                                           LW[i, b + 2])[0]
    return acc


@njit(cache=False)
def _time_stretch(P, ch, N3, S, G, reps):
    acc = 0.0
    for _ in range(reps):
        for i in range(N3.shape[0]):
            acc += stretch.solve_stretch(P, ch[i], N3[i], S[i], G[i])
    return acc


@njit(cache=False)
def _time_scan(P, ch, N3, S, G, reps):
    acc = 0.0
    for _ in range(reps):
        for i in range(N3.shape[0]):
            acc += stretch._scan_stretch(P, ch[i], N3[i], S[i], G[i])
    return acc


@njit(cache=False)
def _newton_only(P, chambered, N3, S, x):
    for _ in range(12):
        F, dF, am, scale = stretch.stretch_residual(P, x, chambered, N3, S)
        if abs(F) <= stretch.LAMBDA_RTOL * scale:
            return x
        x = x - F / dF
    return x


@njit(cache=False)
def _time_newton(P, ch, N3, S, G, reps):
    acc = 0.0
    for _ in range(reps):
        for i in range(N3.shape[0]):
            acc += _newton_only(P, ch[i], N3[i], S[i], G[i])
    return acc


@njit(cache=False)
def _count_newton(P, ch, N3, S, G, out):
    for i in range(N3.shape[0]):
        x = G[i]
        k = 0
        while k < 13:
            F, dF, am, scale = stretch.stretch_residual(P, x, ch[i], N3[i], S[i])
            if abs(F) <= stretch.LAMBDA_RTOL * scale:
                break
            x = x - F / dF
            k += 1
        out[i] = k


if hasattr(stretch, "_monotone_sign"):
    @njit(cache=False)
    def _cert_one(P, ch, N3, S, a, b):
        if stretch._area_positive_on(P, ch, a, b):
            c0, c1, c2, c3, c4 = stretch._stretch_poly(P, ch, N3, S)
            return stretch._monotone_sign(c1, c2, c3, c4, a, b) != 0
        return False
else:
    @njit(cache=False)
    def _cert_one(P, ch, N3, S, a, b):
        if stretch._area_positive_on(P, ch, a, b):
            c = stretch._stretch_poly(P, ch, N3, S)
            return stretch._monotone_on(c, a, b)
        return False


@njit(cache=False)
def _time_certify(P, ch, N3, S, X, reps):
    """The per-call certification of solve_stretch's fast path (rod/stretch.py internals)."""
    acc = 0.0
    for _ in range(reps):
        for i in range(N3.shape[0]):
            x = X[i]
            d = abs(x - 1.0) * (1.0 + 1e-9) + 1e-12
            a = max(P[params.LAM_LO], 1.0 - d)
            b = min(P[params.LAM_HI], 1.0 + d)
            if _cert_one(P, ch[i], N3[i], S[i], a, b):
                acc += 1.0
    return acc


@njit(cache=False)
def _time_residual(P, ch, N3, S, X, reps):
    acc = 0.0
    for _ in range(reps):
        for i in range(N3.shape[0]):
            F, dF, am, scale = stretch.stretch_residual(P, X[i], ch[i], N3[i], S[i])
            acc += F
    return acc


@njit(cache=False)
def _batch_time(P, bp, ch, oi, Pr, W, rtol, atol, counts):
    contact = np.empty(3)
    wrench = np.empty(6)
    frame = np.empty(9)
    shape = np.empty((0, 3))
    mh = np.empty(0)
    ms = np.empty(0, dtype=np.int64)
    cnt = np.zeros(3, dtype=np.int64)
    y = np.empty(18)
    work = np.empty(WORK_SIZE)
    for i in range(Pr.shape[0]):
        forward_sample(P, bp, ch, oi, Pr[i], W[i], rtol, atol, contact, wrench, frame, shape, mh, ms,
                       cnt, y, work)
        counts[i, 0] = cnt[0]
        counts[i, 1] = cnt[1]
        counts[i, 2] = cnt[2]


def bench(fn, *a, reps, n, repeat=5):
    """ns per call, best of ``repeat`` (the machine may be shared)."""
    fn(*a, 1)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*a, reps)
        best = min(best, time.perf_counter() - t0)
    return best / (reps * n) * 1e9


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    args = p.parse_args(argv)
    cm.start(args, "profile_kernels: where the forward kernel's time goes")
    from palpate.rod import DEFAULT_ATOL, DEFAULT_RTOL, estimate

    rob = cm.robot()
    n = 100 if args.quick else 400
    W, Pr, _, _ = cm.realistic_inputs(rob, n, args.seed)
    P = pack_params(rob)
    bp, ch, oi = breakpoints(P)
    rtol, atol = float(DEFAULT_RTOL), float(DEFAULT_ATOL)

    # --- steps and evaluations per sample
    counts = np.zeros((len(W), 3), dtype=np.int64)
    _batch_time(P, bp, ch, oi, Pr[:2], W[:2], rtol, atol, counts[:2])
    reps = 20 if args.quick else 100
    t0 = time.perf_counter()
    for _ in range(reps):
        _batch_time(P, bp, ch, oi, Pr, W, rtol, atol, counts)
    t_sample = (time.perf_counter() - t0) / (reps * len(W)) * 1e9
    acc, rej, nfev = counts.mean(axis=0)
    print(f"per sample: {acc:.2f} accepted steps, {rej:.2f} rejected, {nfev:.1f} rhs evaluations "
          f"(min {counts[:, 2].min()}, max {counts[:, 2].max()}); {t_sample / 1e3:.2f} µs per sample "
          f"-> {t_sample / nfev:.0f} ns per rhs evaluation all included")

    # --- states along the backbone (chambered section and caps), with their stretch and the
    # per-sample stretch work array (prepare_stretch) the forward kernel uses
    Ys, CH, PK, LWS, LAMS, N0 = [], [], [], [], [], []
    l_m, l_c = bp[-1], bp[1]
    K = np.empty((7, 18))
    ytmp, ynew = np.empty(18), np.empty(18)
    cnt = np.zeros(3, dtype=np.int64)
    n_states = min(len(W), 60 if args.quick else 200)
    for i in range(n_states):
        pk = np.empty(3)
        model.pressure_terms(P, Pr[i], pk)
        y0 = np.empty(18)
        model.base_state(P, W[i], y0)
        lw = np.ones(LAM_WORK)
        if LAM_WORK > 1:
            stretch.prepare_stretch(P, pk, y0[12:15].copy(), lw)
        N0.append(y0[12:15].copy())
        for s_end in np.linspace(0.0005, l_m - 0.0005, 12):
            y = y0.copy()
            bps = np.append(bp[bp < s_end], s_end)
            chs = ch[: len(bps) - 1].copy()
            lam_io = lw.copy()
            lam_io[0] = 1.0
            integrate_adaptive(P, bps, chs, np.full(len(bps), -1, dtype=np.int64), pk, y, rtol, atol,
                               0.01, np.empty((0, 3)), np.empty(0), np.empty(0, dtype=np.int64), cnt,
                               lam_io, K, ytmp, ynew)
            c = int(l_c < s_end < l_m - l_c)
            dy = np.empty(18)
            lam_io = lw.copy()
            lam_io[0] = 1.0
            model.rhs(P, c, pk, y, lam_io, dy)
            Ys.append(y)
            CH.append(c)
            PK.append(pk)
            LWS.append(lw)
            LAMS.append(lam_io[0])
    Y = np.array(Ys)
    CHA = np.array(CH, dtype=np.int64)
    PKA = np.array(PK)
    LW = np.array(LWS)
    LW1 = LW[:, :1].copy()
    LAM = np.array(LAMS)
    nst = len(Y)
    N3 = np.einsum("ij,ij->i", Y[:, [5, 8, 11]], Y[:, 12:15])
    S = np.where(CHA == 1, PKA[:, 0], 0.0)
    if LAM_WORK > 1:
        b = np.where(CHA == 1, 1, 4)
        lim = LW[np.arange(nst), b]
        in_br = float(np.mean((lim > 0) & (np.abs(N3) <= lim)))
        cert = float(np.mean(LW[:, 1] > 0))
    else:
        in_br = cert = 0.0
    print(f"states: {nst} points along the backbone ({CHA.mean():.0%} in the chambered section); "
          f"stretch lambda in [{LAM.min():.4f}, {LAM.max():.4f}], median {np.median(LAM):.4f}; "
          f"per-sample bracket certified for {cert:.0%} of the samples (chambered), covers "
          f"{in_br:.0%} of the states")

    r = 200 if args.quick else 1000
    dy = np.empty(18)
    rows = []
    for label, dl in (("exact", 0.0), ("off by 1e-4", 1e-4), ("off by 1e-3", 1e-3), ("cold (1.0)", None)):
        G = np.ones(nst) if dl is None else LAM * (1 + dl)
        t_rhs_b = bench(lambda *a, G=G: _time_rhs(P, CHA, PKA, Y, LW, G, a[-1], dy), reps=r, n=nst)
        t_rhs_u = bench(lambda *a, G=G: _time_rhs(P, CHA, PKA, Y, LW1, G, a[-1], dy), reps=r, n=nst)
        t_br = bench(lambda *a, G=G: _time_bracket(P, CHA, N3, S, G, LW, a[-1]), reps=r, n=nst) \
            if LAM_WORK > 1 else float("nan")
        t_str = bench(lambda *a, G=G: _time_stretch(P, CHA, N3, S, G, a[-1]), reps=r, n=nst)
        its = np.empty(nst, dtype=np.int64)
        _count_newton(P, CHA, N3, S, G, its)
        rows.append((label, t_rhs_b, t_br, t_rhs_u, t_str, its.mean()))
    try:  # rod/stretch.py internals; they change
        t_cert = bench(lambda *a: _time_certify(P, CHA, N3, S, LAM, a[-1]), reps=r, n=nst)
    except Exception:  # noqa: BLE001
        t_cert = float("nan")
    t_scan = bench(lambda *a: _time_scan(P, CHA, N3, S, LAM, a[-1]), reps=max(1, r // 10), n=nst)
    N0A = np.array(N0)
    t_prep = bench(lambda *a: _time_prepare(P, PKA[::12].copy(), N0A, a[-1]), reps=r, n=len(N0A)) \
        if LAM_WORK > 1 else 0.0
    print("ns per call, by quality of the warm start lambda_guess (best of 5; the machine may be shared):")
    print("  guess         rhs (bracket)  bracket Newton   rhs (no bracket)  solve_stretch  Newton its")
    for label, a, b, c, d, e in rows:
        print(f"  {label:12s} {a:9.0f}      {b:9.0f} ({b / a:3.0%})  {c:9.0f}       {d:9.0f} ({d / c:3.0%})  {e:.2f}")
    print(f"  per-call certification of solve_stretch (no bracket) {t_cert:.0f} ns; scan fallback "
          f"{t_scan:.0f} ns; prepare_stretch {t_prep:.0f} ns per sample")
    t_rhs0, t_br0 = rows[1][1], rows[1][2]
    part_rhs = nfev * t_rhs0
    print(f"sample split (guess off by 1e-4, typical between stages): rhs {nfev:.1f} x {t_rhs0:.0f} ns = "
          f"{part_rhs / 1e3:.2f} µs ({part_rhs / t_sample:.0%} of {t_sample / 1e3:.2f} µs), of which "
          f"the stretch Newton {nfev * t_br0 / 1e3:.2f} µs ({nfev * t_br0 / t_sample:.0%}); "
          f"prepare_stretch {t_prep / 1e3:.2f} µs ({t_prep / t_sample:.0%}); the rest (stage sums, "
          f"error norm, controller, set-up) {(t_sample - part_rhs - t_prep) / 1e3:.2f} µs "
          f"({(t_sample - part_rhs - t_prep) / t_sample:.0%})")

    # --- tolerance vs speed vs accuracy
    print("tolerance trade-off (max errors vs scipy DOP853 rtol 1e-12; throughput of a 20,000 batch, best of 3):")
    na = 20 if args.quick else 40
    C0, W0, _ = cm.tight_truth(rob, W[:na], Pr[:na])
    Wb, Pb = cm.tiled(W, 20000), cm.tiled(Pr, 20000)
    for rt in (1e-7, 1e-6, 2e-6, 3e-6, 5e-6, 1e-5, 1e-4):
        at = rt * 1e-3
        e = estimate(rob, W[:na], Pr[:na], rtol=rt, atol=at)
        err = cm.errors(e.contact, e.tip_wrench, C0, W0)
        estimate(rob, Wb[:10], Pb[:10], rtol=rt, atol=at)
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            eb = estimate(rob, Wb, Pb, rtol=rt, atol=at)
            best = min(best, time.perf_counter() - t0)
        rate = len(Wb) / best
        ok = err["contact_max"] <= 1e-6 and err["force_max"] <= 1e-5
        print(f"  rtol {rt:.0e} atol {at:.0e}: {rate:9,.0f} samples/s, {eb.n_steps.mean():.2f} steps; "
              f"contact {err['contact_max']:.1e} m, force {err['force_max']:.1e} N, moment "
              f"{err['moment_max']:.1e} N·m" + ("  meets item 8" if ok else ""))


if __name__ == "__main__":
    main()
