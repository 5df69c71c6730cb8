"""The shooting solver's Newton loop as one compiled kernel (docs/numerics.md, "Shooting").

:func:`newton_kernel` is :func:`palpate.rod.shooting._newton` (its Python form, kept for
tip-load laws that are plain Python callables) without a Python call per evaluation: the
forward integration, the frozen-mesh Jacobian, the backtracking line search and the
Levenberg–Marquardt fallback run in compiled code, and the tip-load law is either a fixed
load or a compiled law called through its C address (:mod:`palpate.rod.tip_law`). The
algorithm, its constants and its decisions are those of the Python form, step for step;
only the order of a few floating-point sums differs (tests/rod/test_rod_newton_kernel.py
compares the two).
"""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from .forward import forward_sample
from .integrators import integrate_mesh
from .model import base_state, orthonormalize_frame, pressure_terms, tip_outputs
from .state import ST_OK, Status
from .stretch import LAM_WORK, prepare_stretch
from .tip_law import FIXED, call_law

__all__ = ["newton_kernel", "frozen_outputs", "MAX_STEP_FORCE", "ST_NOT_CONVERGED"]

#: largest change of the base force in one Newton step [N] (moments: times L)
MAX_STEP_FORCE = 10.0
ST_NOT_CONVERGED = int(Status.NOT_CONVERGED)


@kernel
def frozen_outputs(P, chambered, p3, x, deltas, mesh_h, mesh_seg, nsteps, wrench, contact, frame):
    """Tip outputs on a frozen mesh for x and x + deltas[k] e_k (k = 0..5).

    Row 0 of wrench (7,6), contact (7,3), frame (7,9) is the nominal; row k+1 the
    k-th perturbation. Returns a status.
    """
    pk = np.empty(3)
    pressure_terms(P, p3, pk)
    y = np.empty(18)
    wb = np.empty(6)
    lam_io = np.empty(LAM_WORK)
    K = np.empty((7, 18))
    ytmp = np.empty(18)
    ynew = np.empty(18)
    for k in range(7):
        for j in range(6):  # element-wise: a slice copy compiles numba's shape-error message
            wb[j] = x[j]
        if k > 0:
            wb[k - 1] += deltas[k - 1]
        base_state(P, wb, y)
        prepare_stretch(P, pk, y[12:15], lam_io)
        st = integrate_mesh(P, chambered, pk, y, mesh_h, mesh_seg, nsteps, lam_io, K, ytmp, ynew)
        if st != ST_OK:
            return st
        orthonormalize_frame(y)
        tip_outputs(P, y, contact[k], wrench[k])
        for j in range(9):
            frame[k, j] = y[3 + j]
    return ST_OK


@kernel
def _law(address, lawP, table, c, frame, lawout, t):
    """The tip load the law gives at (c (3,), frame (9,)) into t (6,), unscaled."""
    if address == FIXED:
        for j in range(6):
            t[j] = lawP[j]
    else:
        call_law(address, c, frame, lawP, table, lawout)
        for j in range(6):
            t[j] = lawout[j]


@kernel
def _converged(r, tol_f, tol_m):
    for j in range(3):
        if not abs(r[j]) <= tol_f:
            return False
    for j in range(3, 6):
        if not abs(r[j]) <= tol_m:
            return False
    return True


@kernel
def _lu_solve(A, b, x):
    """x = A^-1 b by LU with partial pivoting (LAPACK dgesv's algorithm) on a copy of A
    (6,6); False where a pivot is exactly 0 (numpy raises LinAlgError there)."""
    n = A.shape[0]
    M = A.copy()
    for i in range(n):
        x[i] = b[i]
    for k in range(n):
        p = k
        big = abs(M[k, k])
        for i in range(k + 1, n):
            if abs(M[i, k]) > big:
                big = abs(M[i, k])
                p = i
        if M[p, k] == 0.0:
            return False
        if p != k:
            for j in range(n):
                M[k, j], M[p, j] = M[p, j], M[k, j]
            x[k], x[p] = x[p], x[k]
        for i in range(k + 1, n):
            f = M[i, k] / M[k, k]
            M[i, k] = f
            for j in range(k + 1, n):
                M[i, j] -= f * M[k, j]
            x[i] -= f * x[k]
    for k in range(n - 1, -1, -1):
        s = x[k]
        for j in range(k + 1, n):
            s -= M[k, j] * x[j]
        x[k] = s / M[k, k]
    return True


@kernel
def _trial(P, bp, ch, oi, p3, xt, scale, address, lawP, table, rtol, atol, D, tol_f, tol_m,
           ws_c, ws_w, ws_f, ws_r, shape, mesh_h, mesh_seg, counters, y, work, lawout, t):
    """Forward solve at xt: writes contact ws_c, wrench ws_w, frame ws_f, residual ws_r.
    Returns (ok, f = |D r|^2, converged); ok is False where the forward solve fails or
    the residual is not finite (the Python form's ``None``)."""
    st = forward_sample(P, bp, ch, oi, p3, xt, rtol, atol, ws_c, ws_w, ws_f, shape, mesh_h,
                        mesh_seg, counters, y, work)
    if st != ST_OK:
        return False, 0.0, False
    _law(address, lawP, table, ws_c, ws_f, lawout, t)
    f = 0.0
    for j in range(6):
        ws_r[j] = ws_w[j] - scale * t[j]
        if not np.isfinite(ws_r[j]):
            return False, 0.0, False
        rs = D[j] * ws_r[j]
        f += rs * rs
    return True, f, _converged(ws_r, tol_f, tol_m)


@kernel
def newton_kernel(P, bp, ch, oi, p3, x0, scale, address, lawP, table, nout, rtol, atol, tol_f,
                  tol_m, max_iter, L, deltas, D, mesh_h, mesh_seg, x, r, c, frame, w):
    """Newton with backtracking, and Levenberg–Marquardt steps where the line search fails,
    on one case (docs/numerics.md, "Shooting"): the base reading x (6,) [N, N·m] whose
    forward integration carries ``scale`` times the law's tip load.

    Parameters
    ----------
    P, bp, ch, oi : the robot's packed parameters and integration pieces (:mod:`.params`)
    p3 : (3,) pressures [Pa]; x0 : (6,) start [N, N·m]
    scale : factor on the law's load (the homotopy's a)
    address, lawP, table, nout : the law (:mod:`.tip_law`; address 0: fixed load lawP[:6])
    rtol, atol : forward tolerances; tol_f [N], tol_m [N·m]: convergence; max_iter
    L : length scale of the moments [m]; deltas (6,): difference steps; D (6,): residual scale
    mesh_h (M,), mesh_seg (M,) : work arrays for the recorded mesh

    Writes x (6,), residual r (6,) [N, N·m] (NaN if the start fails), contact c (3,) [m],
    frame (9,), tip load w (6,). Returns (status, iterations).
    """
    shape = np.empty((0, 3))
    counters = np.zeros(3, dtype=np.int64)
    y = np.empty(18)
    work = np.empty(9 * 18 + 3 + LAM_WORK)
    lawout = np.empty(max(nout, 6))
    t = np.empty(6)
    t0 = np.empty(6)
    Wk = np.empty((7, 6))
    Ck = np.empty((7, 3))
    Fk = np.empty((7, 9))
    J = np.empty((6, 6))
    Js = np.empty((6, 6))
    A = np.empty((6, 6))
    rs = np.empty(6)
    g = np.empty(6)
    dA = np.empty(6)
    dx = np.empty(6)
    nb = np.empty(6)
    xt = np.empty(6)
    tc = np.empty(3)
    tw = np.empty(6)
    tf = np.empty(9)
    tr = np.empty(6)
    for j in range(6):
        x[j] = x0[j]
    st = forward_sample(P, bp, ch, oi, p3, x, rtol, atol, c, w, frame, shape, mesh_h, mesh_seg,
                        counters, y, work)
    if st != ST_OK:
        for j in range(6):
            r[j] = np.nan
        return st, 0
    nst = counters[0]
    _law(address, lawP, table, c, frame, lawout, t)
    for j in range(6):
        r[j] = w[j] - scale * t[j]
    mu = 1e-3
    for it in range(1, max_iter + 1):
        if _converged(r, tol_f, tol_m):
            return ST_OK, it - 1
        st = frozen_outputs(P, ch, p3, x, deltas, mesh_h, mesh_seg, nst, Wk, Ck, Fk)
        if st != ST_OK:
            return st, it
        _law(address, lawP, table, Ck[0], Fk[0], lawout, t0)
        for k in range(6):
            _law(address, lawP, table, Ck[k + 1], Fk[k + 1], lawout, t)
            for i in range(6):
                J[i, k] = ((Wk[k + 1, i] - Wk[0, i]) / deltas[k]
                           - scale * (t[i] - t0[i]) / deltas[k])
        f0 = 0.0
        for i in range(6):
            rs[i] = D[i] * r[i]
            f0 += rs[i] * rs[i]
            for k in range(6):
                Js[i, k] = D[i] * J[i, k]
        # the step: up to 10 backtracking trials along the Newton direction (phase 0), then
        # up to 12 Levenberg–Marquardt trials (phase 1); one loop, so that the forward
        # solve is compiled in once (code size, compile time)
        for i in range(6):
            nb[i] = -r[i]
        phase = 0
        alpha = 1.0
        if _lu_solve(J, nb, dx) and np.all(np.isfinite(dx)):
            # trust bound: a base reading never changes by more than MAX_STEP_FORCE (and
            # that times L in moment) in one step; beyond it the linear model means nothing
            big = max(max(abs(dx[0]), abs(dx[1]), abs(dx[2])) / MAX_STEP_FORCE,
                      max(abs(dx[3]), abs(dx[4]), abs(dx[5])) / (MAX_STEP_FORCE * L))
            alpha = 1.0 / big if big > 1.0 else 1.0
        else:
            phase = 1
        found = False
        tries = 0
        lm_ready = False
        while True:
            if phase == 0 and tries == 10:
                phase, tries = 1, 0
            if phase == 1 and not lm_ready:
                # Levenberg–Marquardt on the scaled residual (Marquardt's diagonal scaling)
                for i in range(6):
                    s = 0.0
                    for m in range(6):
                        s += Js[m, i] * rs[m]
                    g[i] = s
                    for k in range(6):
                        s = 0.0
                        for m in range(6):
                            s += Js[m, i] * Js[m, k]
                        A[i, k] = s
                for i in range(6):
                    dA[i] = A[i, i] if A[i, i] != 0.0 else 1.0
                    nb[i] = -g[i]
                lm_ready = True
            if phase == 1 and tries == 12:
                break
            have = True
            if phase == 0:
                for j in range(6):
                    xt[j] = x[j] + alpha * dx[j]
            else:
                M = A.copy()
                for i in range(6):
                    M[i, i] += mu * dA[i]
                have = _lu_solve(M, nb, dx)
                for j in range(6):
                    xt[j] = x[j] + dx[j]
            ok = False
            ft = 0.0
            done = False
            if have:
                ok, ft, done = _trial(P, bp, ch, oi, p3, xt, scale, address, lawP, table, rtol,
                                      atol, D, tol_f, tol_m, tc, tw, tf, tr, shape, mesh_h,
                                      mesh_seg, counters, y, work, lawout, t)
            if phase == 0:
                # Armijo on f = |D r|^2, whose Newton slope is -2 f
                if ok and (ft <= (1.0 - 2e-4 * alpha) * f0 or done):
                    found = True
                    break
                alpha *= 0.5
            else:
                if ok and (ft < f0 or done):
                    found = True
                    mu = max(mu / 10.0, 1e-12)
                    break
                mu *= 10.0
            tries += 1
        if not found:
            return ST_NOT_CONVERGED, it
        for j in range(6):
            x[j] = xt[j]
            w[j] = tw[j]
            r[j] = tr[j]
        for j in range(3):
            c[j] = tc[j]
        for j in range(9):
            frame[j] = tf[j]
        nst = counters[0]
    return (ST_OK if _converged(r, tol_f, tol_m) else ST_NOT_CONVERGED), max_iter
