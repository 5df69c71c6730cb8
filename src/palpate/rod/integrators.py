"""Integrators along the backbone: the Dormand–Prince 5(4) pair, adaptive and fixed-mesh,
and the one classical RK4 step that crosses a short cap.

Pure compiled functions. The adaptive integrator is the embedded pair of
Dormand & Prince (1980), "A family of embedded Runge-Kutta formulae", J. Comput.
Appl. Math. 6(1), Table 2 (the tableau also used by MATLAB ode45 and scipy RK45),
with the standard error-per-step controller (Hairer, Nørsett & Wanner, *Solving
ODEs I*, §II.4). The right-hand side is discontinuous at the cap ends (docs/model.md §5),
so the module is integrated piece by piece between breakpoints.

The caps (docs/model.md §5, 3 mm on the STIFF-FLOP module) are crossed in one classical
Runge–Kutta step (Kutta 1901; Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.1, Table 1.2)
when the a-priori step measure ``omega h`` (:func:`cap_measure`) is below
:data:`CAP_OMEGA_H` scaled as the 5th-order step law; otherwise adaptively like the rest
(docs/numerics.md, "The caps").

The fixed-mesh integrator replays a recorded sequence of steps without error
control: the map it defines is smooth in the initial state, which is what the
shooting Jacobian needs.
"""

from __future__ import annotations

import numpy as np

from ._jit import inner_kernel, kernel
from .model import rhs
from .params import E_, HAS_CH, R_M1, R_M2
from .state import ST_MAX_STEPS, ST_NON_FINITE, ST_OK, ST_STEP_UNDERFLOW

__all__ = ["DP_A", "DP_B", "DP_E", "DP_C", "integrate_adaptive", "integrate_mesh", "rk4_step", "cap_measure",
           "mesh_step", "CAP_OMEGA_H"]

# Dormand & Prince (1980), Table 2 (RK5(4)7M)
DP_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
DP_A = np.array(
    [
        [0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
        [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
    ]
)
#: 5th-order weights (the solution is advanced with these: local extrapolation)
DP_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
#: 4th-order weights
DP_BHAT = np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])
#: error weights b - bhat
DP_E = DP_B - DP_BHAT

NY = 18
# the tableau entries as scalars, for the written-out stages of dp_step
(A21,) = DP_A[1, :1]
A31, A32 = DP_A[2, :2]
A41, A42, A43 = DP_A[3, :3]
A51, A52, A53, A54 = DP_A[4, :4]
A61, A62, A63, A64, A65 = DP_A[5, :5]
B1, _B2, B3, B4, B5, B6, _B7 = DP_B
E1, _E2, E3, E4, E5, E6, E7 = DP_E
SAFETY = 0.9
FAC_MIN = 0.2
FAC_MAX = 10.0
MAX_STEPS = 100_000
#: largest bending angle [rad] of the first step into a piece, at rtol 1e-6
TURN_PER_STEP = 0.15
#: largest a-priori step measure omega h (:func:`cap_measure`) of a one-step RK4 cap at
#: rtol 1e-6, scaled as (rtol / 1e-6)^(1/5); measured RK4 cap error on the robot's working
#: range: docs/numerics.md, "The caps"; tests/rod/test_rod_cap_step.py
CAP_OMEGA_H = 0.12


@inner_kernel
def rk4_step(P, chambered, pk, y, h, K, have_k0, lam_io, ytmp, ynew):
    """One classical RK4 step of size h from y into ynew (K[0..3] the stages; K[0] = f(y)
    already when ``have_k0``). Returns a status. Four evaluations of the right-hand side."""
    if not have_k0:
        st = rhs(P, chambered, pk, y, lam_io, K[0])
        if st != ST_OK:
            return st
    k0 = K[0]
    k1 = K[1]
    k2 = K[2]
    k3 = K[3]
    hh = 0.5 * h
    for i in range(NY):
        ytmp[i] = y[i] + hh * k0[i]
    st = rhs(P, chambered, pk, ytmp, lam_io, k1)
    if st != ST_OK:
        return st
    for i in range(NY):
        ytmp[i] = y[i] + hh * k1[i]
    st = rhs(P, chambered, pk, ytmp, lam_io, k2)
    if st != ST_OK:
        return st
    for i in range(NY):
        ytmp[i] = y[i] + h * k2[i]
    st = rhs(P, chambered, pk, ytmp, lam_io, k3)
    if st != ST_OK:
        return st
    h6 = h / 6.0
    for i in range(NY):
        ynew[i] = y[i] + h6 * (k0[i] + 2.0 * (k1[i] + k2[i]) + k3[i])
    for i in range(NY):
        if not np.isfinite(ynew[i]):
            return ST_NON_FINITE
    return ST_OK


@inner_kernel
def cap_measure(P, y, f0, h):
    """The a-priori size ``omega h`` of a step h from y, f0 = f(y):
    omega = sqrt(|u|^2 + |n| / (E I0)), the bending rate and the rate set by the load
    against the unstretched cap's bending stiffness (RK4's local error grows as (omega h)^5)."""
    u2 = 0.0
    for k in range(3, 12):
        u2 += f0[k] * f0[k]
    r1 = P[R_M1]
    r2 = P[R_M2]
    ei = P[E_] * 0.25 * np.pi * (r2 * r2 * r2 * r2 - r1 * r1 * r1 * r1)
    nn = np.sqrt(y[12] * y[12] + y[13] * y[13] + y[14] * y[14])
    return h * np.sqrt(0.5 * u2 + nn / ei)


@inner_kernel
def mesh_step(P, chambered, pk, y, h, code, K, have_k0, lam_io, ytmp, ynew):
    """Replay one recorded step: ``code`` is its piece (a Dormand–Prince step), or -1 - piece
    for a one-step RK4 cap. Returns a status; K[0] = f(ynew) afterwards only for DP steps."""
    if code < 0:
        return rk4_step(P, chambered[-1 - code], pk, y, h, K, have_k0, lam_io, ytmp, ynew)
    return dp_step(P, chambered[code], pk, y, h, K, have_k0, lam_io, ytmp, ynew)


@inner_kernel
def dp_step(P, chambered, pk, y, h, K, have_k0, lam_io, ytmp, ynew):
    """One Dormand–Prince step of size h from y. Fills K[0..6] and ynew.

    ``have_k0`` says K[0] already holds f(y) (first same as last). Returns a status;
    on success K[6] = f(ynew). The stages are written out so that each is one
    contiguous loop over the 18 components.
    """
    if not have_k0:
        st = rhs(P, chambered, pk, y, lam_io, K[0])
        if st != ST_OK:
            return st
    k0 = K[0]
    k1 = K[1]
    k2 = K[2]
    k3 = K[3]
    k4 = K[4]
    k5 = K[5]
    for i in range(NY):
        ytmp[i] = y[i] + h * (A21 * k0[i])
    st = rhs(P, chambered, pk, ytmp, lam_io, k1)
    if st != ST_OK:
        return st
    for i in range(NY):
        ytmp[i] = y[i] + h * (A31 * k0[i] + A32 * k1[i])
    st = rhs(P, chambered, pk, ytmp, lam_io, k2)
    if st != ST_OK:
        return st
    for i in range(NY):
        ytmp[i] = y[i] + h * (A41 * k0[i] + A42 * k1[i] + A43 * k2[i])
    st = rhs(P, chambered, pk, ytmp, lam_io, k3)
    if st != ST_OK:
        return st
    for i in range(NY):
        ytmp[i] = y[i] + h * (A51 * k0[i] + A52 * k1[i] + A53 * k2[i] + A54 * k3[i])
    st = rhs(P, chambered, pk, ytmp, lam_io, k4)
    if st != ST_OK:
        return st
    for i in range(NY):
        ytmp[i] = y[i] + h * (A61 * k0[i] + A62 * k1[i] + A63 * k2[i] + A64 * k3[i] + A65 * k4[i])
    st = rhs(P, chambered, pk, ytmp, lam_io, k5)
    if st != ST_OK:
        return st
    for i in range(NY):
        ynew[i] = y[i] + h * (B1 * k0[i] + B3 * k2[i] + B4 * k3[i] + B5 * k4[i] + B6 * k5[i])
    return rhs(P, chambered, pk, ynew, lam_io, K[6])



@inner_kernel
def _error_norm(y, ynew, K, h, rtol, atol):
    k0 = K[0]
    k2 = K[2]
    k3 = K[3]
    k4 = K[4]
    k5 = K[5]
    k6 = K[6]
    acc = 0.0
    for i in range(NY):
        e = h * (E1 * k0[i] + E3 * k2[i] + E4 * k3[i] + E5 * k4[i] + E6 * k5[i] + E7 * k6[i])
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        acc += (e / sc) * (e / sc)
    return np.sqrt(acc / NY)


@inner_kernel
def _count(counters, nacc, nrej, nfev):
    counters[0] = nacc
    counters[1] = nrej
    counters[2] = nfev


@inner_kernel
def integrate_adaptive(P, bp, chambered, out_index, pk, y, rtol, atol, h0, shape_out,
                       mesh_h, mesh_seg, counters, lam_io, K, ytmp, ynew):
    """Integrate y in place over the pieces ``bp`` with error control.

    Parameters
    ----------
    P : (NPARAM,) parameters
    bp : (K+1,) piece ends [m]; chambered : (K,) piece type; out_index : (K+1,)
        shape-output slot of each piece end, or -1
    pk : (3,) pressure terms; y : (18,) state at s = 0, overwritten with y(l_m)
    rtol, atol : tolerances of the mixed error norm (RMS over the 18 components)
    h0 : first trial step [m]
    shape_out : (M, 3) backbone points written at the pieces' ends that are output points
    mesh_h, mesh_seg : (MAX,) recorded accepted steps (size, piece; -1 - piece for a one-step
        RK4 cap) when len > 0
    counters : (3,) int64 out: accepted steps, rejected steps, rhs evaluations
    lam_io, K, ytmp, ynew : work arrays (1,), (7, 18), (18,), (18,)

    Returns
    -------
    status (int) and the last proposed step size.
    """
    record = mesh_h.shape[0] > 0
    nacc = 0
    nrej = 0
    nfev = 0
    h = h0
    turn = TURN_PER_STEP * (rtol / 1e-6) ** 0.2
    cap_wh = CAP_OMEGA_H * (rtol / 1e-6) ** 0.2
    for i in range(NY):
        if not np.isfinite(y[i]):
            return ST_NON_FINITE, h
    if out_index[0] >= 0:
        for d in range(3):
            shape_out[out_index[0], d] = y[d]
    for seg in range(bp.shape[0] - 1):
        s = bp[seg]
        s_end = bp[seg + 1]
        ch = chambered[seg]
        have_k0 = False
        span = s_end - s
        hmin = 1e-12 * span
        fresh = True
        if ch == 0 and P[HAS_CH] > 0.5:
            # a cap (docs/model.md §5): one RK4 step where its a-priori size allows
            st = rhs(P, ch, pk, y, lam_io, K[0])
            nfev += 1
            if st != ST_OK:
                _count(counters, nacc, nrej, nfev)
                return st, h
            have_k0 = True
            if cap_measure(P, y, K[0], span) <= cap_wh:
                st = rk4_step(P, ch, pk, y, span, K, True, lam_io, ytmp, ynew)
                nfev += 3
                if st == ST_OK:
                    if record:
                        if nacc >= mesh_h.shape[0]:
                            _count(counters, nacc, nrej, nfev)
                            return ST_MAX_STEPS, h
                        mesh_h[nacc] = span
                        mesh_seg[nacc] = -1 - seg
                    nacc += 1
                    for i in range(NY):
                        y[i] = ynew[i]
                    s = s_end
                else:
                    # a stage left the admissible stretch: the adaptive steps below (K[0] = f(y))
                    nrej += 1
        while s < s_end:
            if not have_k0:
                # no stretch root at an accepted point: the section has truly failed
                st = rhs(P, ch, pk, y, lam_io, K[0])
                nfev += 1
                if st != ST_OK:
                    _count(counters, nacc, nrej, nfev)
                    return st, h
                have_k0 = True
            if fresh:
                # entering a piece: the last piece's step knows nothing of this one's
                # curvature |u| = |R'|_F / sqrt 2; bend at most TURN_PER_STEP per step
                u2 = 0.0
                for k in range(3, 12):
                    u2 += K[0, k] * K[0, k]
                u = np.sqrt(0.5 * u2)
                if u * h > turn:
                    h = turn / u
                fresh = False
            h_prop = h
            last = s + h >= s_end - 1e-12 * span
            if last:
                h = s_end - s
            st = dp_step(P, ch, pk, y, h, K, True, lam_io, ytmp, ynew)
            nfev += 6
            if st != ST_OK:
                # a trial stage can leave the admissible stretch: retry smaller
                nrej += 1
                h *= 0.25
                if h < hmin:
                    _count(counters, nacc, nrej, nfev)
                    return st, h
                continue
            err = _error_norm(y, ynew, K, h, rtol, atol)
            if not np.isfinite(err):
                have_k0 = False
                nrej += 1
                h *= 0.25
                if h < hmin:
                    _count(counters, nacc, nrej, nfev)
                    return ST_NON_FINITE, h
                continue
            if err <= 1.0:
                if record:
                    if nacc >= mesh_h.shape[0]:
                        _count(counters, nacc, nrej, nfev)
                        return ST_MAX_STEPS, h
                    mesh_h[nacc] = h
                    mesh_seg[nacc] = seg
                nacc += 1
                s = s_end if last else s + h
                for i in range(NY):
                    y[i] = ynew[i]
                    K[0, i] = K[6, i]
                have_k0 = True
                fac = FAC_MAX if err == 0.0 else min(FAC_MAX, max(FAC_MIN, SAFETY * err ** -0.2))
                # a step clipped to the piece end says little about the next one
                h = h * fac if not last else min(h_prop, h * fac) if fac < 1.0 else max(h_prop, h * fac)
                if nacc > MAX_STEPS:
                    _count(counters, nacc, nrej, nfev)
                    return ST_MAX_STEPS, h
            else:
                nrej += 1
                h = h * max(FAC_MIN, SAFETY * err ** -0.2)
                # K[0] still holds f(y)
                have_k0 = True
                if h < hmin:
                    _count(counters, nacc, nrej, nfev)
                    return ST_STEP_UNDERFLOW, h
        if out_index[seg + 1] >= 0:
            for d in range(3):
                shape_out[out_index[seg + 1], d] = y[d]
    _count(counters, nacc, nrej, nfev)
    return ST_OK, h


@kernel
def integrate_mesh(P, chambered, pk, y, mesh_h, mesh_seg, nsteps, lam_io, K, ytmp, ynew):
    """Replay ``nsteps`` recorded steps (no error control); y is overwritten. Returns a status."""
    for k in range(nsteps):
        st = mesh_step(P, chambered, pk, y, mesh_h[k], mesh_seg[k], K, False, lam_io, ytmp, ynew)
        if st != ST_OK:
            return st
        for i in range(NY):
            y[i] = ynew[i]
    for i in range(NY):
        if not np.isfinite(y[i]):
            return ST_NON_FINITE
    return ST_OK


@kernel
def integrate_fixed(P, bp, chambered, pk, y, steps_per_piece, lam_io, K, ytmp, ynew):
    """Integrate with ``steps_per_piece`` equal steps on every piece (for order tests)."""
    for seg in range(bp.shape[0] - 1):
        h = (bp[seg + 1] - bp[seg]) / steps_per_piece
        for _ in range(steps_per_piece):
            st = dp_step(P, chambered[seg], pk, y, h, K, False, lam_io, ytmp, ynew)
            if st != ST_OK:
                return st
            for i in range(NY):
                y[i] = ynew[i]
    return ST_OK
