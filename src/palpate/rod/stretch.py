"""The axial stretch lambda of the appendage's section: its law, the root nearest 1, the certificate.

docs/model.md §3–§4 and docs/numerics.md "The stretch". Pure compiled functions (numba,
``cache=True``) over the parameter vector ``P`` of :mod:`palpate.rod.params`; the right-hand
side (:func:`palpate.rod.model.rhs`) calls them at every evaluation.
"""

from __future__ import annotations

import math

from ._jit import inner_kernel, kernel
from .params import (
    COS2G,
    E_,
    GX,
    GY,
    GZ,
    HAS_BRAID,
    HAS_CH,
    HYPER,
    L_M,
    LAM_HI,
    LAM_LO,
    R_M1,
    R_M2,
    R_P,
    SIN2G,
    STIFF,
    W_CAP,
    W_CH,
)

PI = math.pi

#: walk-out step of the stretch root search (docs/model.md §4)
LAMBDA_SCAN_STEP = 0.02
#: |residual| tolerance of the stretch equation, relative (docs/model.md §4)
LAMBDA_RTOL = 1e-12
#: a Newton step of the bracketed stretch solve below this (relative) ends it: its error
#: |F''/(2F')| step^2 is then below KAPPA_MAX * 1e-14 (docs/numerics.md)
LAMBDA_NEWTON_DONE = 1e-7
#: the bound on |F''/(2F')| [1/1] on a certified bracket that LAMBDA_NEWTON_DONE assumes
#: (tests/rod/test_rod_stretch_newton.py checks it on the shipped robot configs)
KAPPA_MAX = 10.0


@kernel
def stretch_law(P, chambered):
    """The stretch law of one piece type as a tuple of scalars (docs/model.md §3–§4):
    (hyper, chamber rule, a0, cos²g, sin²g, A, E, beta), chamber rule 0 = no chambers,
    1 = braided, 2 = plain. The inner loops take this instead of ``P``: no arrays, so
    no reference counting, and the compiler can inline them."""
    kind = 0.0
    if chambered:
        kind = 1.0 if P[HAS_BRAID] > 0.5 else 2.0
    return (P[HYPER], kind, PI * P[R_P] * P[R_P], P[COS2G], P[SIN2G],
            PI * (P[R_M2] * P[R_M2] - P[R_M1] * P[R_M1]), P[E_], P[STIFF])


@kernel
def _law_areas(law, lam):
    if law[0] > 0.5:
        q = 1.0 / lam
        dq = -q * q
    else:
        q = 1.0
        dq = 0.0
    ap = 0.0
    dap = 0.0
    if law[1] > 0.5:
        a0 = law[2]
        if law[1] < 1.5:
            # r_p* = r_p sqrt(1 - lam^2 cos^2 g) / sin g
            ap = a0 * (1.0 - lam * lam * law[3]) / law[4]
            dap = -2.0 * a0 * law[3] * lam / law[4]
        else:
            ap = a0 * q
            dap = a0 * dq
    am = law[5] * q - 6.0 * ap  # law[5] = A
    dam = law[5] * dq - 6.0 * dap
    return q, dq, ap, dap, am, dam


@kernel
def _areas(P, lam, chambered):
    """(q, dq, a_p, da_p, a_m, da_m) at stretch lam (docs/model.md §3–§4)."""
    return _law_areas(stretch_law(P, chambered), lam)


@kernel
def _law_residual(law, lam, N3, S):
    q, dq, ap, dap, am, dam = _law_areas(law, lam)
    E = law[6]
    beta = law[7]
    if beta != 0.0:  # optional strain-stiffening: E* times f = 1 + beta (lam - 1)^2
        f = 1.0 + beta * (lam - 1.0) * (lam - 1.0)
        q, dq = q * f, dq * f + q * 2.0 * beta * (lam - 1.0)
    lhs = (lam - 1.0) * E * q * am
    F = lhs - N3 - ap * S
    dF = E * q * am + (lam - 1.0) * E * (dq * am + q * dam) - dap * S
    scale = abs(lhs) + abs(N3) + abs(ap * S)
    return F, dF, am, scale


@kernel
def stretch_residual(P, lam, chambered, N3, S):
    """Residual of (lam - 1) E* a_m = (R^T n)_3 + a_p S and its derivative (docs/model.md §4).

    Returns (F, dF/dlam, a_m, scale) with ``scale`` the size of the terms, for a
    relative tolerance.
    """
    return _law_residual(stretch_law(P, chambered), lam, N3, S)


@kernel
def _refine(P, chambered, N3, S, a, Fa, b, Fb, x0):
    """Safeguarded Newton on a sign-change bracket [a, b]; returns the root."""
    if a > b:
        a, b = b, a
        Fa, Fb = Fb, Fa
    x = x0
    if not (a < x < b):
        x = a - Fa * (b - a) / (Fb - Fa)
        if not (a < x < b):
            x = 0.5 * (a + b)
    law = stretch_law(P, chambered)
    for _ in range(100):
        F, dF, am, scale = _law_residual(law, x, N3, S)
        if abs(F) <= LAMBDA_RTOL * scale or F == 0.0:
            return x
        if (F < 0.0) == (Fa < 0.0):
            a, Fa = x, F
        else:
            b, Fb = x, F
        xn = x - F / dF if dF != 0.0 else 0.5 * (a + b)
        if not (a < xn < b):
            xn = 0.5 * (a + b)
        if b - a <= 4e-16 * abs(x):
            return xn
        x = xn
    return x


@kernel
def _stretch_poly(P, chambered, N3, S):
    """Coefficients c0..c4 of G(lam) = lam^k F(lam), a polynomial with the roots of F for lam > 0.

    a_p(lam) = al0 + al1/lam + al2 lam^2 covers the three chamber rules of docs/model.md §4.
    """
    al0 = 0.0
    al1 = 0.0
    al2 = 0.0
    hyper = P[HYPER] > 0.5
    if chambered:
        a0 = PI * P[R_P] * P[R_P]
        if P[HAS_BRAID] > 0.5:
            al0 = a0 / P[SIN2G]
            al2 = -a0 * P[COS2G] / P[SIN2G]
        elif hyper:
            al1 = a0
        else:
            al0 = a0
    A = PI * (P[R_M2] * P[R_M2] - P[R_M1] * P[R_M1])
    E = P[E_]
    if hyper:
        # lam^2 F = E (lam-1)(A - 6 lam a_p) - lam^2 (N3 + a_p S)
        b0 = A - 6.0 * al1
        b1 = -6.0 * al0
        b3 = -6.0 * al2
        return (-E * b0, E * (b0 - b1) - S * al1, E * b1 - N3 - S * al0, -E * b3,
                E * b3 - S * al2)
    else:
        # F = E (lam-1)(A - 6 a_p) - N3 - a_p S, a_p = al0 + al2 lam^2
        b0 = A - 6.0 * al0
        b2 = -6.0 * al2
        return (-E * b0 - N3 - S * al0, E * b0, -E * b2 - S * al2, E * b2, 0.0)


@kernel
def _monotone_sign(c1, c2, c3, c4, a, b):
    """+1 / -1 if G' (G with coefficients c0..c4) is strictly positive / negative on
    [a, b], else 0.

    Bernstein control points of the cubic G' on [a, b] from its end values and
    slopes; one sign for all four excludes a root (convex-hull property).
    """
    d1a = c1 + a * (2.0 * c2 + a * (3.0 * c3 + a * 4.0 * c4))
    d2a = 2.0 * c2 + a * (6.0 * c3 + a * 12.0 * c4)
    d1b = c1 + b * (2.0 * c2 + b * (3.0 * c3 + b * 4.0 * c4))
    d2b = 2.0 * c2 + b * (6.0 * c3 + b * 12.0 * c4)
    w3 = (b - a) / 3.0
    p1 = d1a + w3 * d2a
    p2 = d1b - w3 * d2b
    if d1a > 0.0 and p1 > 0.0 and p2 > 0.0 and d1b > 0.0:
        return 1
    if d1a < 0.0 and p1 < 0.0 and p2 < 0.0 and d1b < 0.0:
        return -1
    return 0


@kernel
def _area_positive_on(P, chambered, a, b):
    _, _, _, _, am_a, _ = _areas(P, a, chambered)
    _, _, _, _, am_b, _ = _areas(P, b, chambered)
    if am_a <= 0.0 or am_b <= 0.0:
        return False
    if chambered and P[HYPER] > 0.5 and P[HAS_BRAID] > 0.5 and P[COS2G] > 0.0:
        # a_m = A/lam + 6|al2| lam^2 - 6 al0 is convex: check its minimum too
        A = PI * (P[R_M2] * P[R_M2] - P[R_M1] * P[R_M1])
        al2 = PI * P[R_P] * P[R_P] * P[COS2G] / P[SIN2G]
        lmin = (A / (12.0 * al2)) ** (1.0 / 3.0)
        if a < lmin < b:
            _, _, _, _, am_m, _ = _areas(P, lmin, chambered)
            return am_m > 0.0
    return True


@kernel
def _newton_root(P, chambered, N3, S, lam_guess):
    """Plain Newton on the stretch equation from ``lam_guess`` inside (LAM_LO, LAM_HI):
    (root, a_m there), or (-1, .) when it leaves the range or does not converge in 12
    steps. Which root it finds is not certified here."""
    lo = P[LAM_LO]
    hi = P[LAM_HI]
    x = min(max(lam_guess, lo + 1e-9), hi - 1e-9)
    law = stretch_law(P, chambered)
    am = 0.0
    for _ in range(12):
        F, dF, am, scale = _law_residual(law, x, N3, S)
        if abs(F) <= LAMBDA_RTOL * scale:
            break
        if dF == 0.0:
            x = -1.0
            break
        x = x - F / dF
        if not (lo < x < hi):
            x = -1.0
            break
    else:
        x = -1.0
    return x, am


@kernel
def solve_stretch(P, chambered, N3, S, lam_guess):
    """Axial stretch lam: the root nearest 1 of the docs/model.md §4 equation.

    Fast path: Newton from ``lam_guess``; the root x is accepted when it is certified
    to be the only root within |lam - 1| <= |x - 1| (G = lam^k F strictly monotone
    there, a_m > 0 there). Otherwise the literal rule: walk out from lam = 1 in both
    directions with step LAMBDA_SCAN_STEP inside (LAM_LO, LAM_HI) while a_m > 0,
    take the first sign change met and refine it by safeguarded Newton.
    Returns -1.0 when there is no root (the section has failed).
    """
    lo = P[LAM_LO]
    hi = P[LAM_HI]
    x, am = _newton_root(P, chambered, N3, S, lam_guess)
    if x > 0.0 and am > 0.0 and P[STIFF] == 0.0:  # the certificate is for the default law only
        d = abs(x - 1.0) * (1.0 + 1e-9) + 1e-12
        a = max(lo, 1.0 - d)
        b = min(hi, 1.0 + d)
        if _area_positive_on(P, chambered, a, b):
            _, c1, c2, c3, c4 = _stretch_poly(P, chambered, N3, S)
            if _monotone_sign(c1, c2, c3, c4, a, b) != 0:
                return x
    return _scan_stretch(P, chambered, N3, S, lam_guess)


@kernel
def _scan_stretch(P, chambered, N3, S, lam_guess):
    law = stretch_law(P, chambered)
    F1, _, _, _ = _law_residual(law, 1.0, N3, S)
    if F1 == 0.0:
        return 1.0
    lo = P[LAM_LO]
    hi = P[LAM_HI]
    h = LAMBDA_SCAN_STEP
    # walk-out state for the right (r) and left (l) sides
    xr = 1.0
    Fr = F1
    xl = 1.0
    Fl = F1
    go_r = True
    go_l = True
    k = 1
    while go_r or go_l:
        root_r = -1.0
        root_l = -1.0
        if go_r:
            x = 1.0 + k * h
            if x >= hi:
                x = hi * (1.0 - 1e-12)
                go_r = False
            if x <= xr:
                go_r = False
            else:
                F, _, am, _ = _law_residual(law, x, N3, S)
                if am <= 0.0:
                    go_r = False
                elif (F < 0.0) != (Fr < 0.0) or F == 0.0:
                    root_r = _refine(P, chambered, N3, S, xr, Fr, x, F, lam_guess)
                else:
                    xr, Fr = x, F
        if go_l:
            x = 1.0 - k * h
            if x <= lo:
                x = lo * (1.0 + 1e-12)
                go_l = False
            if x >= xl:
                go_l = False
            else:
                F, _, am, _ = _law_residual(law, x, N3, S)
                if am <= 0.0:
                    go_l = False
                elif (F < 0.0) != (Fl < 0.0) or F == 0.0:
                    root_l = _refine(P, chambered, N3, S, x, F, xl, Fl, lam_guess)
                else:
                    xl, Fl = x, F
        if root_r > 0.0 and root_l > 0.0:
            return root_r if root_r - 1.0 <= 1.0 - root_l else root_l
        if root_r > 0.0:
            return root_r
        if root_l > 0.0:
            return root_l
        k += 1
    return -1.0


#: size of the stretch work array: [guess, (certified, lo, hi) chambered, (certified, lo, hi) cap,
#: (piece type, N3, dF/dlam) of the last bracketed solve, for the next warm start]
LAM_WORK = 10
#: slot of the piece type of the last bracketed solve (-1: none) in the stretch work array
LAM_LAST = 7


@inner_kernel
def _newton_in_bracket(law, N3, S, x, lo, hi):
    """Root of the stretch equation in [lo, hi], where it is known to be the unique one,
    and dF/dlam at the last point evaluated.

    Done when the residual is within LAMBDA_RTOL, or when a Newton step inside the bracket
    is below LAMBDA_NEWTON_DONE (relative): Newton's error after that step is
    |F''/(2F')| step^2 <= KAPPA_MAX * 1e-14, below what the residual test guarantees, so
    the check evaluation is skipped (docs/numerics.md)."""
    if not (lo < x < hi):
        x = 0.5 * (lo + hi)
    dF = 0.0
    for _ in range(100):
        F, dF, am, scale = _law_residual(law, x, N3, S)
        if abs(F) <= LAMBDA_RTOL * scale:
            return x, dF
        if F < 0.0:
            lo = x
        else:
            hi = x
        if dF != 0.0:
            step = F / dF
            xn = x - step
            if lo < xn < hi:
                if abs(step) <= LAMBDA_NEWTON_DONE * x:
                    return xn, dF
            else:
                xn = 0.5 * (lo + hi)
        else:
            xn = 0.5 * (lo + hi)
        if hi - lo <= 4e-16 * x:
            return xn, dF
        x = xn
    return x, dF


@kernel
def prepare_stretch(P, pk, n0, lam_work):
    """Certify, once per sample, where the stretch root lies for every load the module can see.

    Along the module |n(s)| <= |n(0)| + (weight of the module), so the local axial
    force N3 stays in [-nmax, nmax]. With lam_a, lam_b the roots at the two ends
    (found by Newton from 1), if G = lam^k F is strictly increasing on
    |lam - 1| <= max |lam_ab - 1| for both ends (G' is affine in N3, so for all N3
    between) and a_m > 0 there, then for every N3 in range the root nearest 1 is
    the unique root in [lam_a, lam_b]: :func:`rhs` then only needs a bracketed Newton.
    Uncertified piece types fall back to the full search. ``lam_work`` (LAM_WORK,).
    """
    lam_work[0] = 1.0
    lam_work[LAM_LAST] = -1.0
    nmax = math.sqrt(n0[0] * n0[0] + n0[1] * n0[1] + n0[2] * n0[2])
    g = math.sqrt(P[GX] * P[GX] + P[GY] * P[GY] + P[GZ] * P[GZ])
    from_w = max(P[W_CH], P[W_CAP]) * P[L_M] * g
    # margin for the not exactly unit d3 of trial stages
    nmax = 1.01 * (nmax + from_w) + 1e-9
    for t in range(2):
        chambered = 1 if t == 0 else 0
        base = 1 + 3 * t
        lam_work[base] = 0.0
        if (chambered and P[HAS_CH] < 0.5) or P[STIFF] != 0.0:
            continue
        S = pk[0] if chambered else 0.0
        # plain Newton for the two ends: the bracket's own certificate below makes each the
        # root nearest 1 (the full search of solve_stretch only where that fails)
        la, _ = _newton_root(P, chambered, -nmax, S, 1.0)
        lb, _ = _newton_root(P, chambered, nmax, S, 1.0)
        if not _certify_bracket(P, chambered, nmax, S, la, lb):
            la = solve_stretch(P, chambered, -nmax, S, 1.0)
            lb = solve_stretch(P, chambered, nmax, S, 1.0)
            if not _certify_bracket(P, chambered, nmax, S, la, lb):
                continue
        lam_work[base] = nmax
        lam_work[base + 1] = la
        lam_work[base + 2] = lb


@kernel
def _certify_bracket(P, chambered, nmax, S, la, lb):
    """True if G = lam^k F is strictly increasing for N3 = -nmax and nmax, and a_m > 0, on
    |lam - 1| <= max |lam_ab - 1|: then la, lb are the roots nearest 1 at the two ends and
    bracket the unique one of every N3 between (see :func:`prepare_stretch`)."""
    if la <= 0.0 or lb <= 0.0 or not la < lb:
        return False
    d = max(abs(la - 1.0), abs(lb - 1.0)) * (1.0 + 1e-9) + 1e-12
    a = max(P[LAM_LO], 1.0 - d)
    b = min(P[LAM_HI], 1.0 + d)
    if not _area_positive_on(P, chambered, a, b):
        return False
    _, c1, c2, c3, c4 = _stretch_poly(P, chambered, -nmax, S)
    if _monotone_sign(c1, c2, c3, c4, a, b) != 1:
        return False
    _, c1, c2, c3, c4 = _stretch_poly(P, chambered, nmax, S)
    return _monotone_sign(c1, c2, c3, c4, a, b) == 1
