"""The contact law's compiled kernels and the layout of their packed vectors.

:func:`contact_kernel` evaluates the law of :mod:`palpate.sim.contact` (docs/simulator.md
§2) once; :mod:`palpate.sim.contact` packs the parameters and wraps it, and
:mod:`palpate.sim.contact_c` gives it its C form for the shooting solver. The layout of
the parameter vector ``P`` and of the output vector lives here, beside the kernels that
read it (numba reads the indices as compile-time constants).
"""

from __future__ import annotations

import math

import numpy as np

from ..rod._jit import kernel
from .nodule import embedded_nut, hexagon_weight, layer_law

__all__ = ["contact_kernel", "contact_batch", "NPARAM", "NOUT", "OUT_DELTA", "OUT_FN",
           "OUT_ENERGY", "OUT_KN", "OUT_W", "OUT_S", "OUT_SPOT", "OUT_NUT"]

# ---- the one layout of the packed vectors (numba reads the indices as compile-time
# constants; they live in this file so that editing them recompiles the kernels) ----
#
# Parameter vector P (NPARAM,), float64, SI. Static slots are filled from the phantom by
# _pack_static; the per-sample slots (marked *) by ContactLaw.at or contact_batch.
_E = 0            # tissue Young's modulus [Pa]
_RS = 1           # sphere radius [m]
_TB = 2           # layer thickness away from the nut (block thickness) [m]
_TN = 3           # layer thickness above the nut (nut depth) [m]
_NX, _NY = 4, 5   # nut axis (x_t, y_t) [m]
_NRIN = 6         # nut inradius (half the distance across flats) [m]
_NROT = 7         # nut rotation [rad]
_NEDGE = 8        # blending length at the nut edges [m]
_NON = 9          # 1.0 = nodule present
_SZ = 10          # * surface plane z in the base frame (h + offsets) [m]
_PASSX = 11       # * pass_x [m]
_SY = 12          # * slider displacement s_y [m]
_MU = 13          # friction coefficient
_VEPS = 14        # slip velocity scale [m/s]
_VT = 15          # * tissue velocity (base frame) 15..17 [m/s]
_CP = 18          # * previous contact point 18..20 [m]
_DT = 21          # * time since the previous contact point [s]; <= 0: tip velocity off
_A = 22           # thin-layer coefficients a_0..a_4 at 22..26
_NMODEL = 27      # nodule model: 0 rigid floor under the layer over the nut, 1 embedded
_KH = 28          # lateral support stiffness of the nut [N/m] (embedded model)
_KZ = 29          # vertical support stiffness of the nut [N/m] (embedded model)
_AN = 30          # thin-layer coefficients of the layer over the nut at 30..34
_UG = 35          # * where the nut's inner solve starts (u_x, u_y, u_z) 35..37 [m] (embedded
#                   model): a warm start, not a parameter of the law (nodule.embedded_nut)
#: length of the packed parameter vector
NPARAM = 38

# Output vector of contact_kernel (NOUT,), one row per sample in contact_batch.
# 0..5: the tip wrench [F_t (N), M_t about c (N·m)], base frame
OUT_DELTA = 6      # indentation of the sphere [m]
OUT_FN = 7         # normal force magnitude [N]
OUT_ENERGY = 8     # stored elastic energy U [J]
OUT_KN = 9         # dF_n/d delta [N/m]
OUT_W = 10         # nodule weight in [0, 1]
OUT_S = 11         # surface z below the sphere centre [m]
OUT_SPOT0 = 12     # contact spot on the sphere [m] at 12..14
OUT_SPOT = slice(OUT_SPOT0, OUT_SPOT0 + 3)
OUT_NUT0 = 15      # displacement of the nut (x_t, y_t, z) at 15..17 [m] (embedded model)
OUT_NUT = slice(OUT_NUT0, OUT_NUT0 + 3)
#: length of the kernel's output vector
NOUT = 18
_NP = NPARAM
_NOUT = NOUT


@kernel
def _surface(xt, yt, P, bumps):
    """Surface z (base frame, down) at phantom point (x_t, y_t), and its gradient."""
    S = P[_SZ]
    Sx = 0.0
    Sy = 0.0
    for j in range(bumps.shape[0]):
        ex = xt - bumps[j, 0]
        ey = yt - bumps[j, 1]
        s2 = bumps[j, 3] * bumps[j, 3]
        g = bumps[j, 2] * math.exp(-(ex * ex + ey * ey) / (2.0 * s2))
        S -= g  # a hump (height > 0) is closer to the base: smaller z
        Sx += g * ex / s2
        Sy += g * ey / s2
    return S, Sx, Sy


@kernel
def contact_kernel(c, R, P, bumps, out):
    """Evaluate the contact law once.

    Parameters
    ----------
    c : (3,) contact point (bottom of the tip body along d3), base frame [m]
    R : (3,3) tip frame, columns d1, d2, d3 in the base frame
    P : (NPARAM,) packed parameters (layout at the top of this module)
    bumps : (K,4) Gaussian bumps [x_t, y_t, height, width] [m]
    out : (NOUT,) written: wrench [F_t (N), M_t about c (N·m)] base frame, indentation,
        normal force, energy, dF_n/d delta, nodule weight, surface z, contact spot.
    """
    for k in range(_NOUT):
        out[k] = 0.0
    rs = P[_RS]
    ox = c[0] - rs * R[0, 2]
    oy = c[1] - rs * R[1, 2]
    oz = c[2] - rs * R[2, 2]
    xt = ox + P[_PASSX]
    yt = oy + P[_SY]
    S, Sx, Sy = _surface(xt, yt, P, bumps)
    out[OUT_S] = S
    delta = oz + rs - S
    # contact spot: lowest point of the sphere towards the surface
    nrm = math.sqrt(1.0 + Sx * Sx + Sy * Sy)
    nx_, ny_, nz_ = Sx / nrm, Sy / nrm, -1.0 / nrm  # outward normal of the tissue
    px, py, pz = ox - rs * nx_, oy - rs * ny_, oz - rs * nz_
    out[OUT_SPOT0] = px
    out[OUT_SPOT0 + 1] = py
    out[OUT_SPOT0 + 2] = pz
    if not delta > 0.0:
        return
    E = P[_E]
    a = P[_A:_A + 5]
    Fb, Wb, Kb = layer_law(delta, P[_TB], rs, E, a)
    an = P[_AN:_AN + 5]
    if P[_NON] != 0.0 and P[_NMODEL] != 0.0:
        # embedded nut (docs/simulator.md §2.2): it sinks and slides under the load
        nut = np.empty(8)
        embedded_nut(delta, xt - P[_NX], yt - P[_NY], P[_NRIN], P[_NROT], P[_NEDGE],
                     P[_KH], P[_KZ], P[_TN], P[_TB], rs, E, np.concatenate((an, a)),
                     P[_UG], P[_UG + 1], P[_UG + 2], nut)
        Fn = Fb + nut[1]
        U = Wb + nut[0]
        Kn = Kb + nut[4]
        fx = Fn * Sx - nut[2]
        fy = Fn * Sy - nut[3]
        w = hexagon_weight(xt - P[_NX] - nut[5], yt - P[_NY] - nut[6], P[_NRIN], P[_NROT],
                           P[_NEDGE])[0]
        out[OUT_NUT0] = nut[5]
        out[OUT_NUT0 + 1] = nut[6]
        out[OUT_NUT0 + 2] = nut[7]
    else:
        # nut fixed: the thin layer over it lies on a rigid floor
        if P[_NON] != 0.0:
            w, wx, wy = hexagon_weight(xt - P[_NX], yt - P[_NY], P[_NRIN], P[_NROT],
                                       P[_NEDGE])[:3]
        else:
            w, wx, wy = 0.0, 0.0, 0.0
        if w > 0.0:
            Fn_, Wn_, Kn_ = layer_law(delta, P[_TN], rs, E, an)
        else:
            Fn_, Wn_, Kn_ = Fb, Wb, Kb
        Fn = (1.0 - w) * Fb + w * Fn_
        U = (1.0 - w) * Wb + w * Wn_
        Kn = (1.0 - w) * Kb + w * Kn_
        dW = Wn_ - Wb
        # F_el = -grad_o U, with d delta / d o = (-S_x, -S_y, 1)
        fx = Fn * Sx - dW * wx
        fy = Fn * Sy - dW * wy
    fz = -Fn
    # friction against the tangential slip of the probe on the tissue
    vx = -P[_VT]
    vy = -P[_VT + 1]
    vz = -P[_VT + 2]
    if P[_DT] > 0.0:
        vx += (c[0] - P[_CP]) / P[_DT]
        vy += (c[1] - P[_CP + 1]) / P[_DT]
        vz += (c[2] - P[_CP + 2]) / P[_DT]
    vn = vx * nx_ + vy * ny_ + vz * nz_
    vx -= vn * nx_
    vy -= vn * ny_
    vz -= vn * nz_
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    veps = P[_VEPS]
    x = speed / veps
    if x > 1e-4:
        phi = math.tanh(x) / speed
    else:
        phi = (1.0 - x * x / 3.0) / veps  # tanh(x)/x series: smooth through zero slip
    ffac = -P[_MU] * Fn * phi
    gx, gy, gz = ffac * vx, ffac * vy, ffac * vz
    out[0] = fx + gx
    out[1] = fy + gy
    out[2] = fz + gz
    # moment about c: elastic force through the centre o, friction at the spot p
    ax, ay, az = ox - c[0], oy - c[1], oz - c[2]
    bx, by, bz = px - c[0], py - c[1], pz - c[2]
    out[3] = ay * fz - az * fy + by * gz - bz * gy
    out[4] = az * fx - ax * fz + bz * gx - bx * gz
    out[5] = ax * fy - ay * fx + bx * gy - by * gx
    out[OUT_DELTA] = delta
    out[OUT_FN] = Fn
    out[OUT_ENERGY] = U
    out[OUT_KN] = Kn
    out[OUT_W] = w


@kernel
def contact_batch(c, R, P, bumps, slider_y, surface_z, out):
    """:func:`contact_kernel` over N samples with per-sample ``s_y`` and surface plane z.

    c (N,3), R (N,3,3), slider_y (N,), surface_z (N,), out (N, NOUT). Tip velocity off.
    """
    Q = P.copy()
    Q[_DT] = 0.0
    for i in range(c.shape[0]):
        Q[_SY] = slider_y[i]
        Q[_SZ] = surface_z[i]
        contact_kernel(c[i], R[i], Q, bumps, out[i])


@kernel
def _layer_vec(delta, t, R, E, P, which, out):
    for i in range(delta.shape[0]):
        if delta[i] > 0.0:
            F, W, K = layer_law(delta[i], t[i], R, E, P[_A:_A + 5])
            out[i] = F if which == 0 else (W if which == 1 else K)
        else:
            out[i] = 0.0


@kernel
def _weight_vec(xt, yt, P, out):
    for i in range(xt.shape[0]):
        if P[_NON] == 0.0:
            out[i, 0], out[i, 1], out[i, 2] = 0.0, 0.0, 0.0
        else:
            out[i, 0], out[i, 1], out[i, 2] = hexagon_weight(
                xt[i] - P[_NX], yt[i] - P[_NY], P[_NRIN], P[_NROT], P[_NEDGE])[:3]
