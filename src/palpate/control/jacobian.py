"""The controller's model: the estimate and the Jacobian of (contact point, normal force)
with respect to the chamber pressures, from one base reading (docs/control.md §3).

The forward problem (docs/model.md §8) maps the base reading ``b`` (6) and the
pressures ``p`` (3) to the contact point ``c`` (3) and the tip load ``w`` (6). At the
operating point the controller has (the measured ``b`` and ``p``), its derivatives
``Φ = ∂(c, w)/∂(b, p)`` (9 × 9) are taken by forward differences on the frozen
integration mesh of the nominal adaptive solve (as the shooting's Newton does: the
derivative of a smooth map, not of the step-size control). When the pressures change
the base reading is free (the sensor reads whatever balances the appendage), and the
tissue closes the loop with its linearised law ``dw = L dc``:

    dF = -k a (ν·dc),   dM = r × dF,   a = ν + μ ŝ

with ``ν`` the unit normal into the tissue, ``k`` its local normal stiffness, ``μ ŝ``
the friction (coefficient times the unit slip direction of the probe) and ``r`` the
lever from ``c`` to where the force acts (``o - c`` for a sphere, -r_s d3). Then

    (Φ_wb - L Φ_cb) db = (L Φ_cp - Φ_wp) dp,    dc = Φ_cb db + Φ_cp dp,    dF_n = k ν·dc

gives ``G = ∂(c, F_n)/∂p`` (4 × 3). In free air ``k = 0`` and the tip load stays zero.
Every step is one compiled kernel (:func:`contact_jacobian_kernel`) over arrays; the
Python class only holds the packed robot and the work arrays.
"""

from __future__ import annotations

import numpy as np

from ..config import RobotConfig
from ..rod._jit import kernel
from ..rod.forward import WORK_SIZE, forward_sample
from ..rod.integrators import integrate_mesh
from ..rod.model import base_state, orthonormalize_frame, pressure_terms, tip_outputs
from ..rod.params import breakpoints, pack_params
from ..rod.state import ST_OK
from ..rod.stretch import LAM_WORK, prepare_stretch
from ..rod.tolerances import DEFAULT_ATOL, DEFAULT_RTOL

__all__ = ["ContactModel", "contact_jacobian_kernel", "forward_jacobian_kernel",
           "condense_kernel", "FD_STEPS"]

#: forward-difference steps on (F_b [N] ×3, M_b [N·m] ×3, p [Pa] ×3): on the frozen mesh
#: the map is smooth, so the error is the step's O(h) term, ~1e-6 relative
FD_STEPS = np.array([1e-5, 1e-5, 1e-5, 1e-7, 1e-7, 1e-7, 1.0, 1.0, 1.0])
_MESH_MAX = 4096


@kernel
def forward_jacobian_kernel(P, bp, ch, oi, p3, wb, rtol, atol, steps, mesh_h, mesh_seg,
                            counters, y, work, contact, wrench, frame, Jc, Jw):
    """Estimate at (wb, p3) and its Jacobian w.r.t. (wb, p3).

    Parameters
    ----------
    P, bp, ch, oi : the packed robot and its pieces (:func:`palpate.rod.params.breakpoints`)
    p3 : (3,) pressures [Pa];  wb : (6,) base reading [N, N·m], base frame
    rtol, atol : the estimator's tolerances
    steps : (9,) difference steps (:data:`FD_STEPS`)
    mesh_h, mesh_seg : (MAX,) work: the recorded step sequence
    counters : (3,) int64; y : (18,); work : (WORK_SIZE,) work arrays
    contact (3,), wrench (6,), frame (9,) : out, the estimate (the estimator's adaptive
        kernel, bit for bit :class:`palpate.rod.Estimator`'s numbers)
    Jc (3, 9), Jw (6, 9) : out, ∂c/∂(wb, p3) [m/N, m/(N·m), m/Pa] and ∂w/∂(wb, p3)

    Returns
    -------
    int : the :class:`palpate.rod.Status` code of the estimate (0 = ok)
    """
    shape = np.empty((0, 3))
    st = forward_sample(P, bp, ch, oi, p3, wb, rtol, atol, contact, wrench, frame, shape,
                        mesh_h, mesh_seg, counters, y, work)
    if st != ST_OK:
        return st
    nsteps = counters[0]
    pk = np.empty(3)
    lam = np.empty(LAM_WORK)
    K = np.empty((7, 18))
    ytmp = np.empty(18)
    ynew = np.empty(18)
    wbk = np.empty(6)
    pp = np.empty(3)
    c_k = np.empty((10, 3))
    w_k = np.empty((10, 6))
    for k in range(10):  # row 0: the nominal on the frozen mesh, row k: input k-1 moved
        for j in range(6):
            wbk[j] = wb[j]
        for j in range(3):
            pp[j] = p3[j]
        if 1 <= k <= 6:
            wbk[k - 1] += steps[k - 1]
        elif k >= 7:
            pp[k - 7] += steps[k - 1]
        pressure_terms(P, pp, pk)
        base_state(P, wbk, y)
        prepare_stretch(P, pk, y[12:15], lam)
        s = integrate_mesh(P, ch, pk, y, mesh_h, mesh_seg, nsteps, lam, K, ytmp, ynew)
        if s != ST_OK:
            return s
        orthonormalize_frame(y)
        tip_outputs(P, y, c_k[k], w_k[k])
    for k in range(9):
        for i in range(3):
            Jc[i, k] = (c_k[k + 1, i] - c_k[0, i]) / steps[k]
        for i in range(6):
            Jw[i, k] = (w_k[k + 1, i] - w_k[0, i]) / steps[k]
    return ST_OK


@kernel
def _solve_small(A, B):
    """Solve A X = B in place (B overwritten with X); Gaussian elimination with partial
    pivoting (A (n, n) overwritten). Returns False when A is singular."""
    n = A.shape[0]
    m = B.shape[1]
    for col in range(n):
        piv = col
        big = abs(A[col, col])
        for r in range(col + 1, n):
            if abs(A[r, col]) > big:
                big = abs(A[r, col])
                piv = r
        if not big > 0.0:
            return False
        if piv != col:
            for j in range(n):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
            for j in range(m):
                B[col, j], B[piv, j] = B[piv, j], B[col, j]
        for r in range(col + 1, n):
            f = A[r, col] / A[col, col]
            if f != 0.0:
                for j in range(col, n):
                    A[r, j] -= f * A[col, j]
                for j in range(m):
                    B[r, j] -= f * B[col, j]
    for col in range(n - 1, -1, -1):
        for j in range(m):
            acc = B[col, j]
            for k in range(col + 1, n):
                acc -= A[col, k] * B[k, j]
            B[col, j] = acc / A[col, col]
    return True


@kernel
def condense_kernel(Jc, Jw, k_n, nu, fric, lever, G):
    """``G = ∂(c, F_n)/∂p`` (4, 3) from the forward Jacobians and the tissue's linear law.

    Jc (3, 9), Jw (6, 9) : :func:`forward_jacobian_kernel`'s output
    k_n : local normal stiffness of the tissue [N/m] (0: free air)
    nu : (3,) unit normal into the tissue (base frame; +z for a level surface below)
    fric : (3,) friction vector μ ŝ (0 without friction)
    lever : (3,) from the contact point to where the tissue's force acts [m]
    Returns False when the condensed system is singular.
    """
    # L (6, 3): dF = -k a nu^T dc, dM = lever x dF
    L = np.zeros((6, 3))
    a0, a1, a2 = nu[0] + fric[0], nu[1] + fric[1], nu[2] + fric[2]
    for j in range(3):
        f0, f1, f2 = -k_n * a0 * nu[j], -k_n * a1 * nu[j], -k_n * a2 * nu[j]
        L[0, j], L[1, j], L[2, j] = f0, f1, f2
        L[3, j] = lever[1] * f2 - lever[2] * f1
        L[4, j] = lever[2] * f0 - lever[0] * f2
        L[5, j] = lever[0] * f1 - lever[1] * f0
    A = np.empty((6, 6))
    B = np.empty((6, 3))
    for i in range(6):
        for j in range(6):
            acc = Jw[i, j]
            for q in range(3):
                acc -= L[i, q] * Jc[q, j]
            A[i, j] = acc
        for j in range(3):
            acc = -Jw[i, 6 + j]
            for q in range(3):
                acc += L[i, q] * Jc[q, 6 + j]
            B[i, j] = acc
    if not _solve_small(A, B):
        return False
    for i in range(3):  # dc = Jc_b db + Jc_p dp, db = B dp
        for j in range(3):
            acc = Jc[i, 6 + j]
            for q in range(6):
                acc += Jc[i, q] * B[q, j]
            G[i, j] = acc
    for j in range(3):
        G[3, j] = k_n * (nu[0] * G[0, j] + nu[1] * G[1, j] + nu[2] * G[2, j])
    return True


@kernel
def contact_jacobian_kernel(P, bp, ch, oi, p3, wb, rtol, atol, steps, mesh_h, mesh_seg,
                            counters, y, work, contact, wrench, frame, Jc, Jw,
                            k_n, nu, fric, lever, G):
    """:func:`forward_jacobian_kernel` then :func:`condense_kernel`, in one call.

    Returns the estimate's status, or -1 when the condensed system is singular.
    """
    st = forward_jacobian_kernel(P, bp, ch, oi, p3, wb, rtol, atol, steps, mesh_h, mesh_seg,
                                 counters, y, work, contact, wrench, frame, Jc, Jw)
    if st != ST_OK:
        return st
    if not condense_kernel(Jc, Jw, k_n, nu, fric, lever, G):
        return -1
    return ST_OK


class ContactModel:
    """The controller's estimate plus ``∂(c, F_n)/∂p`` at one sample (the arrays are reused).

    After :meth:`update` the attributes hold the estimate :attr:`contact` (3,) [m],
    :attr:`tip_wrench` (6,) [N, N·m, about c], :attr:`tip_frame` (3, 3) (base frame),
    and :attr:`G` (4, 3): rows ∂c_x, ∂c_y, ∂c_z [m/Pa] and ∂F_n [N/Pa] w.r.t. the three
    pair pressures. The next call overwrites them.

    Parameters
    ----------
    robot : the robot config the estimator uses
    rtol, atol : the estimator's tolerances (default: :class:`palpate.rod.Estimator`'s)
    """

    def __init__(self, robot: RobotConfig, *, rtol: float = DEFAULT_RTOL,
                 atol: float = DEFAULT_ATOL):
        self.P = pack_params(robot)
        self.bp, self.ch, self.oi = breakpoints(self.P)
        self.rtol, self.atol = float(rtol), float(atol)
        self.mesh_h = np.empty(_MESH_MAX)
        self.mesh_seg = np.empty(_MESH_MAX, dtype=np.int64)
        self.counters = np.zeros(3, dtype=np.int64)
        self.y = np.empty(18)
        self.work = np.empty(WORK_SIZE)
        self.contact = np.empty(3)
        self.tip_wrench = np.empty(6)
        self._frame = np.empty(9)
        self.tip_frame = self._frame.reshape(3, 3)
        self.Jc = np.empty((3, 9))
        self.Jw = np.empty((6, 9))
        self.G = np.empty((4, 3))
        self._p = np.empty(3)
        self._b = np.empty(6)

    def update(self, pressures, base_wrench, k_n: float, nu, fric, lever) -> int:
        """Estimate at (base_wrench (6,), pressures (3,) [Pa]) and its Jacobian for a tissue
        of normal stiffness ``k_n`` [N/m], normal ``nu`` (3,), friction ``fric`` (3,) and
        ``lever`` (3,) [m]. Returns the status (0 ok; -1: singular model)."""
        self._p[:] = pressures
        self._b[:] = base_wrench
        return int(contact_jacobian_kernel(
            self.P, self.bp, self.ch, self.oi, self._p, self._b, self.rtol, self.atol, FD_STEPS,
            self.mesh_h, self.mesh_seg, self.counters, self.y, self.work, self.contact,
            self.tip_wrench, self._frame, self.Jc, self.Jw, float(k_n), nu, fric, lever, self.G))


@kernel
def dls_step_kernel(G, row_scale, col_scale, damping, r_ff, r_fb, dp_ff, dp_fb):
    """Damped least-squares steps ``dp = G⁺ r`` for two right-hand sides (docs/control.md §4).

    G (3, 3) rows of ∂y/∂p; rows scaled by ``1/row_scale`` (3,), columns by ``col_scale``
    [Pa]; ``G⁺ = V diag(σ/(σ² + (damping σ_max)²)) Uᵀ`` of the scaled matrix. r_ff, r_fb
    (3,) in the rows' units; dp_ff, dp_fb (3,) out [Pa].
    """
    Gs = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Gs[i, j] = G[i, j] * col_scale / row_scale[i]
    U, sv, Vt = np.linalg.svd(Gs)
    lam = (damping * sv[0]) ** 2
    for j in range(3):
        dp_ff[j] = 0.0
        dp_fb[j] = 0.0
    for k in range(3):
        w = sv[k] / (sv[k] * sv[k] + lam) if sv[k] > 0.0 else 0.0
        a = 0.0
        b = 0.0
        for i in range(3):
            a += U[i, k] * r_ff[i] / row_scale[i]
            b += U[i, k] * r_fb[i] / row_scale[i]
        for j in range(3):
            dp_ff[j] += col_scale * Vt[k, j] * w * a
            dp_fb[j] += col_scale * Vt[k, j] * w * b
