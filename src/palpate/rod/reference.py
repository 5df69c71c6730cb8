"""Plain scipy reference, slow; the documented reference for validation and benchmarking.

Kept in the package (not under tests/) because the benchmarks' plain-scipy baselines
(``benchmarks/bench_simulate.py``, ``bench_uncertainty.py``, ``bench_stream.py``) and
``tests/rod/test_reference.py`` both run it; nothing in palpate's own pipeline calls it.

An independent implementation of the forward problem of docs/model.md (§2–§8) for ONE
sample, written from docs/model.md with numpy/scipy only: it shares no code with the
compiled kernels (:mod:`palpate.rod.model`, :mod:`palpate.rod.integrators`) apart from
reading the :class:`~palpate.config.RobotConfig`.

- right-hand side of §2 in Python, cross-section and pressure terms of §3;
- the stretch λ of §4 solved at every evaluation by the literal walk-out rule (first
  sign change met walking out from λ = 1 in both directions, inside
  ``(0.2, min(5, 1/cos γ))`` and while ``a_m > 0``), refined by
  :func:`scipy.optimize.brentq`;
- :func:`scipy.integrate.solve_ivp` over the three pieces cap / chambered / cap (§5);
- gravity per §6 and the rigid base and tip parts of §7.

When the stretch equation has no root at a point the integration visits (including a
trial stage of the Runge–Kutta method: ``solve_ivp`` cannot reject a step on its
own), the sample is reported as failed (``status = "no_stretch_root"``).

Use :func:`reference_forward`; :func:`straight_base_wrench` gives the base reading
of the straight appendage (a starting point for shooting baselines).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..config import RobotConfig

__all__ = ["reference_forward", "straight_base_wrench", "ReferenceModel", "NoStretchRoot",
           "LAMBDA_WALK_STEP"]

#: walk-out step of the stretch root search (docs/model.md §4 leaves it open)
LAMBDA_WALK_STEP = 0.01
_LAM_MIN = 0.2
_LAM_MAX = 5.0


class NoStretchRoot(ArithmeticError):
    """The stretch equation of docs/model.md §4 has no root: the section has failed."""


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


class ReferenceModel:
    """The model of docs/model.md for one robot config, as plain Python (numpy) functions.

    Parameters
    ----------
    robot : RobotConfig
    lam_step : float
        Walk-out step of the stretch root search (docs/model.md §4).
    stretch_rule : "walk" or "newton"
        "walk" (default): the literal rule of docs/model.md §4 at every evaluation.
        "newton": Newton from the previous evaluation's λ, accepted when it converges
        inside the interval with ``a_m > 0``, else the walk. Faster, but not certified
        to be the root nearest 1; for a conservative benchmark baseline only.
    """

    def __init__(self, robot: RobotConfig, lam_step: float = LAMBDA_WALK_STEP,
                 stretch_rule: str = "walk"):
        if stretch_rule not in ("walk", "newton"):
            raise ValueError(f"stretch_rule must be 'walk' or 'newton', got {stretch_rule!r}")
        self.stretch_rule = stretch_rule
        self.lam_prev = 1.0
        mod, ch = robot.module, robot.chambers
        self.l_m = mod.length
        self.has_ch = ch is not None
        self.l_c = mod.cap_length if self.has_ch else 0.0
        self.r_m1 = mod.inner_radius
        self.r_m2 = mod.outer_radius
        self.E = mod.youngs_modulus
        self.G = mod.shear_modulus if mod.shear_modulus is not None else mod.youngs_modulus / 3.0
        self.hyper = bool(mod.hyperelastic)
        self.g = np.array(robot.environment.gravity, dtype=float)
        self.lam_step = float(lam_step)
        # §6: mass per unit reference length, undeformed areas
        A0 = math.pi * (self.r_m2**2 - self.r_m1**2)
        self.w_cap = mod.density * A0
        self.w_ch = self.w_cap
        self.lam_hi = _LAM_MAX
        self.braid = None
        if self.has_ch:
            self.r_p = ch.radius
            self.r_o = ch.offset
            ap0 = math.pi * ch.radius**2
            self.w_ch = mod.density * (A0 - 6 * ap0) + ch.fluid_density * 6 * ap0
            # §3, paper Eq. 4: psi_{2j-1}, psi_{2j} = pi/2 - 2(j-1)pi/3 -/+ phi_o
            phi = math.radians(ch.pair_half_angle)
            psi = []
            for j in (1, 2, 3):
                base = math.pi / 2 - 2 * (j - 1) * math.pi / 3
                psi += [base - phi, base + phi]
            self.psi = np.array(psi)
            self.dirs = np.stack([np.cos(self.psi), np.sin(self.psi), np.zeros(6)], axis=1)
            if ch.braid_angle is not None:
                gam = math.radians(ch.braid_angle)
                self.braid = (math.cos(gam), math.sin(gam))
                if math.cos(gam) > 0:
                    self.lam_hi = min(_LAM_MAX, 1.0 / math.cos(gam))
        # §7 rigid parts
        self.l_b, self.m_b = robot.base.length, robot.base.mass
        self.l_t, self.m_t, self.l_com = robot.tip.length, robot.tip.mass, robot.tip.l_com

    # ------------------------------------------------------------------ §3–§4 section
    def section(self, lam: float, chambered: bool):
        """Stretch-corrected section at λ: dict of E*, G*, a_p, a_m, J1, J2, r_o* (§3–§4)."""
        q = 1.0 / lam if self.hyper else 1.0
        Es, Gs = self.E * q, self.G * q
        rm1s2 = self.r_m1**2 * q  # r_m1*^2
        rm2s2 = self.r_m2**2 * q
        I0 = math.pi / 4 * (rm2s2**2 - rm1s2**2)
        if not chambered:
            am = math.pi * (rm2s2 - rm1s2)
            return dict(Es=Es, Gs=Gs, ap=0.0, am=am, J1=I0, J2=I0, ros=0.0)
        ros = self.r_o * math.sqrt(q)
        if self.braid is not None:
            c, s = self.braid
            rps2 = self.r_p**2 * (1.0 - lam * lam * c * c) / (s * s)
        else:
            rps2 = self.r_p**2 * q
        ap = math.pi * rps2
        am = math.pi * (rm2s2 - rm1s2) - 6 * ap
        ri = ros * self.dirs
        J1 = I0 - 6 * math.pi / 4 * rps2**2 - ap * float(np.sum(ri[:, 1] ** 2))
        J2 = I0 - 6 * math.pi / 4 * rps2**2 - ap * float(np.sum(ri[:, 0] ** 2))
        return dict(Es=Es, Gs=Gs, ap=ap, am=am, J1=J1, J2=J2, ros=ros)

    def _stretch_F(self, lam, chambered, N3, S):
        """(F(λ), a_m(λ)): F = (λ−1) E* a_m − (Rᵀn)_3 − a_p Σ p_i (docs/model.md §4)."""
        q = 1.0 / lam if self.hyper else 1.0
        A = math.pi * (self.r_m2**2 - self.r_m1**2) * q
        ap = 0.0
        if chambered:
            if self.braid is not None:
                c, s = self.braid
                ap = math.pi * self.r_p**2 * (1.0 - lam * lam * c * c) / (s * s)
            else:
                ap = math.pi * self.r_p**2 * q
        am = A - 6 * ap
        return (lam - 1.0) * self.E * q * am - N3 - ap * S, am

    def stretch(self, chambered: bool, N3: float, S: float) -> float:
        """λ by the rule of ``stretch_rule`` (docs/model.md §4); raises :class:`NoStretchRoot`."""
        if self.stretch_rule == "newton":
            x = self._newton(chambered, N3, S, self.lam_prev)
            if x is None:
                x = self.walk(chambered, N3, S)
            self.lam_prev = x
            return x
        return self.walk(chambered, N3, S)

    def _newton(self, chambered, N3, S, x):
        h = 1e-7
        for _ in range(30):
            F, am = self._stretch_F(x, chambered, N3, S)
            if am <= 0:
                return None
            dF = (self._stretch_F(x + h, chambered, N3, S)[0] - F) / h
            if dF == 0:
                return None
            dx = F / dF
            x -= dx
            if not (_LAM_MIN < x < self.lam_hi):
                return None
            if abs(dx) < 1e-14:
                return x
        return None

    def walk(self, chambered: bool, N3: float, S: float) -> float:
        """λ by the walk-out rule of docs/model.md §4; raises :class:`NoStretchRoot`."""
        F1, _ = self._stretch_F(1.0, chambered, N3, S)
        if F1 == 0.0:
            return 1.0
        lo, hi, h = _LAM_MIN, self.lam_hi, self.lam_step
        f = lambda x: self._stretch_F(x, chambered, N3, S)[0]  # noqa: E731
        sides = {+1: [1.0, F1, True], -1: [1.0, F1, True]}  # last point, F there, walking
        k = 1
        while sides[+1][2] or sides[-1][2]:
            found = []
            for d in (+1, -1):
                xs, Fs, walking = sides[d]
                if not walking:
                    continue
                x = 1.0 + d * k * h
                if d > 0 and x >= hi:
                    x, sides[d][2] = hi * (1 - 1e-12), False
                if d < 0 and x <= lo:
                    x, sides[d][2] = lo * (1 + 1e-12), False
                Fx, am = self._stretch_F(x, chambered, N3, S)
                if am <= 0.0:
                    sides[d][2] = False
                    continue
                if Fx == 0.0:
                    found.append(x)
                elif (Fx < 0) != (Fs < 0):
                    a, b = (xs, x) if xs < x else (x, xs)
                    found.append(brentq(f, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps,
                                        maxiter=200))
                else:
                    sides[d][0], sides[d][1] = x, Fx
            if found:
                return min(found, key=lambda r: abs(r - 1.0))
            k += 1
        raise NoStretchRoot(f"no stretch root for (R^T n)_3 = {N3:.6g} N, sum p = {S:.6g} Pa")

    # ------------------------------------------------------------------ §2 rhs
    def rhs(self, s: float, y: NDArray[np.float64], chambered: bool, p6: NDArray[np.float64]):
        """dy/ds of docs/model.md §2 at one point; p6 = pressures of the six chambers [Pa]."""
        R = y[3:12].reshape(3, 3)
        n = y[12:15]
        m = y[15:18]
        nl = R.T @ n
        ml = R.T @ m
        S = float(np.sum(p6)) if chambered else 0.0
        lam = self.stretch(chambered, float(nl[2]), S)
        sec = self.section(lam, chambered)
        ap = sec["ap"]
        f_p = np.array([0.0, 0.0, ap * S])
        if chambered:
            ri = sec["ros"] * self.dirs
            # tau_p = a_p sum_i p_i (r_i x e3), r x e3 = [r_y, -r_x, 0]
            tau_p = ap * np.array([np.dot(p6, ri[:, 1]), -np.dot(p6, ri[:, 0]), 0.0])
        else:
            tau_p = np.zeros(3)
        Kv = np.array([sec["Gs"] * sec["am"], sec["Gs"] * sec["am"], sec["Es"] * sec["am"]])
        Ku = np.array([sec["Es"] * sec["J1"], sec["Es"] * sec["J2"],
                       sec["Gs"] * (sec["J1"] + sec["J2"])])
        v = (nl + f_p) / Kv
        u = (ml + tau_p) / Ku
        drho = R @ (v + np.array([0.0, 0.0, 1.0]))
        ux = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
        dR = R @ ux
        w = self.w_ch if chambered else self.w_cap
        dn = -w * self.g
        dm = -_cross(drho, n)
        return np.concatenate([drho, dR.ravel(), dn, dm])

    # ------------------------------------------------------------------ §5, §7
    def pieces(self):
        """[(s0, s1, chambered)] along the module (docs/model.md §5)."""
        if not self.has_ch or self.l_c <= 0:
            return [(0.0, self.l_m, self.has_ch)]
        return [(0.0, self.l_c, False), (self.l_c, self.l_m - self.l_c, True),
                (self.l_m - self.l_c, self.l_m, False)]

    def base_state(self, base_wrench: ArrayLike) -> NDArray[np.float64]:
        """y(0) from the base reading [F_b, M_b] (docs/model.md §7)."""
        Fb = np.asarray(base_wrench[:3], dtype=float)
        Mb = np.asarray(base_wrench[3:], dtype=float)
        wb = self.m_b * self.g
        rho_b = np.array([0.0, 0.0, self.l_b])
        n0 = Fb - wb
        m0 = Mb - _cross(rho_b, n0) - _cross(rho_b / 2, wb)
        return np.concatenate([rho_b, np.eye(3).ravel(), n0, m0])

    def tip(self, y):
        """(contact c, tip wrench [F_t, M_t], R(l_m)) from the state at l_m (docs/model.md §7)."""
        rho = y[0:3]
        R = y[3:12].reshape(3, 3)
        n = y[12:15]
        m = y[15:18]
        c = rho + R @ np.array([0.0, 0.0, self.l_t])
        cm = rho + R @ np.array([0.0, 0.0, self.l_com])
        wt = self.m_t * self.g
        Ft = n - wt
        Mt = m + _cross(rho, n) - _cross(c, Ft) - _cross(cm, wt)
        return c, np.concatenate([Ft, Mt]), R.copy()


def reference_forward(robot: RobotConfig, base_wrench: ArrayLike, pressures: ArrayLike, rtol: float = 1e-10,
                      atol: float = 1e-12, method: str = "DOP853", *, model: ReferenceModel | None = None,
                      lam_step: float = LAMBDA_WALK_STEP, stretch_rule: str = "walk") -> dict:
    """Plain scipy reference, slow; the documented reference for validation and benchmarking.

Kept in the package (not under tests/) because the benchmarks' plain-scipy baselines
(``benchmarks/bench_simulate.py``, ``bench_uncertainty.py``, ``bench_stream.py``) and
``tests/rod/test_reference.py`` both run it; nothing in palpate's own pipeline calls it.

    The forward problem of docs/model.md §8 for one sample: base reading + pressures →
    contact point, tip load and tip frame, by :func:`scipy.integrate.solve_ivp` over
    the three pieces of §5, with the stretch of §4 solved at every right-hand-side
    evaluation by the walk-out rule and :func:`scipy.optimize.brentq`.

    Parameters
    ----------
    robot : RobotConfig
    base_wrench : (6,) base reading [F_b (N), M_b (N·m)], base frame, about the sensor origin
    pressures : (3,) gauge pressures of chamber pairs 1–3 [Pa]
    rtol, atol : tolerances of ``solve_ivp`` (its mixed RMS error norm)
    method : a ``solve_ivp`` method: "DOP853", "RK45", "Radau", ...
    model : a prebuilt :class:`ReferenceModel` for ``robot`` (saves the set-up per call)
    lam_step, stretch_rule : stretch search (docs/model.md §4), see :class:`ReferenceModel`;
        ignored when ``model`` is given

    Returns
    -------
    dict with ``contact`` (3,) [m], ``tip_wrench`` (6,) [F_t, M_t] base frame, moment
    about the contact point, ``tip_frame`` (3, 3) R(l_m), ``status`` ("ok",
    "no_stretch_root", "integration_failed" or "bad_input"), ``nfev`` (right-hand-side evaluations)
    and ``nsteps`` (accepted steps, from ``solve_ivp``'s output grid). On failure the
    arrays are NaN.
    """
    mdl = model if model is not None else ReferenceModel(robot, lam_step, stretch_rule)
    mdl.lam_prev = 1.0
    p3 = np.asarray(pressures, dtype=float).reshape(3)
    wb = np.asarray(base_wrench, dtype=float).reshape(6)
    nfev = 0
    nsteps = 0
    nan = dict(contact=np.full(3, np.nan), tip_wrench=np.full(6, np.nan),
               tip_frame=np.full((3, 3), np.nan))
    if not (np.all(np.isfinite(p3)) and np.all(np.isfinite(wb))):
        return dict(nan, status="bad_input", nfev=0, nsteps=0)
    p6 = np.repeat(p3, 2)  # both chambers of pair j carry P_j (§3)
    y = mdl.base_state(wb)
    for s0, s1, ch in mdl.pieces():
        try:
            sol = solve_ivp(mdl.rhs, (s0, s1), y, method=method, rtol=rtol, atol=atol,
                            args=(ch, p6))
        except NoStretchRoot:
            return dict(nan, status="no_stretch_root", nfev=nfev, nsteps=nsteps)
        nfev += sol.nfev
        nsteps += len(sol.t) - 1
        if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
            return dict(nan, status="integration_failed", nfev=nfev, nsteps=nsteps)
        y = sol.y[:, -1]
    c, w, R = mdl.tip(y)
    return dict(contact=c, tip_wrench=w, tip_frame=R, status="ok", nfev=nfev, nsteps=nsteps)


def straight_base_wrench(robot: RobotConfig, tip_wrench: ArrayLike, *,
                         model: ReferenceModel | None = None) -> NDArray[np.float64]:
    """Base reading (6,) of the straight, unstretched appendage carrying ``tip_wrench``
    [F_t, M_t] (moment about the contact point): static balance of docs/model.md §6–§7."""
    mdl = model if model is not None else ReferenceModel(robot)
    t = np.asarray(tip_wrench, dtype=float).reshape(6)
    zc = mdl.l_b + mdl.l_m + mdl.l_t
    F = t[:3].copy()
    M = t[3:] + _cross(np.array([0.0, 0.0, zc]), t[:3])
    masses = [(mdl.m_b, 0.5 * mdl.l_b), (mdl.m_t, mdl.l_b + mdl.l_m + mdl.l_com)]
    for s0, s1, ch in mdl.pieces():
        masses.append(((mdl.w_ch if ch else mdl.w_cap) * (s1 - s0), mdl.l_b + 0.5 * (s0 + s1)))
    for mass, z in masses:
        w = mass * mdl.g
        F += w
        M += _cross(np.array([0.0, 0.0, z]), w)
    return np.concatenate([F, M])
