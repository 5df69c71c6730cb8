"""Contact law between the probe's tip sphere and the tissue phantom.

The law (docs/simulator.md §2) maps the contact point ``c`` and tip frame ``R`` of
the probe to the tip load ``[F_t, M_t]`` that the tissue applies, in the base
frame, moment about ``c`` (the ``contact_law`` hook of ``palpate.rod.solve``,
docs/interfaces.md). Its parts:

* **elastic** (conservative): ``F_el = -grad U(o)`` of the stored energy
  ``U = W(delta, x_t, y_t)`` of a sphere of radius ``r_s`` (centre
  ``o = c - r_s d3``) pressed ``delta`` into a bonded incompressible layer:
  Hertz with the thin-layer correction of Dimitriadis et al. (2002) for the
  block, plus the extra energy of the thin layer over the nut, which is either
  embedded (it sinks and slides on the silicone that holds it, its equilibrium
  solved inside the kernel, :mod:`palpate.sim.nodule`) or fixed on a rigid floor
  (``nodule.model``); ``delta = o_z + r_s - S(o_x, o_y)`` with ``S`` the surface
  height map. Its gradient carries the normal force, the surface-slope component
  and the push away from stiffer tissue at the nut's edges;
* **friction**: Coulomb, ``mu F_n`` against the tangential slip velocity of the
  probe on the tissue, regularised as ``tanh(|v|/v_eps)`` so it is smooth.

The hot path is one compiled kernel (:func:`contact_kernel`); the Python classes
only pack parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..rod._jit import kernel
from .nodule import embedded_nut, hexagon_weight, layer_law, support_stiffness
from .phantom import PhantomConfig

__all__ = [
    "DIMITRIADIS_BONDED",
    "DIMITRIADIS_SLIP",
    "ContactLaw",
    "BoundContactLaw",
    "ContactSample",
    "contact_kernel",
    "contact_batch",
    "NPARAM",
    "NOUT",
    "normal_force",
    "normal_energy",
    "normal_stiffness",
    "nodule_weight",
    "surface_height_map",
]

#: Dimitriadis et al., Biophys. J. 82(5):2798-2810 (2002), Eq. 12: sphere on an
#: incompressible layer bonded to a rigid substrate, F = F_Hertz * sum a_k chi^k,
#: chi = sqrt(R delta) / t.
DIMITRIADIS_BONDED = (1.0, 1.133, 1.283, 0.769, 0.0975)
#: the same for a layer not bonded to (free to slip on) its substrate, Eq. 13 (nu = 1/2):
#: used over the nut when ``nodule.interface = "slip"``
DIMITRIADIS_SLIP = (1.0, 0.884, 0.781, 0.386, 0.0048)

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


class ContactSample(NamedTuple):
    """One evaluation of the law, for diagnostics and the ground truth."""

    wrench: np.ndarray        #: (6,) [F_t (N), M_t about c (N·m)], base frame
    indentation: float        #: sphere indentation delta below the local surface [m]
    normal_force: float       #: F_n [N]
    energy: float             #: stored elastic energy U [J]
    normal_stiffness: float   #: dF_n / d delta [N/m]
    nodule_weight: float      #: smooth indicator of the nut under the sphere centre
    surface_z: float          #: surface z below the sphere centre, base frame [m]
    spot: np.ndarray          #: (3,) contact spot on the sphere, base frame [m]
    nodule_displacement: np.ndarray | None = None  #: (3,) nut (x_t, y_t, z) [m], embedded


def _pack_static(phantom: PhantomConfig, sphere_radius: float, surface_height: float) -> np.ndarray:
    P = np.zeros(_NP)
    t, n, ct = phantom.tissue, phantom.nodule, phantom.contact
    P[_E] = t.youngs_modulus
    P[_RS] = sphere_radius
    P[_TB] = t.size[2]
    P[_TN] = n.depth
    P[_NX], P[_NY] = n.centre
    P[_NRIN] = n.inradius
    P[_NROT] = math.radians(n.rotation)
    P[_NEDGE] = n.edge_width
    P[_NON] = 1.0 if n.enabled else 0.0
    P[_SZ] = surface_height
    P[_MU] = ct.friction
    P[_VEPS] = ct.slip_velocity_scale
    P[_VT:_VT + 3] = (0.0, -phantom.setup.slider_speed, 0.0)
    coeffs = DIMITRIADIS_BONDED if ct.thin_layer else (1.0, 0.0, 0.0, 0.0, 0.0)
    P[_A:_A + 5] = coeffs
    if not ct.thin_layer:
        P[_AN:_AN + 5] = coeffs
    else:
        P[_AN:_AN + 5] = DIMITRIADIS_SLIP if n.interface == "slip" else DIMITRIADIS_BONDED
    P[_NMODEL] = 1.0 if n.model == "embedded" else 0.0
    P[_KH], P[_KZ] = support_stiffness(n.across_corners, t.youngs_modulus,
                                       n.vertical_support_factor, n.lateral_support_factor)
    return P


def _bump_array(phantom: PhantomConfig) -> np.ndarray:
    b = np.array([[q.x_t, q.y_t, q.height, q.width] for q in phantom.surface.bumps],
                 dtype=float).reshape(-1, 4)
    return np.ascontiguousarray(b)


@dataclass(frozen=True)
class ContactLaw:
    """The tissue phantom's contact law for a probe with a tip sphere.

    Build with :meth:`from_phantom`; bind the time-varying state of one sample with
    :meth:`at` to get the callable that ``palpate.rod.solve`` takes.

    Attributes
    ----------
    params : (NPARAM,) packed static parameters (SI; layout at the top of this module)
    bumps : (K,4) surface bumps [x_t, y_t, height, width] [m]
    tip_velocity : whether :meth:`at` uses the previous contact point for the slip
    """

    params: np.ndarray
    bumps: np.ndarray
    tip_velocity: bool = True

    @classmethod
    def from_phantom(cls, phantom: PhantomConfig, sphere_radius: float,
                     surface_height: float | None = None) -> ContactLaw:
        """Law of ``phantom`` for a sphere of ``sphere_radius`` [m].

        ``surface_height`` (default ``phantom.setup.surface_height``) is the z of the
        nominal plane in the base frame [m].
        """
        if not sphere_radius > 0:
            raise ValueError(f"sphere_radius ({sphere_radius} m) must be positive "
                             "(robot tip.sphere_radius or rigid_probe.sphere_radius)")
        h = phantom.setup.surface_height if surface_height is None else float(surface_height)
        P = _pack_static(phantom, float(sphere_radius), h)
        P.flags.writeable = False
        b = _bump_array(phantom)
        b.flags.writeable = False
        return cls(P, b, phantom.contact.tip_velocity)

    @property
    def sphere_radius(self) -> float:
        return float(self.params[_RS])

    @property
    def surface_height(self) -> float:
        return float(self.params[_SZ])

    def at(self, *, slider_y: float = 0.0, pass_x: float = 0.0, surface_offset: float = 0.0,
           tissue_velocity=None, previous_contact=None, dt: float = 0.0,
           nut_guess=None) -> BoundContactLaw:
        """Bind the state of one sample.

        Parameters
        ----------
        slider_y : phantom displacement s_y [m] (phantom point y_t = c_y + s_y)
        pass_x : lateral offset of the pass [m] (x_t = c_x + pass_x)
        surface_offset : added to the plane z [m]; > 0 moves the tissue away (down)
        tissue_velocity : (3,) velocity of the tissue in the base frame [m/s];
            default (0, -V_y, 0), the slider
        previous_contact : (3,) converged contact point of the previous sample [m];
            with ``dt`` > 0 the tip velocity (c - c_prev)/dt enters the slip
        dt : time since ``previous_contact`` [s]
        nut_guess : (3,) where the embedded nut's inner solve starts [m], e.g. the nut
            displacement of the previous sample (``ContactSample.nodule_displacement``);
            it saves inner iterations and changes the law by roundoff only
        """
        P = self.params.copy()
        P[_SY] = slider_y
        P[_PASSX] = pass_x
        P[_SZ] += surface_offset
        if tissue_velocity is not None:
            P[_VT:_VT + 3] = np.asarray(tissue_velocity, dtype=float).reshape(3)
        if previous_contact is not None and dt > 0 and self.tip_velocity:
            P[_CP:_CP + 3] = np.asarray(previous_contact, dtype=float).reshape(3)
            P[_DT] = dt
        if nut_guess is not None:
            P[_UG:_UG + 3] = np.asarray(nut_guess, dtype=float).reshape(3)
        return BoundContactLaw(P, self.bumps)


class BoundContactLaw:
    """The law at one sample: ``law(contact (3,), tip_frame (3,3)) -> (6,)`` wrench.

    The wrench is the load the tissue applies to the probe, ``[F_t, M_t]`` in the base
    frame, moment about ``contact`` (docs/interfaces.md).
    """

    __slots__ = ("P", "bumps", "_out")

    def __init__(self, P: np.ndarray, bumps: np.ndarray):
        self.P = P
        self.bumps = bumps
        self._out = np.empty(_NOUT)

    @property
    def c_law(self):
        """The compiled form of the law (:class:`palpate.rod.tip_law.CLaw`), which lets
        :func:`palpate.rod.solve` run its Newton loop without a Python call per evaluation."""
        from ..rod.tip_law import CLaw
        from .contact_c import ADDRESS

        return CLaw(ADDRESS, self.P, self.bumps.reshape(-1), _NOUT)

    @property
    def cache_key(self) -> bytes:
        """The law's parameters as bytes: equal keys, the same law (``solve``'s
        ``fallback_cache``)."""
        return self.P.tobytes() + self.bumps.tobytes()

    def __call__(self, contact, tip_frame) -> np.ndarray:
        c = np.asarray(contact, dtype=float)
        R = np.asarray(tip_frame, dtype=float)
        contact_kernel(c, R, self.P, self.bumps, self._out)
        return self._out[:6].copy()

    def evaluate(self, contact, tip_frame) -> ContactSample:
        """Wrench plus the internal quantities of the law at ``contact``."""
        out = np.empty(_NOUT)
        contact_kernel(np.asarray(contact, dtype=float), np.asarray(tip_frame, dtype=float),
                       self.P, self.bumps, out)
        return ContactSample(out[:6].copy(), float(out[OUT_DELTA]), float(out[OUT_FN]),
                             float(out[OUT_ENERGY]), float(out[OUT_KN]), float(out[OUT_W]),
                             float(out[OUT_S]), out[OUT_SPOT].copy(), out[OUT_NUT].copy())

    def potential(self, contact, tip_frame) -> float:
        """Stored elastic energy U [J]; with friction 0 the force is -dU/dc."""
        return self.evaluate(contact, tip_frame).energy


# ---- vectorised pieces of the law, for the docs, the maps and the tests ----

def _coeffs(thin_layer: bool) -> np.ndarray:
    P = np.zeros(_NP)
    P[_A:_A + 5] = DIMITRIADIS_BONDED if thin_layer else (1.0, 0, 0, 0, 0)
    return P


def _layer_eval(delta, thickness, radius, E, thin_layer, which):
    d = np.atleast_1d(np.asarray(delta, dtype=float))
    t = np.broadcast_to(np.asarray(thickness, dtype=float), d.shape).astype(float).ravel()
    out = np.empty(d.size)
    _layer_vec(d.ravel(), t, float(radius), float(E), _coeffs(thin_layer), which, out)
    out = out.reshape(d.shape)
    return out if np.ndim(delta) else float(out[0])


def normal_force(delta, thickness, radius, E, thin_layer=True):
    """Normal force F_n [N] of a sphere (radius [m]) pressed delta [m] into a layer of
    ``thickness`` [m] and modulus E [Pa] (incompressible, bonded); 0 for delta <= 0.

    ``F_n = 16/9 E sqrt(R) delta^(3/2) (1 + 1.133 chi + 1.283 chi^2 + 0.769 chi^3
    + 0.0975 chi^4)``, ``chi = sqrt(R delta)/t`` (Dimitriadis et al. 2002).
    """
    return _layer_eval(delta, thickness, radius, E, thin_layer, 0)


def normal_energy(delta, thickness, radius, E, thin_layer=True):
    """Elastic energy W(delta) = integral of :func:`normal_force` from 0 to delta [J]."""
    return _layer_eval(delta, thickness, radius, E, thin_layer, 1)


def normal_stiffness(delta, thickness, radius, E, thin_layer=True):
    """Tangent stiffness dF_n/d delta [N/m] of :func:`normal_force`."""
    return _layer_eval(delta, thickness, radius, E, thin_layer, 2)


def nodule_weight(phantom: PhantomConfig, x_t, y_t) -> np.ndarray:
    """Smooth nut indicator w(x_t, y_t) in [0, 1] and its gradient, shape (..., 3)."""
    x = np.asarray(x_t, dtype=float)
    y = np.asarray(y_t, dtype=float)
    x, y = np.broadcast_arrays(x, y)
    P = _pack_static(phantom, 1.0, 0.0)
    out = np.empty((x.size, 3))
    _weight_vec(x.ravel().copy(), y.ravel().copy(), P, out)
    return out.reshape(x.shape + (3,))


def surface_height_map(phantom: PhantomConfig, x_t, y_t) -> np.ndarray:
    """Undeformed surface depth below the nominal plane, e(x_t, y_t) [m].

    Positive = below the plane (z points down into the tissue); a hump is negative.
    This is the quantity docs/model.md §9 estimates as ``e = d + F_tz / k*_z``.
    """
    x = np.asarray(x_t, dtype=float)
    y = np.asarray(y_t, dtype=float)
    x, y = np.broadcast_arrays(x, y)
    e = np.zeros(x.shape)
    for q in phantom.surface.bumps:
        e -= q.height * np.exp(-((x - q.x_t) ** 2 + (y - q.y_t) ** 2) / (2 * q.width ** 2))
    return e
