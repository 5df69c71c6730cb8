"""Control step: base reading + pressures → pressure command (palpate.control's loop body).

One :meth:`HybridController.update` in the tracking phase: the estimate and the Jacobian
∂(c, F_n)/∂p (one compiled call: the adaptive forward kernel, 9 forward differences on
its frozen mesh, two 6×6 condensations), then the damped least-squares step and the
command. Inputs: realistic base readings (shot from random tip loads and pressures).
Target: p99 ≤ 1 ms (1 kHz). Baseline, the plain scipy way in this process: the estimate
by ``palpate.rod.reference.reference_forward`` (solve_ivp) and the Jacobian by forward
differences of it (9 more solves), then numpy's ``lstsq``.
"""

from __future__ import annotations

import gc
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402

P99_US = 1000.0


def _controller(rob):
    from palpate.control.controller import HybridController, Phase
    from palpate.control.settings import Lane, SweepPlan

    ctl = HybridController(rob, SweepPlan((Lane((0.0, -0.01), (0.0, 0.01), 0.5),), 0.094))
    # straight into tracking: the step's cost, not the tare's one-off solve
    ctl.phase = Phase.TRACK
    ctl._t0 = 0.0
    ctl._t_prev = 0.0
    ctl._contact_since = -1.0
    return ctl


def _scipy_step(rob, mdl, b, p, steps):
    from palpate.rod.reference import reference_forward

    def f(bb, pp):
        r = reference_forward(rob, bb, pp, rtol=1e-6, atol=1e-9, method="DOP853", model=mdl)
        return np.concatenate([r["contact"], r["tip_wrench"]])

    y0 = f(b, p)
    J = np.empty((9, 9))
    for k in range(9):
        bb, pp = b.copy(), p.copy()
        if k < 6:
            bb[k] += steps[k]
        else:
            pp[k - 6] += steps[k]
        J[:, k] = (f(bb, pp) - y0) / steps[k]
    G = J[[0, 1, 5], 6:]  # crude: no condensation, just to give it the same final solve
    return np.linalg.lstsq(G, np.ones(3) * 1e-6, rcond=None)[0]


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=None, help="control steps timed (default 5000, quick 500)")
    p.add_argument("--baseline-steps", type=int, default=None, help="scipy steps timed (default 20, quick 3)")
    args = p.parse_args(argv)
    info = cm.start(args, "bench_control: one control step (estimate + Jacobian + command)")
    from palpate.control.jacobian import FD_STEPS
    from palpate.rod.reference import ReferenceModel

    n = args.steps or (500 if args.quick else 5000)
    nb = args.baseline_steps or (3 if args.quick else 20)
    rob = cm.robot()
    W, P, _, _ = cm.realistic_inputs(rob, 200, args.seed)
    print(f"settings: {n} steps cycled over {len(W)} inputs, tracking phase, default tolerances "
          f"(rtol 1e-6), 9 forward differences; baseline solve_ivp DOP853 rtol 1e-6, {nb} steps")
    ctl = _controller(rob)
    ctl.update(1e-3, W[0], P[0])  # compile
    ctl = _controller(rob)
    ns = np.empty(n)
    gc.disable()
    try:
        for i in range(n):
            t = (i + 1) * 1e-3
            a = time.perf_counter_ns()
            ctl.update(t, W[i % len(W)], P[i % len(P)])
            ns[i] = time.perf_counter_ns() - a
    finally:
        gc.enable()
    us = ns / 1e3
    mdl = ReferenceModel(rob)
    bt = np.empty(nb)
    for i in range(nb):
        a = time.perf_counter()
        _scipy_step(rob, mdl, W[i].copy(), P[i].copy(), FD_STEPS)
        bt[i] = time.perf_counter() - a
    med, p99 = float(np.median(us)), float(np.percentile(us, 99))
    base_med = float(np.median(bt)) * 1e6
    p90 = float(np.percentile(us, 90))
    over = float(np.mean(us > P99_US))
    print(f"control step: median {med:.0f} µs, p90 {p90:.0f} µs, p99 {p99:.0f} µs, max {us.max():.0f} µs; "
          f"{100 * over:.2f} % of steps over {P99_US:.0f} µs "
          f"(target p99 ≤ {P99_US:.0f} µs: {'met' if p99 <= P99_US else 'NOT met'})")
    print(f"plain scipy step: median {base_med / 1e3:.1f} ms; ratio {base_med / med:.0f}× "
          f"(scipy / compiled, medians)")
    cm.write_json(args, dict(machine=info, steps=n, median_us=med, p90_us=p90, p99_us=p99,
                             over_1ms=over, max_us=float(us.max()),
                             scipy_median_us=base_med, ratio=base_med / med))


if __name__ == "__main__":
    main()
