"""The still contact's law of the fixed-phantom plant, compiled (:mod:`palpate.sim.plant`).

The phantom's elastic law (:func:`palpate.sim.contact_kernel.contact_kernel`, its slip
friction off) plus the anchored tangential spring of a still contact: Mindlin's stiffness
``k_t = 8 G a / (2 - ν) = 16/3 G √(r_s δ)`` (ν = 1/2, ``a = √(r_s δ)``, Johnson 1985
§7.2) on the stretch ``s`` from the anchor to the contact spot, smoothly saturated at
Coulomb's ``μ F_n``: ``f = -μ F_n tanh(k_t |s| / (μ F_n)) s / |s|``, acting at the spot.
Its C form (:mod:`palpate.sim.still_friction_c`) lets :func:`palpate.rod.solve` run the
plant's Newton loop compiled, with no Python call per evaluation of the law.
"""

from __future__ import annotations

import math

import numpy as np

from ..rod._jit import inner_kernel, kernel
from .contact_kernel import NOUT, NPARAM, OUT_DELTA, OUT_FN, OUT_SPOT0, contact_kernel

__all__ = ["still_friction_kernel", "still_params", "mindlin_stiffness", "NPARAM_STILL", "NOUT"]

# the parameter vector: the contact law's (NPARAM,), then the spring's
_AX = NPARAM        # anchor on the tissue (x, y) at _AX, _AX + 1, base frame [m]
_ON = NPARAM + 2    # 1.0: anchored (touching since an earlier step); 0.0: no spring
_MU = NPARAM + 3    # friction coefficient
_G = NPARAM + 4     # tissue shear modulus [Pa]
_RS = NPARAM + 5    # sphere radius [m]
#: length of the packed parameter vector
NPARAM_STILL = NPARAM + 6


def still_params(contact_P: np.ndarray, anchor, mu: float, shear_modulus: float, r_s: float) -> np.ndarray:
    """The packed parameters (NPARAM_STILL,): the bound contact law's ``P`` (NPARAM,), the
    anchor (2,) [m] (None: not touching yet, no spring), μ, G [Pa] and r_s [m]."""
    P = np.empty(NPARAM_STILL)
    P[:NPARAM] = contact_P
    P[_AX:_AX + 2] = (0.0, 0.0) if anchor is None else anchor
    P[_ON] = 0.0 if anchor is None else 1.0
    P[_MU], P[_G], P[_RS] = mu, shear_modulus, r_s
    return P


@inner_kernel
def mindlin_stiffness(G, r_s, delta):
    """Mindlin's tangential stiffness k_t [N/m] of a sphere of radius r_s [m] indented
    delta [m] into a tissue of shear modulus G [Pa], ν = 1/2: ``16/3 G √(r_s δ)`` (Johnson
    1985 §7.2); 0 for δ ≤ 0. The law's spring and the plant's return map both use it."""
    return 16.0 / 3.0 * G * math.sqrt(r_s * max(delta, 0.0))


@kernel
def still_friction_kernel(c, R, P, bumps, out):
    """The law once: ``out`` (NOUT,) as :func:`~palpate.sim.contact_kernel.contact_kernel`'s,
    its wrench (0..5: [F_t (N), M_t about c (N·m)], base frame) plus the spring's force.
    c (3,) [m], R (3, 3), P (NPARAM_STILL,) (:func:`still_params`), bumps (K, 4)."""
    contact_kernel(c, R, P, bumps, out)
    fn = out[OUT_FN]
    mu = P[_MU]
    if P[_ON] == 0.0 or not fn > 0.0 or mu == 0.0:
        return
    sx = out[OUT_SPOT0] - P[_AX]
    sy = out[OUT_SPOT0 + 1] - P[_AX + 1]
    k_t = mindlin_stiffness(P[_G], P[_RS], out[OUT_DELTA])
    cap = mu * fn
    n = math.hypot(sx, sy)
    if n * k_t < 1e-9 * cap:  # the linear spring (tanh(x)/x = 1 to roundoff)
        fx = -k_t * sx
        fy = -k_t * sy
    else:
        a = cap * math.tanh(k_t * n / cap) / n
        fx = -a * sx
        fy = -a * sy
    if fx != 0.0 or fy != 0.0:
        # at the spot: moment about c is (spot - c) x (fx, fy, 0)
        ax = out[OUT_SPOT0] - c[0]
        ay = out[OUT_SPOT0 + 1] - c[1]
        az = out[OUT_SPOT0 + 2] - c[2]
        out[0] += fx
        out[1] += fy
        out[3] += ay * 0.0 - az * fy
        out[4] += az * fx - ax * 0.0
        out[5] += ax * fy - ay * fx
