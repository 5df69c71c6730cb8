"""The boundary-value problem (docs/model.md §8): tip load or contact law + pressures → base reading.

Shooting on the six unknowns x = (F_b, M_b). The residual is the tip load that the
forward integration of x gives, minus the target: a fixed tip load, or a contact
law evaluated at the contact point and tip frame that x gives. Newton's method with
a backtracking line search; the Jacobian is taken by forward differences on a
frozen integration mesh (the step sequence of the nominal adaptive solve), so that
it is the derivative of a smooth map and not of the step-size controller. When
Newton fails from the starting point, a homotopy scales pressures and tip load
from 0 to 1 and follows the solution.

The residual is evaluated with exactly the forward kernel that :func:`estimate`
runs, so a converged solution, re-integrated forward with the same tolerances,
gives back the target tip load to the solver's tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..config import RobotConfig
from .forward import DEFAULT_ATOL, DEFAULT_RTOL, WORK_SIZE, forward_sample
from .newton import MAX_STEP_FORCE as _MAX_STEP_FORCE
from .newton import frozen_outputs, newton_kernel
from .params import GX, GZ, L_B, L_C, L_COM, L_M, L_T, M_B, M_T, W_CAP, W_CH, breakpoints, pack_params
from .state import ST_OK, Status
from .tip_law import FIXED, CLaw
from .validate import as_samples, check_solver_settings, check_tolerances

__all__ = ["solve", "ShootResult", "ShootingError", "ContactLaw"]

#: contact law: (contact point (3,), tip frame (3,3)) -> tip load [F_t, M_t] (6,),
#: base frame, moment about the contact point
ContactLaw = Callable[[np.ndarray, np.ndarray], np.ndarray]

_MESH_MAX = 4096
#: forward-difference steps on (F_b [N], M_b [N·m])
_FD_FORCE = 1e-6
_FD_MOMENT = 1e-8


class ShootingError(RuntimeError):
    """Raised by ``solve(..., throw=True)`` when a case does not converge."""


class NewtonResult(NamedTuple):
    """Outcome of one Newton solve (:func:`_newton`) on one case."""

    x: np.ndarray  #: (6,) base reading reached [N, N·m]
    status: int  #: :class:`Status` code
    iterations: int
    residual: np.ndarray  #: (6,) tip load minus target, or NaN
    contact: np.ndarray  #: (3,)
    frame: np.ndarray  #: (3, 3)
    wrench: np.ndarray  #: (6,) tip load at x


class TrialResult(NamedTuple):
    """A forward solve at a trial point of the line search or Levenberg–Marquardt step."""

    f: float  #: |D r|^2, the scaled residual's squared norm
    x: np.ndarray
    contact: np.ndarray
    wrench: np.ndarray
    frame: np.ndarray
    residual: np.ndarray
    nsteps: int  #: accepted steps of the adaptive solve (the mesh the Jacobian reuses)
    converged: bool


class CaseResult(NamedTuple):
    """A case's final answer (:func:`_solve_case`): the Newton result plus whether the
    homotopy was used; ``iterations`` counts every sub-solve."""

    x: np.ndarray
    status: int
    iterations: int
    residual: np.ndarray
    contact: np.ndarray
    frame: np.ndarray
    wrench: np.ndarray
    homotopy: bool


def _case(res: NewtonResult, status: int, iterations: int, homotopy: bool) -> CaseResult:
    return CaseResult(res.x, status, iterations, res.residual, res.contact, res.frame, res.wrench, homotopy)


@dataclass(frozen=True)
class ShootResult:
    """Result of :func:`solve`. Base frame, SI units, sample axis first.

    For N cases every attribute has the sample axis first, as listed. For a single
    case (``pressures`` of shape (3,), ``tip_wrench`` (6,) or a contact law, ``x0``
    (6,) or None) the sample axis is dropped: ``base_wrench`` is (6,), ``tip_frame``
    (3, 3), ``converged`` a ``bool``, ``residual`` a ``float``, ``iterations`` an
    ``int`` and ``status`` a :class:`Status`.

    Attributes
    ----------
    base_wrench : (N, 6) base reading [F_b (N), M_b (N·m)] about the sensor origin
    contact : (N, 3) contact point [m]
    tip_frame : (N, 3, 3) R(l_m)
    tip_wrench : (N, 6) tip load the solution carries [F_t, M_t], moment about contact
    converged : (N,) bool
    residual : (N,) scaled residual max(|r_F| / 1 N, |r_M| / (1 N · L)) at the end
    residual_wrench : (N, 6) raw residual tip load minus target [N, N·m]
    iterations : (N,) Newton iterations, homotopy sub-solves included
    homotopy : (N,) bool, True where the homotopy fallback was used
    status : (N,) :class:`Status` codes
    """

    base_wrench: np.ndarray
    contact: np.ndarray
    tip_frame: np.ndarray
    tip_wrench: np.ndarray
    converged: np.ndarray | bool
    residual: np.ndarray | float
    residual_wrench: np.ndarray
    iterations: np.ndarray | int
    homotopy: np.ndarray | bool
    status: np.ndarray | Status

    def case(self, i: int) -> ShootResult:
        """Case ``i`` of an N-case result, as a single-case result (scalars, no sample axis)."""
        if np.ndim(self.converged) == 0:
            raise ValueError("case(): this is already a single-case result")
        return ShootResult(
            base_wrench=self.base_wrench[i], contact=self.contact[i], tip_frame=self.tip_frame[i],
            tip_wrench=self.tip_wrench[i], converged=bool(self.converged[i]),
            residual=float(self.residual[i]), residual_wrench=self.residual_wrench[i],
            iterations=int(self.iterations[i]), homotopy=bool(self.homotopy[i]),
            status=Status(int(self.status[i])))


#: robots packed lately: id -> (robot, P, bp, ch, oi, L, residual scale). Configs are
#: frozen, so a robot's pack never changes; the twin solves one robot thousands of times
#: a run. Nothing writes to these arrays.
_PACKED: dict[int, tuple] = {}
#: the forward-difference steps of the Jacobian (read only)
_DELTAS = np.array([_FD_FORCE] * 3 + [_FD_MOMENT] * 3)


def _packed(robot: RobotConfig):
    hit = _PACKED.get(id(robot))
    if hit is not None and hit[0] is robot:
        return hit[1:]
    P = pack_params(robot)
    L = robot.straight_length if robot.straight_length > 0 else 1.0
    entry = (robot, P, *breakpoints(P), L, np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L]))
    if len(_PACKED) >= 16:
        _PACKED.clear()
    _PACKED[id(robot)] = entry
    return entry[1:]


class _Problem:
    """One robot's compiled pieces and work arrays, shared by the cases of a batch."""

    def __init__(self, robot: RobotConfig, rtol: float, atol: float):
        self.P, self.bp, self.ch, self.oi, self.L, self.res_scale = _packed(robot)
        self.rtol, self.atol = rtol, atol
        self.mesh_h = np.empty(_MESH_MAX)
        self.mesh_seg = np.empty(_MESH_MAX, dtype=np.int64)
        self.counters = np.zeros(3, dtype=np.int64)
        self.y = np.empty(18)
        self.work = np.empty(WORK_SIZE)
        self.shape = np.empty((0, 3))
        self.deltas = _DELTAS
        self.tol_f = self.tol_m = 0.0

    def forward(self, p3, x):
        contact = np.empty(3)
        wrench = np.empty(6)
        frame = np.empty(9)
        st = forward_sample(self.P, self.bp, self.ch, self.oi, p3, x, self.rtol, self.atol,
                            contact, wrench, frame, self.shape, self.mesh_h, self.mesh_seg,
                            self.counters, self.y, self.work)
        return st, contact, wrench, frame.reshape(3, 3), int(self.counters[0])

    def frozen(self, p3, x, nsteps):
        W = np.empty((7, 6))
        C = np.empty((7, 3))
        Fr = np.empty((7, 9))
        st = frozen_outputs(self.P, self.ch, p3, x, self.deltas, self.mesh_h, self.mesh_seg,
                             nsteps, W, C, Fr)
        return st, W, C, Fr.reshape(7, 3, 3)

    def scaled(self, r):
        """max(|r_F| / 1 N, |r_M| / (1 N · L)); NaN where r is not finite."""
        a = [abs(v) for v in r.tolist()]
        if not all(math.isfinite(v) for v in a):
            return math.nan
        return max(a[0], a[1], a[2], max(a[3], a[4], a[5]) / self.L)

    def straight_guess(self, tip_target):
        """Base reading of the straight, unstretched appendage carrying ``tip_target`` (6,)."""
        P = self.P
        g = P[GX:GZ + 1]
        lb, lm, lt = P[L_B], P[L_M], P[L_T]
        lc = P[L_C]
        # weights and their heights along z for the straight configuration (docs/model.md §6–§7)
        parts = [(P[M_B], 0.5 * lb),
                 (P[W_CAP] * lc, lb + 0.5 * lc),
                 (P[W_CH] * (lm - 2 * lc), lb + 0.5 * lm),
                 (P[W_CAP] * lc, lb + lm - 0.5 * lc),
                 (P[M_T], lb + lm + P[L_COM])]
        F = tip_target[:3].copy()
        c = np.array([0.0, 0.0, lb + lm + lt])
        M = tip_target[3:] + np.cross(c, tip_target[:3])
        for mass, z in parts:
            w = mass * g
            F += w
            M += np.cross(np.array([0.0, 0.0, z]), w)
        return np.concatenate([F, M])


class _Target(NamedTuple):
    """The tip load to meet: ``target(contact (3,), frame (3, 3)) -> (6,)``, and its
    compiled form for :func:`palpate.rod.newton.newton_kernel` (``law`` None: Python only)."""

    fn: Callable[[np.ndarray, np.ndarray], np.ndarray]
    law: CLaw | None

    def __call__(self, c, R):
        return self.fn(c, R)


_NO_TABLE = np.zeros(0)


def _fixed_target(T: np.ndarray) -> _Target:
    return _Target(lambda c, R: T, CLaw(FIXED, np.ascontiguousarray(T, dtype=float), _NO_TABLE, 6))


def _law_target(law: ContactLaw) -> _Target:
    c_law = getattr(law, "c_law", None)
    return _Target(lambda c, R: np.asarray(law(c, R), dtype=float),
                   c_law if isinstance(c_law, CLaw) else None)


def _newton(prob: _Problem, p3, target: Callable, x0, scale, tol_f, tol_m, max_iter):
    """Newton with backtracking, and Levenberg–Marquardt steps where the line search
    fails, on one case. ``target(contact, frame)`` gives the load to meet, times
    ``scale``. Returns a :class:`NewtonResult`. A target with a compiled form runs
    :func:`palpate.rod.newton.newton_kernel`, any other :func:`_newton_python`: the
    same algorithm."""
    law = getattr(target, "law", None)
    if law is None:
        return _newton_python(prob, p3, target, x0, scale, tol_f, tol_m, max_iter)
    x, r, c, fr, w = np.empty(6), np.empty(6), np.empty(3), np.empty(9), np.empty(6)
    st, its = newton_kernel(prob.P, prob.bp, prob.ch, prob.oi, np.asarray(p3, dtype=float),
                            np.asarray(x0, dtype=float), float(scale), law.address, law.params,
                            law.table, law.nout, prob.rtol, prob.atol, float(tol_f), float(tol_m),
                            int(max_iter), prob.L, prob.deltas, prob.res_scale, prob.mesh_h,
                            prob.mesh_seg, x, r, c, fr, w)
    return NewtonResult(x, int(st), int(its), r, c, fr.reshape(3, 3), w)


def _newton_python(prob: _Problem, p3, target: Callable, x0, scale, tol_f, tol_m, max_iter):
    """:func:`_newton` with the target called from Python (any callable)."""
    x = np.array(x0, dtype=float)
    st, c, w, R, nst = prob.forward(p3, x)
    if st != Status.OK:
        return NewtonResult(x, st, 0, np.full(6, np.nan), c, R, w)
    r = w - scale * target(c, R)
    D = prob.res_scale
    mu = 1e-3
    for it in range(1, max_iter + 1):
        if np.all(np.abs(r[:3]) <= tol_f) and np.all(np.abs(r[3:]) <= tol_m):
            return NewtonResult(x, ST_OK, it - 1, r, c, R, w)
        st, Wk, Ck, Rk = prob.frozen(p3, x, nst)
        if st != Status.OK:
            return NewtonResult(x, st, it, r, c, R, w)
        J = (Wk[1:] - Wk[0]).T / prob.deltas
        t0 = target(Ck[0], Rk[0])
        for k in range(6):
            J[:, k] -= scale * (target(Ck[k + 1], Rk[k + 1]) - t0) / prob.deltas[k]
        Js = D[:, None] * J
        rs = D * r
        f0 = rs @ rs
        step = None
        try:
            dx = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            dx = None
        if dx is not None and np.all(np.isfinite(dx)):
            # trust bound: a base reading never changes by more than _MAX_STEP_FORCE (and
            # that times L in moment) in one step; beyond it the linear model means nothing
            big = max(np.max(np.abs(dx[:3])) / _MAX_STEP_FORCE,
                      np.max(np.abs(dx[3:])) / (_MAX_STEP_FORCE * prob.L))
            alpha = 1.0 / big if big > 1.0 else 1.0
            for _ in range(10):
                trial = _trial(prob, p3, target, scale, x + alpha * dx)
                # Armijo on f = |D r|^2, whose Newton slope is -2 f
                if trial is not None and (trial.f <= (1.0 - 2e-4 * alpha) * f0 or trial.converged):
                    step = trial
                    break
                alpha *= 0.5
        if step is None:
            # Levenberg–Marquardt on the scaled residual (Marquardt's diagonal scaling)
            A = Js.T @ Js
            g = Js.T @ rs
            dA = np.diag(A).copy()
            dA[dA == 0.0] = 1.0
            for _ in range(12):
                try:
                    dx = np.linalg.solve(A + mu * np.diag(dA), -g)
                except np.linalg.LinAlgError:
                    dx = None
                trial = None if dx is None else _trial(prob, p3, target, scale, x + dx)
                if trial is not None and (trial.f < f0 or trial.converged):
                    step = trial
                    mu = max(mu / 10.0, 1e-12)
                    break
                mu *= 10.0
        if step is None:
            return NewtonResult(x, int(Status.NOT_CONVERGED), it, r, c, R, w)
        x, c, w, R, r, nst = step.x, step.contact, step.wrench, step.frame, step.residual, step.nsteps
    ok = np.all(np.abs(r[:3]) <= tol_f) and np.all(np.abs(r[3:]) <= tol_m)
    return NewtonResult(x, (ST_OK if ok else int(Status.NOT_CONVERGED)), max_iter, r, c, R, w)


def _trial(prob, p3, target, scale, xt) -> TrialResult | None:
    """Forward solve at a trial point, or None where it fails or the residual is not finite."""
    st, ct, wt, Rt, nt = prob.forward(p3, xt)
    if st != Status.OK:
        return None
    rt = wt - scale * target(ct, Rt)
    if not np.all(np.isfinite(rt)):
        return None
    rs = prob.res_scale * rt
    done = bool(np.all(np.abs(rt[:3]) <= prob.tol_f) and np.all(np.abs(rt[3:]) <= prob.tol_m))
    return TrialResult(rs @ rs, xt, ct, wt, Rt, rt, nt, done)


def _cold_guess(prob, target):
    x0 = prob.straight_guess(np.zeros(6))
    st0, c0, _, R0, _ = prob.forward(np.zeros(3), x0)
    t_guess = target(c0, R0) if st0 == Status.OK else np.zeros(6)
    return prob.straight_guess(np.asarray(t_guess, dtype=float))


class _Fallback(NamedTuple):
    """What a case's cold start and homotopy gave (:func:`_fallback`). Neither depends on
    the warm start, so a repeated case can reuse them (``solve(..., fallback_cache=)``)."""

    cold: NewtonResult  #: Newton from the straight start
    path: NewtonResult | None  #: the homotopy's answer at a = 1, None if it stopped short
    iterations: int  #: Newton iterations of the homotopy
    fail_status: int | None  #: status of the homotopy's last failed step (None: no step failed)
    end: TrialResult | None  #: the full problem (a = 1) at the homotopy's last point


def _fallback(prob, p3, target, tol_f, tol_m, max_iter, homotopy, cache, key) -> _Fallback:
    """The cold Newton solve and, where it fails and ``homotopy``, the continuation in
    load and pressure; looked up in ``cache`` under ``key`` first (None: no cache)."""
    if cache is not None and key is not None:
        hit = cache.get(key)
        if hit is not None:
            return hit
    cold = _newton(prob, p3, target, _cold_guess(prob, target), 1.0, tol_f, tol_m, max_iter)
    path, total, fail_st, end = None, 0, None, None
    if cold.status != Status.OK and homotopy:
        # homotopy: pressures and load scaled by a from 0 to 1, each step warm-started
        a, da = 0.0, 0.25
        x = prob.straight_guess(np.zeros(6))
        last = None
        for _ in range(64):
            a_next = min(1.0, a + da)
            res = _newton(prob, a_next * p3, target, x, a_next, tol_f, tol_m, max_iter)
            total += res.iterations
            if res.status == Status.OK:
                a, x, last = a_next, res.x, res
                if a >= 1.0:
                    path = res
                    break
                da = min(0.5, 1.5 * da)
            else:
                fail_st = res.status
                da *= 0.5
                if da < 1e-4:
                    break
        if path is None and last is not None:
            end = _trial(prob, p3, target, 1.0, last.x)
    fb = _Fallback(cold, path, total, fail_st, end)
    if cache is not None and key is not None:
        cache[key] = fb
    return fb


def _solve_case(prob, p3, target, x0, tol_f, tol_m, max_iter, homotopy, cache=None,
                key=None) -> CaseResult:
    warm = x0 is not None
    if warm:
        out = _newton(prob, p3, target, x0, 1.0, tol_f, tol_m, max_iter)
        if out.status == Status.OK:
            return _case(out, ST_OK, out.iterations, False)
        # the warm start's branch may have ended (a fold): try the straight start
        fb = _fallback(prob, p3, target, tol_f, tol_m, max_iter, homotopy, cache, key)
        total = out.iterations + fb.cold.iterations
        if fb.cold.status == Status.OK:
            return _case(fb.cold, ST_OK, total, False)
    else:
        fb = _fallback(prob, p3, target, tol_f, tol_m, max_iter, homotopy, cache, key)
        out = fb.cold
        total = out.iterations
    if out.status == Status.OK or not homotopy:
        return _case(out, out.status, total, False)
    total += fb.iterations
    if fb.path is not None:
        return _case(fb.path, ST_OK, total, True)
    # the path stopped where the section balloons: say so rather than "not converged"
    fail_st = out.status if fb.fail_status is None else fb.fail_status
    st = int(Status.NO_STRETCH_ROOT) if Status.NO_STRETCH_ROOT in (out.status, fail_st) else int(Status.NOT_CONVERGED)
    # report the residual of the full problem (a = 1), at the better of the two ends
    best = out
    tr = fb.end
    if tr is not None and (not np.all(np.isfinite(out.residual)) or
                           tr.f < float((prob.res_scale * out.residual) @ (prob.res_scale * out.residual))):
        best = NewtonResult(tr.x, st, 0, tr.residual, tr.contact, tr.frame, tr.wrench)
    return _case(best, st, total, True)


def solve(robot: RobotConfig, pressures: ArrayLike, tip_wrench: ArrayLike | None = None, *,
          contact_law: ContactLaw | None = None, x0: ArrayLike | None = None, warm_start: bool = True,
          rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
          tol_force: float = 1e-10, tol_moment: float = 1e-11, max_iter: int = 30,
          homotopy: bool = True, throw: bool = False,
          fallback_cache: dict | None = None) -> ShootResult:
    """Solve the boundary-value problem: which base reading balances this tip load?

    Parameters
    ----------
    robot : RobotConfig
    pressures : (3,) or (N, 3)
        Gauge pressures of chamber pairs 1–3 [Pa].
    tip_wrench : (6,) or (N, 6), optional
        Tip load [F_t (N), M_t (N·m)], base frame, moment about the contact point.
        Exactly one of ``tip_wrench`` and ``contact_law`` is given.
    contact_law : callable, optional
        ``law(contact (3,), tip_frame (3, 3)) -> (6,)``: the tip load as a function of
        the contact point and the tip frame (base frame), e.g. tissue contact.
    x0 : (6,) or (N, 6), optional
        Starting base reading. Default: the straight appendage carrying the load.
    warm_start : bool
        Start each case from the previous case's solution (when x0 is not given).
    rtol, atol : float
        Tolerances of the forward integration; keep them equal to those of the
        estimator that will re-integrate the solution.
    tol_force, tol_moment : float
        Convergence: every component of the residual below these [N], [N·m].
    max_iter : int
        Newton iterations per solve.
    homotopy : bool
        Fall back to continuation in load and pressure when Newton fails.
    throw : bool
        Raise :class:`ShootingError` when a case does not converge.
    fallback_cache : dict, optional
        Keeps each case's cold start and homotopy, which do not depend on the warm
        start, keyed by the robot, the settings, the pressures and the contact law's
        ``cache_key`` (bytes; a law without one is not cached). A later solve of the same
        case whose warm start fails again (time sub-steps that return to the same
        sample) reuses them: the same result, without repeating the fallback. Pass the
        same dict to the solves of one run; it is filled as they go.

    Returns
    -------
    ShootResult
        Arrays with the sample axis first for N cases; for a single case (``pressures``
        (3,), ``tip_wrench`` (6,) or ``contact_law``, ``x0`` (6,) or None) the sample
        axis is dropped: ``converged`` is a ``bool``, ``residual`` a ``float``,
        ``status`` a :class:`Status`, ``base_wrench`` (6,), ``tip_frame`` (3, 3).

    Examples
    --------
    >>> from palpate import load_robot, solve
    >>> res = solve(load_robot("stiff-flop"), [0.0, 0.0, 0.0], [0, 0, -0.1, 0, 0, 0])
    >>> res.converged, res.base_wrench.shape
    (True, (6,))
    """
    check_tolerances(rtol, atol)
    check_solver_settings(tol_force, tol_moment, max_iter)
    single = (np.ndim(pressures) == 1 and (tip_wrench is None or np.ndim(tip_wrench) == 1)
              and (x0 is None or np.ndim(x0) == 1))
    if (tip_wrench is None) == (contact_law is None):
        raise ValueError("give exactly one of tip_wrench and contact_law")
    Pr = as_samples("pressures", pressures, 3)
    n = Pr.shape[0]
    if tip_wrench is not None:
        T = as_samples("tip_wrench", tip_wrench, 6)
        if T.shape[0] == 1 and n > 1:
            T = np.repeat(T, n, axis=0)
        if n == 1 and T.shape[0] > 1:
            Pr = np.repeat(Pr, T.shape[0], axis=0)
            n = T.shape[0]
        if T.shape[0] != n:
            raise ValueError(f"tip_wrench has {T.shape[0]} cases but pressures has {n}")
    X0 = None if x0 is None else as_samples("x0", x0, 6)
    if X0 is not None and X0.shape[0] not in (1, n):
        raise ValueError(f"x0 has {X0.shape[0]} rows; expected 1 or {n}")
    prob = _Problem(robot, float(rtol), float(atol))
    prob.tol_f, prob.tol_m = float(tol_force), float(tol_moment)
    prev = None
    law_target = None if contact_law is None else _law_target(contact_law)
    law_key = getattr(contact_law, "cache_key", None) if contact_law is not None else None
    base_key = None
    if fallback_cache is not None and (tip_wrench is not None or law_key is not None):
        base_key = (prob.P.tobytes(), float(rtol), float(atol), float(tol_force),
                    float(tol_moment), int(max_iter), bool(homotopy), law_key)

    def one(i, start):
        """Case i: (status, iterations, homotopy used, residual (6,), scaled residual,
        x, contact, frame, tip load), or None for a bad input."""
        if tip_wrench is not None:
            target = _fixed_target(T[i])
            bad = not np.all(np.isfinite(T[i]))
        else:
            target = law_target
            bad = False
        if bad or not np.all(np.isfinite(Pr[i])):
            return None
        # an absurd load (say 1e300 N) overflows the squared residual to inf; that is
        # handled (the case fails with a status), so numpy's warning would only be noise
        key = None if base_key is None else (base_key, Pr[i].tobytes(),
                                             None if tip_wrench is None else T[i].tobytes())
        with np.errstate(over="ignore", invalid="ignore"):
            x, st, its, r, c, R, w, used_h = _solve_case(prob, Pr[i], target, start, tol_force,
                                                          tol_moment, max_iter, homotopy,
                                                          fallback_cache, key)
        return st, its, used_h, r, prob.scaled(r), x, c, R, w

    if single and n == 1:  # one case: no batch arrays (the twin solves one sample at a time)
        got = one(0, None if X0 is None else X0[0])
        if got is None:
            res = ShootResult(np.full(6, np.nan), np.full(3, np.nan), np.full((3, 3), np.nan),
                              np.full(6, np.nan), False, np.nan, np.full(6, np.nan), 0, False,
                              Status.BAD_INPUT)
        else:
            st, its, used_h, r, sc, x, c, R, w = got
            ok = st == 0
            nan = np.nan
            # copies: a cached fallback's arrays are shared by the solves that reuse it
            res = ShootResult(x.copy() if ok else np.full(6, nan), c.copy() if ok else np.full(3, nan),
                              R.copy() if ok else np.full((3, 3), nan),
                              w.copy() if ok else np.full(6, nan), ok, sc, r.copy(), int(its),
                              bool(used_h), Status(int(st)))
        if throw and not res.converged:
            raise ShootingError(f"1 of 1 cases did not converge (first: case 0, "
                                f"{Status.describe(res.status)}, residual {res.residual:.3g})")
        return res
    out = dict(base_wrench=np.full((n, 6), np.nan), contact=np.full((n, 3), np.nan),
               tip_frame=np.full((n, 3, 3), np.nan), tip_wrench=np.full((n, 6), np.nan),
               converged=np.zeros(n, bool), residual=np.full(n, np.nan),
               residual_wrench=np.full((n, 6), np.nan), iterations=np.zeros(n, np.int64),
               homotopy=np.zeros(n, bool), status=np.zeros(n, np.int8))
    for i in range(n):
        start = X0[min(i, X0.shape[0] - 1)] if X0 is not None else (prev if warm_start else None)
        got = one(i, start)
        if got is None:
            out["status"][i] = Status.BAD_INPUT
            continue
        st, its, used_h, r, sc, x, c, R, w = got
        out["status"][i] = st
        out["iterations"][i] = its
        out["homotopy"][i] = used_h
        out["residual_wrench"][i] = r
        out["residual"][i] = sc
        if st == 0:
            out["converged"][i] = True
            out["base_wrench"][i] = x
            out["contact"][i] = c
            out["tip_frame"][i] = R
            out["tip_wrench"][i] = w
            prev = x
    res = ShootResult(**out)
    if throw and not np.all(res.converged):
        bad = np.flatnonzero(~res.converged)
        raise ShootingError(
            f"{len(bad)} of {n} cases did not converge (first: case {bad[0]}, "
            f"{Status.describe(res.status[bad[0]])}, residual {res.residual[bad[0]]:.3g})")
    return res.case(0) if single else res
