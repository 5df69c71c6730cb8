"""Mechanics of the embedded nodule: the pieces of the contact law above the nut.

The tissue's response to a sphere pressed ``delta`` into it is (docs/simulator.md §2.2)

``U = W(delta; t_block) + min_u [ w(q - u_h) dW(delta - u_z) + k_z u_z^2 / 2 + k_h |u_h|^2 / 2 ]``

* ``W(delta; t)``: Hertz with the thin-layer correction of Dimitriadis et al. (2002),
  layer thickness ``t`` bonded to a rigid substrate (:func:`layer_law`);
* ``dW(e) = W(e; t_nut) - W(e; t_block)``: the extra energy of the thin layer over the
  nut (``t_nut`` = nut depth) when the nut backs it rigidly;
* ``w(q)``: smooth indicator of the hexagon at ``q`` (sphere centre relative to the
  nut axis, phantom coordinates; :func:`hexagon_weight`);
* ``u = (u_x, u_y, u_z)``: the nut's displacement. The nut is a rigid body held by the
  silicone below and around it: it sinks (``u_z``) and slides (``u_h``) against the
  support stiffnesses ``k_z``, ``k_h`` (:func:`support_stiffness`). It is massless and
  always in equilibrium, so ``u`` minimises the bracket.

By the envelope theorem the forces are the partial derivatives of ``U`` at the minimising
``u``: the law stays conservative. With ``k -> inf`` it is the rigid-floor law
``U = (1 - w) W(t_block) + w W(t_nut)``; with ``t_nut -> inf`` (a deep nut) ``dW -> 0``
and it is the plain tissue law. Everything here takes scalars and small arrays (no
packed vector), so it is independent of :mod:`palpate.sim.contact`'s layout.
"""

from __future__ import annotations

import math

import numpy as np

from ..rod._jit import kernel

__all__ = [
    "POISSON",
    "layer_law",
    "hexagon_weight",
    "embedded_nut",
    "support_stiffness",
    "equivalent_radius",
]

#: Poisson ratio of the silicone: incompressible (Ecoflex, as docs/simulator.md §1)
POISSON = 0.5

# inner minimisation: Newton iterations and step tolerance [m] (u ~ 1e-4 m: Newton's
# quadratic convergence leaves an error ~ step^2 / 1e-4 m below 1e-20 m)
_MAX_IT = 40
_TOL = 1e-12


@kernel
def layer_law(delta, t, R, E, a):
    """Normal force, energy and dF/d delta of the corrected Hertz law.

    ``F = 16/9 E sqrt(R) delta^(3/2) sum_k a_k chi^k``, ``chi = sqrt(R delta)/t``
    (Dimitriadis et al., Biophys. J. 82:2798, 2002, Eq. 12; ``a = (1, 0, 0, 0, 0)`` is
    Hertz, Johnson 1985 Eq. 4.23). ``delta > 0`` [m], ``t`` layer thickness [m], ``R``
    sphere radius [m], ``E`` [Pa], ``a`` (5,). Returns (F [N], W [J], K [N/m]).
    """
    pref = 16.0 / 9.0 * E  # (4/3) E / (1 - nu^2) with nu = 1/2
    sd = math.sqrt(delta)
    sR = math.sqrt(R)
    F = 0.0
    W = 0.0
    K = 0.0
    # term k: a_k R^((k+1)/2) t^-k delta^((k+3)/2), i.e. chi^k times Hertz
    ck = pref * sR
    pw = delta * sd  # delta^(3/2)
    for k in range(5):
        ak = a[k]
        if ak != 0.0:
            F += ak * ck * pw
            W += ak * ck * pw * delta * 2.0 / (k + 5)
            K += ak * ck * pw / delta * (k + 3) / 2.0
        ck *= sR / t
        pw *= sd
    return F, W, K


@kernel
def hexagon_weight(dx, dy, rin, rot, ell):
    """Smooth indicator of a hexagon and its first and second derivatives.

    ``w = prod_i s((rin - n_i.q)/ell) s((rin + n_i.q)/ell)``, ``s(u) = (1 + tanh u)/2``,
    ``n_i`` the normals of the three pairs of flat sides (angle ``rot + i pi/3``),
    ``q = (dx, dy)`` relative to the axis [m]. Returns
    ``(w, w_x, w_y, w_xx, w_xy, w_yy)`` [1, 1/m, 1/m^2].
    """
    w = 1.0
    gx = 0.0
    gy = 0.0
    hxx = 0.0
    hxy = 0.0
    hyy = 0.0
    for i in range(3):
        ang = rot + i * math.pi / 3.0
        nx = math.cos(ang)
        ny = math.sin(ang)
        s = nx * dx + ny * dy
        tp = math.tanh((rin - s) / ell)
        tm = math.tanh((rin + s) / ell)
        w *= 0.25 * (1.0 + tp) * (1.0 + tm)
        # d ln s(u)/du = 1 - tanh(u), d^2 ln s/du^2 = -(1 - tanh^2 u)
        g = (tp - tm) / ell
        h = -((1.0 - tp * tp) + (1.0 - tm * tm)) / (ell * ell)
        gx += g * nx
        gy += g * ny
        hxx += h * nx * nx
        hxy += h * nx * ny
        hyy += h * ny * ny
    # grad w = w grad ln w; hess w = w (hess ln w + grad ln w grad ln w^T)
    return (w, w * gx, w * gy, w * (hxx + gx * gx), w * (hxy + gx * gy),
            w * (hyy + gy * gy))


@kernel
def _excess(e, t_nut, t_block, R, E, a):
    """dW, dF, dK of the thin layer over the block at layer compression e (0 for e <= 0).

    ``a`` (10,): the layer's coefficients over the nut (0..4), then the block's (5..9).
    """
    if not e > 0.0:
        return 0.0, 0.0, 0.0
    Fn, Wn, Kn = layer_law(e, t_nut, R, E, a[:5])
    Fb, Wb, Kb = layer_law(e, t_block, R, E, a[5:])
    return Wn - Wb, Fn - Fb, Kn - Kb


@kernel
def _phi(ux, uy, uz, delta, qx, qy, rin, rot, ell, kh, kz, t_nut, t_block, R, E, a):
    w = hexagon_weight(qx - ux, qy - uy, rin, rot, ell)[0]
    dW = _excess(delta - uz, t_nut, t_block, R, E, a)[0]
    return w * dW + 0.5 * kz * uz * uz + 0.5 * kh * (ux * ux + uy * uy)


@kernel
def embedded_nut(delta, qx, qy, rin, rot, ell, kh, kz, t_nut, t_block, R, E, a, u0x, u0y, u0z, out):
    """Extra energy and loads of the embedded nut at indentation ``delta``.

    Parameters
    ----------
    delta : sphere indentation [m], > 0
    qx, qy : sphere centre relative to the nut axis, phantom coordinates [m]
    rin, rot, ell : nut inradius [m], rotation [rad], edge blending length [m]
    kh, kz : lateral and vertical support stiffness of the nut [N/m]; ``inf`` for a
        nut fixed in place (the rigid-floor law)
    t_nut, t_block : layer thickness over the nut and away from it [m]
    R, E : sphere radius [m], tissue modulus [Pa]
    a : (10,) thin-layer coefficients of the layer over the nut (0..4) and of the block
        (5..9)
    u0x, u0y, u0z : where the inner Newton solve starts [m] (a warm start, e.g. the nut
        displacement of the previous sample; 0 is the cold start). The bracket is
        strictly convex near its minimum and the solve stops on a step below 1e-12 m,
        so the answer does not depend on it beyond roundoff; a good start saves iterations
    out : (8,) written: ``[U_x, dU/d delta, dU/dq_x, dU/dq_y, d2U/d delta2, u_x, u_y,
        u_z]``: the extra energy [J], its partial derivatives [N] (the minimised
        bracket of the module docstring), the total derivative of dU/d delta along
        the equilibrium [N/m], and the nut displacement [m].
    """
    rigid = not (kh < math.inf and kz < math.inf)
    ux = 0.0 if rigid else u0x
    uy = 0.0 if rigid else u0y
    uz = 0.0 if rigid else u0z
    if hexagon_weight(qx, qy, rin, rot, ell)[0] == 0.0:
        # far from the nut (the weight underflows to 0): u = 0 is the exact minimum
        for i in range(8):
            out[i] = 0.0
        return
    if not rigid:
        f0 = _phi(ux, uy, uz, delta, qx, qy, rin, rot, ell, kh, kz, t_nut, t_block, R, E, a)
        for _ in range(_MAX_IT):
            w, wx, wy, wxx, wxy, wyy = hexagon_weight(qx - ux, qy - uy, rin, rot, ell)
            dW, dF, dK = _excess(delta - uz, t_nut, t_block, R, E, a)
            # gradient and Hessian of the bracket in (u_x, u_y, u_z)
            g0 = -dW * wx + kh * ux
            g1 = -dW * wy + kh * uy
            g2 = -w * dF + kz * uz
            h00 = dW * wxx + kh
            h01 = dW * wxy
            h11 = dW * wyy + kh
            h02 = dF * wx
            h12 = dF * wy
            h22 = w * dK + kz
            s0, s1, s2, ok = _solve3(h00, h01, h02, h11, h12, h22, -g0, -g1, -g2)
            if not ok:  # not positive definite here: steepest descent, scaled
                s0, s1, s2 = -g0 / kh, -g1 / kh, -g2 / kz
            # backtracking keeps the bracket decreasing (a minimum, not a saddle); the
            # roundoff allowance lets the last, tiny Newton steps through
            slack = 1e-13 * abs(f0) + 1e-22
            lam = 1.0
            for _ls in range(30):
                f1 = _phi(ux + lam * s0, uy + lam * s1, uz + lam * s2, delta, qx, qy, rin, rot,
                          ell, kh, kz, t_nut, t_block, R, E, a)
                if f1 <= f0 + slack:
                    break
                lam *= 0.5
            f0 = f1
            ux += lam * s0
            uy += lam * s1
            uz += lam * s2
            if abs(lam * s0) + abs(lam * s1) + abs(lam * s2) < _TOL:
                break
    w, wx, wy, wxx, wxy, wyy = hexagon_weight(qx - ux, qy - uy, rin, rot, ell)
    dW, dF, dK = _excess(delta - uz, t_nut, t_block, R, E, a)
    out[0] = w * dW + (0.0 if rigid else 0.5 * kz * uz * uz + 0.5 * kh * (ux * ux + uy * uy))
    out[1] = w * dF
    out[2] = dW * wx
    out[3] = dW * wy
    # d2U/d delta2 = w dK - b^T H^-1 b, b = d(grad)/d delta = -(dF w_x, dF w_y, w dK)
    k = w * dK
    if not rigid:
        b0, b1, b2 = dF * wx, dF * wy, w * dK
        s0, s1, s2, ok = _solve3(dW * wxx + kh, dW * wxy, dF * wx, dW * wyy + kh, dF * wy,
                                 w * dK + kz, b0, b1, b2)
        if ok:
            k -= b0 * s0 + b1 * s1 + b2 * s2
    out[4] = k
    out[5] = ux
    out[6] = uy
    out[7] = uz


@kernel
def _solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """Cholesky solve of a symmetric 3x3 system; ok = False if not positive definite."""
    if not a00 > 0.0:
        return 0.0, 0.0, 0.0, False
    l00 = math.sqrt(a00)
    l10 = a01 / l00
    l20 = a02 / l00
    d1 = a11 - l10 * l10
    if not d1 > 0.0:
        return 0.0, 0.0, 0.0, False
    l11 = math.sqrt(d1)
    l21 = (a12 - l20 * l10) / l11
    d2 = a22 - l20 * l20 - l21 * l21
    if not d2 > 0.0:
        return 0.0, 0.0, 0.0, False
    l22 = math.sqrt(d2)
    y0 = b0 / l00
    y1 = (b1 - l10 * y0) / l11
    y2 = (b2 - l20 * y0 - l21 * y1) / l22
    x2 = y2 / l22
    x1 = (y1 - l21 * x2) / l11
    x0 = (y0 - l10 * x1 - l20 * x2) / l00
    return x0, x1, x2, True


def equivalent_radius(across_corners: float) -> float:
    """Radius [m] of the circle with the area of a regular hexagon ``across_corners`` wide.

    A flat punch of other shape is taken as the circular punch of the same area (*twin*:
    the usual approximation; the hexagon differs from its circle by < 5 % in radius).
    """
    rc = across_corners / 2.0
    return math.sqrt(1.5 * math.sqrt(3.0) * rc * rc / math.pi)


def support_stiffness(across_corners: float, youngs_modulus: float, vertical_factor: float,
                      lateral_factor: float) -> tuple[float, float]:
    """Lateral and vertical stiffness [N/m] of the silicone that holds the nut.

    The nut's bottom face is a rigid flat punch of equivalent radius ``a``
    (:func:`equivalent_radius`) bonded to the silicone below it, an elastic half-space:

    * vertical ``k_z = 2 a E*``, ``E* = E/(1 - nu^2)`` (Johnson, *Contact Mechanics*,
      1985, §3.8: the rigid flat-ended cylindrical punch);
    * lateral, no slip, ``k_h = 8 G a / (2 - nu)``, ``G = E/(2(1 + nu))`` (Mindlin,
      "Compliance of elastic bodies in contact", J. Appl. Mech. 16:259, 1949; Johnson
      1985 Ch. 7: tangential displacement of a circular contact without slip).

    Each is multiplied by a *twin* factor for what the half-space leaves out: the
    silicone above and around the nut (a disc embedded in a full space is twice as
    stiff as the punch on a half-space) and the container floor 21 mm below it.
    """
    nu = POISSON
    a = equivalent_radius(across_corners)
    e_star = youngs_modulus / (1.0 - nu * nu)
    g = youngs_modulus / (2.0 * (1.0 + nu))
    kz = 2.0 * a * e_star
    kh = 8.0 * g * a / (2.0 - nu)
    return float(lateral_factor * kh), float(vertical_factor * kz)


@kernel
def _embedded_vec(delta, qx, qy, rin, rot, ell, kh, kz, t_nut, t_block, R, E, a, out):
    for i in range(delta.shape[0]):
        embedded_nut(delta[i], qx[i], qy[i], rin, rot, ell, kh, kz, t_nut, t_block, R, E, a,
                     0.0, 0.0, 0.0, out[i])


def embedded_nut_batch(delta, qx, qy, *, inradius, rotation, edge_width, lateral_stiffness,
                       vertical_stiffness, nut_depth, block_thickness, sphere_radius,
                       youngs_modulus, coefficients) -> np.ndarray:
    """:func:`embedded_nut` over arrays (for the tests and the docs); returns (N, 8)."""
    d = np.ascontiguousarray(np.atleast_1d(delta), dtype=float)
    x = np.ascontiguousarray(np.broadcast_to(qx, d.shape), dtype=float)
    y = np.ascontiguousarray(np.broadcast_to(qy, d.shape), dtype=float)
    out = np.empty((d.size, 8))
    _embedded_vec(d, x, y, float(inradius), float(rotation), float(edge_width),
                  float(lateral_stiffness), float(vertical_stiffness), float(nut_depth),
                  float(block_thickness), float(sphere_radius), float(youngs_modulus),
                  np.asarray(coefficients, dtype=float), out)
    return out
