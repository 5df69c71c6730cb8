"""The static Cosserat model of the appendage: section, right-hand side, rigid parts.

Pure compiled functions over arrays (numba, ``cache=True``). The state layout is the
one of :mod:`palpate.rod.state`; ``P`` is the vector of :mod:`palpate.rod.params`.
Symbols follow docs/model.md (paper Eq. 1–4) inside the kernels.

The stretch law and its root are in :mod:`palpate.rod.stretch`.

Per-sample pressure terms ``pk`` (3,) are precomputed once (:func:`pressure_terms`):
``pk = [S, TX, TY]`` with ``S = sum_i p_i`` and ``tau_p = a_p r_o* [TX, TY, 0]``.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import inner_kernel, kernel
from .params import (
    COS_PSI,
    E_,
    G_,
    GX,
    GY,
    GZ,
    HAS_CH,
    L_B,
    L_COM,
    L_T,
    M_B,
    M_T,
    Q1,
    Q2,
    R_M1,
    R_M2,
    R_O,
    SIN_PSI,
    STIFF,
    W_CAP,
    W_CH,
)
from .state import ST_NO_STRETCH_ROOT, ST_OK
from .stretch import LAM_LAST, LAM_WORK, _areas, _newton_in_bracket, solve_stretch, stretch_law

PI = math.pi


@kernel
def pressure_terms(P, p3, pk):
    """Chamber sums ``pk = [S, TX, TY]`` from pair pressures ``p3`` (3,) [Pa] (docs/model.md §3)."""
    S = 0.0
    tx = 0.0
    ty = 0.0
    if P[HAS_CH] > 0.5:
        for i in range(6):
            p = p3[i // 2]
            S += p
            tx += p * P[SIN_PSI + i]
            ty -= p * P[COS_PSI + i]
    pk[0] = S
    pk[1] = tx
    pk[2] = ty


@inner_kernel
def rhs(P, chambered, pk, y, lam_io, dy):
    """Right-hand side dy/ds of docs/model.md §2 (paper Eq. 1–3) at one point.

    Parameters
    ----------
    P : (NPARAM,) parameters; chambered : 1 inside the chambered section, 0 in a cap;
    pk : (3,) pressure terms; y : (18,) state; lam_io : (1,) or (LAM_WORK,) stretch
    work: [0] is the warm start in and the value used out; [1:] as set by
    :func:`prepare_stretch` (optional); dy : (18,) output.

    Returns ST_OK, or ST_NO_STRETCH_ROOT when the section has failed.
    """
    n0 = y[12]
    n1 = y[13]
    n2 = y[14]
    m0 = y[15]
    m1 = y[16]
    m2 = y[17]
    # local loads R^T n, R^T m
    nl0 = y[3] * n0 + y[6] * n1 + y[9] * n2
    nl1 = y[4] * n0 + y[7] * n1 + y[10] * n2
    nl2 = y[5] * n0 + y[8] * n1 + y[11] * n2
    ml0 = y[3] * m0 + y[6] * m1 + y[9] * m2
    ml1 = y[4] * m0 + y[7] * m1 + y[10] * m2
    ml2 = y[5] * m0 + y[8] * m1 + y[11] * m2
    S = pk[0] if chambered else 0.0
    base = 1 if chambered else 4
    if lam_io.shape[0] >= LAM_WORK and lam_io[base] > 0.0 and abs(nl2) <= lam_io[base]:
        guess = lam_io[0]
        if lam_io[LAM_LAST] == chambered:
            # first-order predictor along the root: dlam/dN3 = 1 / (dF/dlam)
            guess += (nl2 - lam_io[LAM_LAST + 1]) / lam_io[LAM_LAST + 2]
        lam, dF = _newton_in_bracket(stretch_law(P, chambered), nl2, S, guess, lam_io[base + 1], lam_io[base + 2])
        lam_io[LAM_LAST] = chambered
        lam_io[LAM_LAST + 1] = nl2
        lam_io[LAM_LAST + 2] = dF
    else:
        lam = solve_stretch(P, chambered, nl2, S, lam_io[0])
        if lam_io.shape[0] >= LAM_WORK:
            lam_io[LAM_LAST] = -1.0
    if lam < 0.0:
        return ST_NO_STRETCH_ROOT
    lam_io[0] = lam
    q, _, ap, _, am, _ = _areas(P, lam, chambered)
    fs = 1.0 + P[STIFF] * (lam - 1.0) * (lam - 1.0) if P[STIFF] != 0.0 else 1.0
    Es, Gs = P[E_] * q * fs, P[G_] * q * fs
    r1 = P[R_M1]
    r2 = P[R_M2]
    I0 = 0.25 * PI * (r2 * r2 * r2 * r2 - r1 * r1 * r1 * r1) * q * q
    J1 = I0
    J2 = I0
    tx = 0.0
    ty = 0.0
    if chambered:
        ro2 = P[R_O] * P[R_O] * q
        rp2 = ap / PI
        hole = 1.5 * PI * rp2 * rp2  # 6 * pi/4 * r_p*^4
        J1 = I0 - hole - ap * ro2 * P[Q2]
        J2 = I0 - hole - ap * ro2 * P[Q1]
        aro = ap * math.sqrt(ro2)
        tx = aro * pk[1]
        ty = aro * pk[2]
    J3 = J1 + J2
    # paper Eq. 3: v = K_v^-1 (R^T n + f_p), u = K_u^-1 (R^T m + tau_p)
    v0 = nl0 / (Gs * am)
    v1 = nl1 / (Gs * am)
    v2 = (nl2 + ap * S) / (Es * am) + 1.0  # v3 + 1, the e3 term of Eq. 1
    u0 = (ml0 + tx) / (Es * J1)
    u1 = (ml1 + ty) / (Es * J2)
    u2 = ml2 / (Gs * J3)
    # paper Eq. 1: rho' = R (v + e3), R' = R [u]x
    for i in range(3):
        a = y[3 + 3 * i]
        b = y[4 + 3 * i]
        c = y[5 + 3 * i]
        dy[i] = a * v0 + b * v1 + c * v2
        dy[3 + 3 * i] = b * u2 - c * u1
        dy[4 + 3 * i] = c * u0 - a * u2
        dy[5 + 3 * i] = a * u1 - b * u0
    # paper Eq. 2 (docs/model.md §6): n' = -f_sigma, m' = -rho' x n
    w = P[W_CH] if chambered else P[W_CAP]
    dy[12] = -w * P[GX]
    dy[13] = -w * P[GY]
    dy[14] = -w * P[GZ]
    dy[15] = -(dy[1] * n2 - dy[2] * n1)
    dy[16] = -(dy[2] * n0 - dy[0] * n2)
    dy[17] = -(dy[0] * n1 - dy[1] * n0)
    return ST_OK


@kernel
def base_state(P, wb, y):
    """Initial state at s = 0 from the base reading ``wb`` = [F_b, M_b] (6,) (docs/model.md §7)."""
    lb = P[L_B]
    mb = P[M_B]
    wx = mb * P[GX]
    wy = mb * P[GY]
    wz = mb * P[GZ]
    nx = wb[0] - wx
    ny = wb[1] - wy
    nz = wb[2] - wz
    # m(0) = M_b - rho_b x n(0) - (rho_b/2) x w_b with rho_b = [0, 0, l_b]
    y[0] = 0.0
    y[1] = 0.0
    y[2] = lb
    for k in range(9):
        y[3 + k] = 0.0
    y[3] = 1.0
    y[7] = 1.0
    y[11] = 1.0
    y[12] = nx
    y[13] = ny
    y[14] = nz
    y[15] = wb[3] + lb * ny + 0.5 * lb * wy
    y[16] = wb[4] - lb * nx - 0.5 * lb * wx
    y[17] = wb[5]


@kernel
def orthonormalize_frame(y):
    """Project R = y[3:12] back onto SO(3), in place: one Newton–Schulz step
    R <- R (3I - R^T R) / 2, which squares the orthogonality defect (1e-7 -> 1e-14).

    RK steps keep R orthonormal only to the integration tolerance; the tip frame is
    reported as a rotation so that sensor transforms invert exactly.
    """
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = y[3 + 3 * i + j]
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                # (R (3I - R^T R) / 2)_ij = 1.5 R_ij - 0.5 sum_k R_ik (R^T R)_kj
                rtr = R[0, k] * R[0, j] + R[1, k] * R[1, j] + R[2, k] * R[2, j]
                acc += R[i, k] * rtr
            y[3 + 3 * i + j] = 1.5 * R[i, j] - 0.5 * acc


@kernel
def tip_outputs(P, y, contact, wrench):
    """Contact point c (3,) and tip load [F_t, M_t] (6,) from the state at s = l_m (docs/model.md §7)."""
    lt = P[L_T]
    lc = P[L_COM]
    mt = P[M_T]
    wt0 = mt * P[GX]
    wt1 = mt * P[GY]
    wt2 = mt * P[GZ]
    # d3 = third column of R
    d0 = y[5]
    d1 = y[8]
    d2 = y[11]
    c0 = y[0] + lt * d0
    c1 = y[1] + lt * d1
    c2 = y[2] + lt * d2
    g0 = y[0] + lc * d0
    g1 = y[1] + lc * d1
    g2 = y[2] + lc * d2
    n0 = y[12]
    n1 = y[13]
    n2 = y[14]
    F0 = n0 - wt0
    F1 = n1 - wt1
    F2 = n2 - wt2
    # M_t = m + rho x n - c x F_t - c_m x w_t
    M0 = y[15] + (y[1] * n2 - y[2] * n1) - (c1 * F2 - c2 * F1) - (g1 * wt2 - g2 * wt1)
    M1 = y[16] + (y[2] * n0 - y[0] * n2) - (c2 * F0 - c0 * F2) - (g2 * wt0 - g0 * wt2)
    M2 = y[17] + (y[0] * n1 - y[1] * n0) - (c0 * F1 - c1 * F0) - (g0 * wt1 - g1 * wt0)
    contact[0] = c0
    contact[1] = c1
    contact[2] = c2
    wrench[0] = F0
    wrench[1] = F1
    wrench[2] = F2
    wrench[3] = M0
    wrench[4] = M1
    wrench[5] = M2
