"""Per-sample uncertainty of the estimate: linearised propagation of the input noise.

The forward map ``f: x = [F_b, M_b, p1, p2, p3] (9,) -> y = [c, F_t, M_t] (9,)`` is
linearised at each sample, ``Cov(y) = J Σ Jᵀ`` with ``J = ∂y/∂x`` and ``Σ`` the input
covariance of :class:`palpate.noise.NoiseConfig` (docs/uncertainty.md).

**Jacobian.** Forward differences, in compiled code, of the forward kernel *on the
frozen mesh* of the sample's adaptive solve (the accepted steps are recorded and
replayed without error control), so that ``J`` is the derivative of a smooth map and
not of the step-size controller — the same device as the shooting Jacobian
(docs/numerics.md). The step ``δ_i = FD_REL · X_i`` balances the truncation error
``δ/2·|f''| ~ δ/X · |f'|`` against the evaluation noise ``2 ε_f |f| / δ``; ``ε_f`` is
the 1e-12 relative tolerance of the stretch solve (docs/model.md §4), far above rounding,
so ``δ/X = 2 √ε_f = 2e-6`` and both errors are ~1e-6 relative. ``X_i`` is the scale
over which the map bends: 1 N for forces, 1 N · L for moments (L the straight length),
1e4 Pa for pressures (ballooning sets in at ~5e4 Pa).

**Nonlinearity check.** One more evaluation at ``x + d``, ``d = 2 Σ^{1/2} v`` a
2-σ input excursion along the direction ``v`` that moves the σ-scaled outputs most
(power iteration on ``(W J L)ᵀ (W J L)``, ``L Lᵀ = Σ``, ``W = diag(1/σ_y)``). The
linearisation error there, ``max_j |f_j(x+d) - f_j(x) - (J d)_j| / σ_j``, is the
sample's ``nonlinearity``: the second-order term at a 2-σ excursion in units of the
output σ. Above :data:`NONLINEAR_LIMIT` the sample is flagged: its σ and its
Gaussian coverage should not be trusted (near ballooning, large loads).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import RobotConfig
from ..io.columns import CONTACT_COLUMNS, STD_COLUMNS, TIP_LOAD_COLUMNS
from ..noise import NoiseConfig
from ._jit import kernel
from .forward import DEFAULT_ATOL, DEFAULT_RTOL, WORK_SIZE, forward_sample
from .integrators import mesh_step
from .model import base_state, orthonormalize_frame, pressure_terms, tip_outputs
from .params import breakpoints, pack_params
from .state import ST_NON_FINITE
from .stretch import LAM_WORK, prepare_stretch
from .validate import batch_inputs, check_tolerances

__all__ = ["OUTPUT_NAMES", "STD_COLUMNS", "UncertaintyFlag", "Uncertainty", "estimate_uncertainty",
           "NONLINEAR_LIMIT", "FD_REL", "jacobian_batch"]

#: the 9 outputs, in the order of every output covariance
OUTPUT_NAMES = (*CONTACT_COLUMNS, *TIP_LOAD_COLUMNS)
#: forward-difference step relative to the input's bending scale (see the module docstring)
FD_REL = 2e-6
#: a sample is flagged when the linearisation error at a 2-σ excursion exceeds this
#: fraction of an output σ
NONLINEAR_LIMIT = 0.2
_MESH_MAX = 4096
_PRESSURE_SCALE = 1e4


class UncertaintyFlag:
    """Per-sample uncertainty flag codes (the ``uncertainty_flag`` column)."""

    OK = 0
    #: the linearisation error at a 2-σ excursion exceeds NONLINEAR_LIMIT σ
    NONLINEAR = 1
    #: the estimate itself failed (see status), or a perturbed solve failed: no σ
    FAILED = 2

    NAMES = {0: "ok", 1: "nonlinear", 2: "failed"}


@kernel
def _replay(P, chambered, p3, wb, mesh_h, mesh_seg, nsteps, lam_io, lam_cert, K, y, ytmp, ynew, out):
    """Forward map on a recorded mesh: out (9,) = [c, F_t, M_t]. Returns a status.

    ``lam_cert`` (LAM_WORK,): a stretch certification to reuse (docs/numerics.md), or an
    empty array to make a fresh one. The nominal's holds for the FD perturbations: they
    move |n(0)| by 2e-6 N, inside its 1 % margin, and the pressure sum by 0.04 Pa, which
    shifts the bracket's roots by ~1e-6 relative, far inside the margin.
    """
    pk = np.empty(3)
    pressure_terms(P, p3, pk)
    base_state(P, wb, y)
    if lam_cert.shape[0] > 0:
        for k in range(lam_cert.shape[0]):
            lam_io[k] = lam_cert[k]
    else:
        prepare_stretch(P, pk, y[12:15], lam_io)
    have = False
    prev = -1
    for k in range(nsteps):
        seg = mesh_seg[k]
        if seg != prev:
            # a new piece: the right-hand side jumps, f(y) must be evaluated afresh
            have = False
            prev = seg
        st = mesh_step(P, chambered, pk, y, mesh_h[k], seg, K, have, lam_io, ytmp, ynew)
        if st != 0:
            return st
        for i in range(18):
            y[i] = ynew[i]
            K[0, i] = K[6, i]
        have = seg >= 0  # a DP step leaves f(ynew) in K[6] (a one-step RK4 cap does not)
    for i in range(18):
        if not np.isfinite(y[i]):
            return ST_NON_FINITE
    orthonormalize_frame(y)
    tip_outputs(P, y, out[0:3], out[3:9])
    return 0


@kernel
def jacobian_batch(P, bp, chambered, out_index, pressures, wrenches, rtol, atol, steps, L, merge,
                   values, jac, nonlin, status, jstatus):
    """Estimate, Jacobian and nonlinearity check for N samples (serial, compiled).

    pressures (N,3), wrenches (N,6), steps (9,) FD steps, L (9,9) a square root of the
    input covariance (L Lᵀ = Σ), merge (bool: differentiate on the accepted mesh with
    pairs of steps merged) in; values (N,9) = [c, F_t, M_t], jac (N,9,9) = ∂values/∂[F_b, M_b, p], nonlin (N,),
    status (N,) of the estimate, jstatus (N,) of the perturbed solves (0 = ok) out.
    """
    n = pressures.shape[0]
    mesh_h = np.empty(_MESH_MAX)
    mesh_seg = np.empty(_MESH_MAX, dtype=np.int64)
    counters = np.zeros(3, dtype=np.int64)
    shape = np.empty((0, 3))
    y = np.empty(18)
    ytmp = np.empty(18)
    ynew = np.empty(18)
    K = np.empty((7, 18))
    lam_io = np.empty(LAM_WORK)
    lam_nom = np.empty(LAM_WORK)
    no_cert = np.empty(0)
    pk0 = np.empty(3)
    jm_h = np.empty(_MESH_MAX)
    jm_seg = np.empty(_MESH_MAX, dtype=np.int64)
    f0 = np.empty(9)
    frame = np.empty(9)
    x = np.empty(9)
    xp = np.empty(9)
    fp = np.empty(9)
    A = np.empty((9, 9))
    v = np.empty(9)
    w = np.empty(9)
    d = np.empty(9)
    work = np.empty(WORK_SIZE)
    for s in range(n):
        st = forward_sample(P, bp, chambered, out_index, pressures[s], wrenches[s], rtol, atol,
                            values[s, 0:3], values[s, 3:9], frame, shape, mesh_h, mesh_seg,
                            counters, y, work)
        status[s] = st
        nonlin[s] = np.nan
        if st != 0:
            values[s, :] = np.nan
            jac[s, :, :] = np.nan
            jstatus[s] = st
            continue
        nst = counters[0]
        # the nominal's stretch certification, reused by the nine small FD perturbations
        pressure_terms(P, pressures[s], pk0)
        base_state(P, wrenches[s], y)
        prepare_stretch(P, pk0, y[12:15], lam_nom)
        for i in range(6):
            x[i] = wrenches[s, i]
        for i in range(3):
            x[6 + i] = pressures[s, i]
        js = 1
        for attempt in range(2):
            # the Jacobian mesh: pairs of accepted steps merged (attempt 0, if asked), else
            # the accepted steps themselves
            nc = 0
            k = 0
            while k < nst:
                if merge and attempt == 0 and k + 1 < nst and mesh_seg[k + 1] == mesh_seg[k]:
                    jm_h[nc] = mesh_h[k] + mesh_h[k + 1]
                    k += 2
                else:
                    jm_h[nc] = mesh_h[k]
                    k += 1
                jm_seg[nc] = mesh_seg[k - 1]
                nc += 1
            # the FD base point on the same mesh as the perturbed points
            js = _replay(P, chambered, x[6:9], x[0:6], jm_h, jm_seg, nc, lam_io, lam_nom, K, y,
                         ytmp, ynew, f0)
            if js != 0:
                continue
            for i in range(9):
                for k in range(9):
                    xp[k] = x[k]
                xp[i] += steps[i]
                js = _replay(P, chambered, xp[6:9], xp[0:6], jm_h, jm_seg, nc, lam_io, lam_nom, K, y,
                             ytmp, ynew, fp)
                if js != 0:
                    break
                for j in range(9):
                    jac[s, j, i] = (fp[j] - f0[j]) / steps[i]
            if js == 0:
                break
        jstatus[s] = js
        if js != 0:
            jac[s, :, :] = np.nan
            continue
        # whitened sensitivity A = W J L, W = diag(1/σ_y)
        for j in range(9):
            for k in range(9):
                acc = 0.0
                for m in range(9):
                    acc += jac[s, j, m] * L[m, k]
                A[j, k] = acc
        for j in range(9):
            sj = 0.0
            for k in range(9):
                sj += A[j, k] * A[j, k]
            sj = np.sqrt(sj)
            for k in range(9):
                A[j, k] = A[j, k] / sj if sj > 0 else 0.0
        # dominant right singular vector of A by power iteration on AᵀA
        for k in range(9):
            v[k] = 1.0
        nv = 0.0
        for _ in range(30):
            for j in range(9):
                acc = 0.0
                for k in range(9):
                    acc += A[j, k] * v[k]
                w[j] = acc
            nv = 0.0
            for k in range(9):
                acc = 0.0
                for j in range(9):
                    acc += A[j, k] * w[j]
                v[k] = acc
                nv += acc * acc
            nv = np.sqrt(nv)
            if not nv > 0:
                break
            for k in range(9):
                v[k] /= nv
        if not nv > 0:
            nonlin[s] = 0.0
            continue
        for k in range(9):
            acc = 0.0
            for m in range(9):
                acc += L[k, m] * v[m]
            d[k] = 2.0 * acc
        for k in range(9):
            xp[k] = x[k] + d[k]
        js = _replay(P, chambered, xp[6:9], xp[0:6], jm_h, jm_seg, nc, lam_io, no_cert, K, y,
                     ytmp, ynew, fp)
        if js != 0:
            # a 2-σ excursion leaves the admissible stretch: as nonlinear as it gets
            nonlin[s] = np.inf
            continue
        worst = 0.0
        for j in range(9):
            lin = 0.0
            sj = 0.0
            for k in range(9):
                lin += jac[s, j, k] * d[k]
            for k in range(9):
                acc = 0.0
                for m in range(9):
                    acc += jac[s, j, m] * L[m, k]
                sj += acc * acc
            sj = np.sqrt(sj)
            if sj > 0:
                e = abs(fp[j] - f0[j] - lin) / sj
                if e > worst:
                    worst = e
        nonlin[s] = worst


def fd_steps(robot: RobotConfig) -> np.ndarray:
    """(9,) forward-difference steps [N, N·m, Pa]: ``FD_REL`` times each input's bending scale."""
    L = robot.straight_length if robot.straight_length > 0 else 1.0
    return FD_REL * np.array([1.0, 1.0, 1.0, L, L, L, _PRESSURE_SCALE, _PRESSURE_SCALE, _PRESSURE_SCALE])


@dataclass(frozen=True)
class Uncertainty:
    """Per-sample uncertainty of an estimate (:func:`estimate_uncertainty`). Base frame, SI.

    Outputs are ordered as :data:`OUTPUT_NAMES` = ``[px, py, pz, fx, fy, fz, mx, my, mz]``
    (contact point [m], tip force [N], tip moment about the contact point [N·m]);
    inputs as :data:`palpate.noise.INPUT_NAMES` = ``[F_b (N), M_b (N·m), p (Pa)]``.

    Attributes
    ----------
    values : (N, 9) the estimate [c, F_t, M_t] (the same numbers as :func:`estimate`)
    jacobian : (N, 9, 9) ∂values/∂inputs
    cov : (N, 9, 9) total output covariance, white plus bias: J (Σ_w + Σ_b) Jᵀ
    cov_white : (N, 9, 9) the part from the per-sample (white) input noise, J Σ_w Jᵀ
    std : (N, 9) sqrt(diag(cov)), NaN for failed samples
    nonlinearity : (N,) linearisation error at a 2-σ excursion in output σ (inf when the
        excursion fails to solve)
    flag : (N,) :class:`UncertaintyFlag` codes
    status : (N,) :class:`palpate.rod.Status` of the estimate
    """

    values: np.ndarray
    jacobian: np.ndarray
    cov: np.ndarray
    cov_white: np.ndarray
    std: np.ndarray
    nonlinearity: np.ndarray
    flag: np.ndarray
    status: np.ndarray


def sqrt_cov(S: np.ndarray) -> np.ndarray:
    """A square root L (L Lᵀ = S) of a symmetric positive semi-definite (9, 9) matrix."""
    lam, V = np.linalg.eigh(S)
    return np.ascontiguousarray(V * np.sqrt(np.maximum(lam, 0.0)))


def propagate(jacobian: np.ndarray, input_cov: np.ndarray) -> np.ndarray:
    """J Σ Jᵀ for a batch: jacobian (N, 9, 9), input_cov (9, 9) -> (N, 9, 9)."""
    return np.einsum("nij,jk,nlk->nil", jacobian, input_cov, jacobian)


def estimate_uncertainty(robot: RobotConfig, base_wrench, pressures, noise: NoiseConfig | None = None, *,
                         rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                         include_bias: bool = True, merge_steps: bool = True,
                         include_model: bool = True) -> Uncertainty:
    """Estimate with per-sample covariance by linearised propagation of the input noise.

    Parameters
    ----------
    robot : RobotConfig
    base_wrench : (N, 6) or (6,) base reading [N, N·m], base frame, about the sensor origin
    pressures : (N, 3) or (3,) pair pressures [Pa]
    noise : the input noise model; default ``robot.noise`` (the robot's ``[noise]`` table)
    rtol, atol : tolerances of the adaptive integration (as :func:`estimate`)
    include_bias : put the per-recording offsets into ``cov`` and ``std`` (default);
        ``cov_white`` never has them
    include_model : add the ``[noise]`` model-error term (``model_position_cov``,
        ``model_tip_force_cov``) to ``cov`` and ``std`` (default; zero when absent);
        ``cov_white`` never has it
    merge_steps : differentiate on the accepted mesh with pairs of steps merged (default;
        ~40 % cheaper, the Jacobian then carries a ~1e-4 relative discretisation error,
        irrelevant for a σ), or on the accepted mesh itself

    Returns
    -------
    Uncertainty

    Raises
    ------
    ValueError
        No noise model (neither ``noise`` nor ``robot.noise``), or bad array shapes.
    """
    noise = noise if noise is not None else robot.noise
    if noise is None:
        raise ValueError("no noise model: give noise= or a robot config with a [noise] table")
    check_tolerances(rtol, atol)
    W, Pr = batch_inputs(base_wrench, pressures)
    P = pack_params(robot)
    bp, chambered, out_index = breakpoints(P, None)
    n = W.shape[0]
    Sw = noise.white_covariance()
    Sb = noise.bias_covariance()
    S = Sw + Sb if include_bias else Sw
    values = np.empty((n, 9))
    jac = np.empty((n, 9, 9))
    nonlin = np.empty(n)
    status = np.empty(n, dtype=np.int8)
    jstatus = np.empty(n, dtype=np.int8)
    jacobian_batch(P, bp, chambered, out_index, Pr, W, float(rtol), float(atol), fd_steps(robot),
                   sqrt_cov(S), bool(merge_steps), values, jac, nonlin, status, jstatus)
    cov = propagate(jac, S)
    cov_w = propagate(jac, Sw)
    if include_model:
        cov = cov + noise.model_covariance()  # the calibration's model error (docs/uncertainty.md)
    std = np.sqrt(np.maximum(np.einsum("nii->ni", cov), 0.0))
    flag = np.where(nonlin > NONLINEAR_LIMIT, UncertaintyFlag.NONLINEAR, UncertaintyFlag.OK)
    flag = np.where((status != 0) | (jstatus != 0), UncertaintyFlag.FAILED, flag).astype(np.int8)
    return Uncertainty(values, jac, cov, cov_w, std, nonlin, flag, status)
