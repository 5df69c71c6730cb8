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

The hot path is one compiled kernel (:func:`contact_kernel`, in
:mod:`palpate.sim.contact_kernel` with the layout of its packed vectors); the Python
classes here only pack parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..rod.tip_law import CLaw
from .contact_kernel import (  # noqa: F401 - re-exported
    _A,
    _AN,
    _CP,
    _DT,
    _E,
    _KH,
    _KZ,
    _MU,
    _NEDGE,
    _NMODEL,
    _NON,
    _NOUT,
    _NP,
    _NRIN,
    _NROT,
    _NX,
    _NY,
    _PASSX,
    _RS,
    _SY,
    _SZ,
    _TB,
    _TN,
    _UG,
    _VEPS,
    _VT,
    NOUT,
    NPARAM,
    OUT_DELTA,
    OUT_ENERGY,
    OUT_FN,
    OUT_KN,
    OUT_NUT,
    OUT_S,
    OUT_SPOT,
    OUT_W,
    _layer_vec,
    _weight_vec,
    contact_batch,
    contact_kernel,
)
from .nodule import support_stiffness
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


_C_ADDRESS: int | None = None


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
        global _C_ADDRESS
        if _C_ADDRESS is None:  # the C callback compiles (or loads) on first use
            from .contact_c import ADDRESS

            _C_ADDRESS = ADDRESS
        return CLaw(_C_ADDRESS, self.P, self.bumps.reshape(-1), _NOUT)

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
