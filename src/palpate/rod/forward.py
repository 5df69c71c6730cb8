"""The forward problem (the paper's estimator): base reading + pressures → shape and tip load.

docs/model.md §8: integrate §7-base, §2 over the module pieces, §7-tip. The compiled
functions here are the functional core; :func:`estimate` (batch) and
:class:`Estimator` (streaming, one sample per ``update``) are thin shells that call
the same single-sample kernel, so they give the same numbers bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..config import RobotConfig
from ._jit import borrowed, kernel, nogil_kernel, parallel_kernel, prange
from .integrators import integrate_adaptive
from .model import base_state, orthonormalize_frame, pressure_terms, tip_outputs
from .params import L_M, breakpoints, pack_params
from .state import ST_BAD_INPUT, ST_OK, Status
from .stretch import LAM_WORK, prepare_stretch
from .tolerances import DEFAULT_ATOL, DEFAULT_RTOL
from .validate import batch_inputs, check_tolerances, copy_sample, shape_points_s

__all__ = ["estimate", "Estimator", "EstimateResult", "SampleEstimate", "EstimationError", "RowKernel",
           "DEFAULT_RTOL", "DEFAULT_ATOL", "WORK_SIZE"]



#: size of the work array of :func:`forward_sample`: K (7, 18), ytmp, ynew (18,) each,
#: pressure terms (3,), stretch work (LAM_WORK,)
WORK_SIZE = 9 * 18 + 3 + LAM_WORK


class EstimationError(RuntimeError):
    """Raised by ``estimate(..., throw=True)`` when a sample fails."""


@kernel
def _first_step(P, rtol):
    # a fifth of the module at rtol 1e-6, scaled as the 5th-order step-size law
    return 0.2 * P[L_M] * (rtol / 1e-6) ** 0.2


@kernel
def forward_sample(P, bp, chambered, out_index, p3, wb, rtol, atol,
                   contact, wrench, frame, shape_out, mesh_h, mesh_seg, counters, y, work):
    """One sample of the forward problem. Writes contact (3,), wrench (6,), frame (9,),
    shape_out (M,3), the final state y (18,) and counters (3,); returns the status.
    ``work`` (WORK_SIZE,) is scratch space, reused from sample to sample."""
    for k in range(3):
        if not np.isfinite(p3[k]):
            return ST_BAD_INPUT
    for k in range(6):
        if not np.isfinite(wb[k]):
            return ST_BAD_INPUT
    # the caller holds every array for the whole call: pass them on without reference counts
    P = borrowed(P)
    y = borrowed(y)
    w = borrowed(work)
    K = w[:126].reshape((7, 18))
    ytmp = w[126:144]
    ynew = w[144:162]
    pk = w[162:165]
    lam_io = w[165:165 + LAM_WORK]
    pressure_terms(P, borrowed(p3), pk)
    base_state(P, borrowed(wb), y)
    prepare_stretch(P, pk, y[12:15], lam_io)
    st, _ = integrate_adaptive(P, borrowed(bp), borrowed(chambered), borrowed(out_index), pk, y, rtol, atol,
                               _first_step(P, rtol), borrowed(shape_out), borrowed(mesh_h),
                               borrowed(mesh_seg), borrowed(counters), lam_io, K, ytmp, ynew)
    if st != ST_OK:
        return st
    orthonormalize_frame(y)
    tip_outputs(P, y, contact, wrench)
    for k in range(9):
        frame[k] = y[3 + k]
    return ST_OK


@kernel
def _forward_range(P, bp, chambered, out_index, pressures, wrenches, rtol, atol,
                   contact, tip_wrench, frame, shape, status, nsteps, lo, hi):
    """Samples ``lo:hi`` of a batch, one after the other, with their own work arrays;
    a failed sample gets NaN outputs. The serial and the all-core batch both run this."""
    mesh_h = np.empty(0)
    mesh_seg = np.empty(0, dtype=np.int64)
    counters = np.zeros(3, dtype=np.int64)
    y = np.empty(18)
    work = np.empty(WORK_SIZE)
    for i in range(lo, hi):
        st = forward_sample(P, bp, chambered, out_index, pressures[i], wrenches[i], rtol, atol,
                            contact[i], tip_wrench[i], frame[i], shape[i], mesh_h, mesh_seg,
                            counters, y, work)
        status[i] = st
        nsteps[i] = counters[0]
        if st != ST_OK:
            contact[i, :] = np.nan
            tip_wrench[i, :] = np.nan
            frame[i, :] = np.nan
            shape[i, :, :] = np.nan


@parallel_kernel
def forward_batch_parallel(P, bp, chambered, out_index, pressures, wrenches, rtol, atol,
                           contact, tip_wrench, frame, shape, status, nsteps, nblocks):
    """:func:`forward_rows` on all cores: ``nblocks`` contiguous blocks of samples, one
    per thread (``prange``), each a serial loop of the same single-sample kernel with its
    own work arrays. Samples are independent, so the numbers are the serial ones bit for bit.
    """
    n = pressures.shape[0]
    size = (n + nblocks - 1) // nblocks
    for b in prange(nblocks):
        lo = b * size
        hi = min(n, lo + size)
        _forward_range(P, bp, chambered, out_index, pressures, wrenches, rtol, atol, contact,
                       tip_wrench, frame, shape, status, nsteps, lo, hi)



@nogil_kernel
def forward_rows(P, bp, chambered, out_index, pressures, wrenches, rtol, atol,
                 contact, tip_wrench, frame, shape, status, nsteps, lo, hi):
    """Batch forward problem, serial loop over the samples ``lo:hi`` in compiled code, without
    the GIL (the one-thread batch, and :class:`RowKernel` for a caller that shares the rows
    of a batch out over its own threads).

    pressures (N,3), wrenches (N,6) in; contact (N,3), tip_wrench (N,6), frame (N,9),
    shape (N,M,3), status (N,), nsteps (N,) out. Failed samples get NaN outputs.
    """
    _forward_range(P, bp, chambered, out_index, pressures, wrenches, rtol, atol, contact,
                   tip_wrench, frame, shape, status, nsteps, lo, hi)


#: below this many samples a batch runs on one thread (starting threads costs more)
PARALLEL_MIN_SAMPLES = 64


def _workers(workers: int | None, n: int) -> int:
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    if workers is None:
        k = numba.get_num_threads()
    elif isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise ValueError(f"workers must be a positive integer or None (all cores); got {workers!r}")
    else:
        k = min(int(workers), most)
    return 1 if n < PARALLEL_MIN_SAMPLES else max(1, min(k, n // (PARALLEL_MIN_SAMPLES // 2)))


@dataclass(frozen=True)
class EstimateResult:
    """Batch result of :func:`estimate`. Base frame, SI units, sample axis first.

    Attributes
    ----------
    contact : (N, 3) contact point c [m]
    tip_wrench : (N, 6) tip load [F_t (N), M_t (N·m)], moment about c
    tip_frame : (N, 3, 3) R(l_m); its columns are d1, d2, d3 of the tip
    status : (N,) int8 :class:`Status` codes, 0 = valid
    n_steps : (N,) accepted integration steps
    shape : (N, M, 3) backbone points at ``shape_s``, or None
    shape_s : (M,) arc lengths of the shape points [m], or None
    """

    contact: np.ndarray
    tip_wrench: np.ndarray
    tip_frame: np.ndarray
    status: np.ndarray
    n_steps: np.ndarray
    shape: np.ndarray | None = None
    shape_s: np.ndarray | None = None

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool, True where the sample is valid."""
        return self.status == Status.OK

    @property
    def tip_force(self) -> np.ndarray:
        return self.tip_wrench[:, :3]

    @property
    def tip_moment(self) -> np.ndarray:
        return self.tip_wrench[:, 3:]


def estimate(robot: RobotConfig, base_wrench: ArrayLike, pressures: ArrayLike, *, rtol: float = DEFAULT_RTOL,
             atol: float = DEFAULT_ATOL, shape_points: int | ArrayLike = 0, throw: bool = False,
             workers: int | None = None) -> EstimateResult:
    """Estimate contact point, tip load and shape from base readings (the paper's method).

    Parameters
    ----------
    robot : RobotConfig
    base_wrench : (N, 6) or (6,)
        Base reading [F_b (N), M_b (N·m)]: the wrench the appendage exerts on the base
        sensor, base frame, about the sensor origin (docs/model.md §1).
    pressures : (N, 3) or (3,)
        Gauge pressures of chamber pairs 1–3 [Pa].
    rtol, atol : float
        Tolerances of the adaptive Dormand–Prince 5(4) integration.
    shape_points : int or (M,) array
        Number of evenly spaced backbone points along the module to return (0: none),
        or their arc lengths [m].
    throw : bool
        Raise :class:`EstimationError` if any sample fails, instead of marking it.
    workers : int or None
        Threads for the batch (None: all of numba's, i.e. all cores or ``NUMBA_NUM_THREADS``).
        The numbers do not depend on it: each sample runs the same serial kernel.

    Returns
    -------
    EstimateResult
    """
    check_tolerances(rtol, atol)
    W, Pr = batch_inputs(base_wrench, pressures)
    P = pack_params(robot)
    s_out = shape_points_s(P, shape_points)
    bp, chambered, out_index = breakpoints(P, s_out)
    n = W.shape[0]
    m = 0 if s_out is None else len(s_out)
    contact = np.empty((n, 3))
    wrench = np.empty((n, 6))
    frame = np.empty((n, 9))
    shape = np.empty((n, m, 3))
    status = np.empty(n, dtype=np.int8)
    nsteps = np.empty(n, dtype=np.int64)
    k = _workers(workers, n)
    if k > 1:
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(k)
        try:
            forward_batch_parallel(P, bp, chambered, out_index, Pr, W, float(rtol), float(atol),
                                   contact, wrench, frame, shape, status, nsteps, k)
        finally:
            numba.set_num_threads(before)
    else:
        forward_rows(P, bp, chambered, out_index, Pr, W, float(rtol), float(atol),
                     contact, wrench, frame, shape, status, nsteps, 0, n)
    res = EstimateResult(contact, wrench, frame.reshape(n, 3, 3), status, nsteps,
                         shape if s_out is not None else None, s_out)
    if throw and np.any(status != 0):
        bad = np.flatnonzero(status != 0)
        names = ", ".join(f"{i}: {Status.describe(status[i])}" for i in bad[:10])
        raise EstimationError(f"{len(bad)} of {n} samples failed ({names}{', …' if len(bad) > 10 else ''})")
    return res


class RowKernel:
    """The batch kernel of :func:`estimate` prepared once for a robot and tolerances, run
    on row ranges of a batch from the caller's own threads (it releases the GIL): the same
    serial kernel, so the numbers are :func:`estimate`'s bit for bit. No shape points.

    Examples
    --------
    >>> k = RowKernel(load_robot("stiff-flop"))
    >>> out = k.outputs(len(W))
    >>> k.run(W, Pr, out, 0, len(W))  # W (N, 6), Pr (N, 3): C-contiguous float64
    """

    def __init__(self, robot: RobotConfig, *, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL):
        check_tolerances(rtol, atol)
        self.rtol, self.atol = float(rtol), float(atol)
        self._P = pack_params(robot)
        self._bp, self._ch, self._oi = breakpoints(self._P, None)

    @staticmethod
    def outputs(n: int) -> EstimateResult:
        """Uninitialised outputs for ``n`` samples (filled by :meth:`run`)."""
        return EstimateResult(np.empty((n, 3)), np.empty((n, 6)), np.empty((n, 3, 3)),
                              np.empty(n, dtype=np.int8), np.empty(n, dtype=np.int64),
                              np.empty((n, 0, 3)))

    def run(self, base_wrench: np.ndarray, pressures: np.ndarray, out: EstimateResult, lo: int, hi: int) -> None:
        """Estimate rows ``lo:hi`` of ``base_wrench`` (N, 6) [N, N·m] and ``pressures`` (N, 3)
        [Pa] (C-contiguous float64) into the same rows of ``out`` (from :meth:`outputs`).
        Threads may run disjoint ranges of one batch at once."""
        if not (0 <= lo <= hi <= len(out.status) == base_wrench.shape[0] == pressures.shape[0]):
            raise ValueError(f"rows {lo}:{hi} out of a batch of {len(out.status)}")
        forward_rows(self._P, self._bp, self._ch, self._oi, pressures, base_wrench, self.rtol, self.atol,
                     out.contact, out.tip_wrench, out.tip_frame.reshape(-1, 9), out.shape, out.status,
                     out.n_steps, lo, hi)


@dataclass(frozen=True)
class SampleEstimate:
    """One streaming estimate: time [s], contact (3,) [m], tip_wrench (6,), tip_frame (3,3),
    status (:class:`Status`), shape (M,3) or None. Base frame."""

    t: float
    contact: np.ndarray
    tip_wrench: np.ndarray
    tip_frame: np.ndarray
    status: Status
    shape: np.ndarray | None = None


class Estimator:
    """Streaming estimator: one base reading at a time, for live use at the sensor rate.

    ``update`` runs the same compiled kernel as :func:`estimate`, so a stream gives the
    same numbers as the batch path.

    Examples
    --------
    >>> est = Estimator(load_robot("stiff-flop"))
    >>> out = est.update(0.0, [0, 0, 0], [0, 0, 0.36, 0, 0, 0])
    """

    def __init__(self, robot: RobotConfig, *, rtol: float = DEFAULT_RTOL,
                 atol: float = DEFAULT_ATOL, shape_points: int | ArrayLike = 0):
        check_tolerances(rtol, atol)
        self.robot = robot
        self.rtol = float(rtol)
        self.atol = float(atol)
        self._P = pack_params(robot)
        self.shape_s = shape_points_s(self._P, shape_points)
        self._bp, self._ch, self._oi = breakpoints(self._P, self.shape_s)
        m = 0 if self.shape_s is None else len(self.shape_s)
        #: outputs of the last :meth:`update_in_place` (overwritten by the next call)
        self.contact = np.empty(3)
        self.tip_wrench = np.empty(6)
        self._frame = np.empty(9)
        self.tip_frame = self._frame.reshape(3, 3)
        self.shape = np.empty((m, 3))
        self._mesh_h = np.empty(0)
        self._mesh_seg = np.empty(0, dtype=np.int64)
        self._counters = np.zeros(3, dtype=np.int64)
        self._y = np.empty(18)
        self._work = np.empty(WORK_SIZE)
        self._p = np.empty(3)
        self._w = np.empty(6)
        self.last_t: float | None = None

    def update(self, t: float, pressures: ArrayLike, base_wrench: ArrayLike) -> SampleEstimate:
        """Estimate one sample.

        Note the argument order, pressures before the base reading (the batch
        :func:`estimate` takes the base reading first); a swap raises a ValueError that
        says so.

        Parameters
        ----------
        t : float, time [s]; must increase from call to call
        pressures : (3,) gauge pressures [Pa]
        base_wrench : (6,) base reading [N, N·m], base frame, about the sensor origin

        Raises
        ------
        ValueError
            When time does not increase, or an argument does not have its shape.
        """
        st = self.update_in_place(t, pressures, base_wrench)
        shape = None if self.shape_s is None else self.shape.copy()
        return SampleEstimate(t, self.contact.copy(), self.tip_wrench.copy(), self.tip_frame.copy(),
                              Status(st), shape)

    def update_in_place(self, t: float, pressures: ArrayLike, base_wrench: ArrayLike) -> int:
        """:meth:`update` without allocating: for a loop at the sensor rate.

        The estimate is written into this estimator's own arrays :attr:`contact` (3,) [m],
        :attr:`tip_wrench` (6,) [N, N·m], :attr:`tip_frame` (3, 3) and :attr:`shape`
        (M, 3) [m] (base frame; NaN when the status is not ok), which the next call
        overwrites: copy what you keep. Same kernel, same numbers as :meth:`update`.

        Returns
        -------
        int
            The :class:`Status` code (0 = ok).
        """
        if self.last_t is not None and not t > self.last_t:
            raise ValueError(f"time must increase: got t={t} after t={self.last_t}")
        copy_sample(self._p, pressures, "pressures")
        copy_sample(self._w, base_wrench, "base_wrench")
        st = forward_sample(self._P, self._bp, self._ch, self._oi, self._p, self._w,
                            self.rtol, self.atol, self.contact, self.tip_wrench, self._frame, self.shape,
                            self._mesh_h, self._mesh_seg, self._counters, self._y, self._work)
        self.last_t = t
        if st != 0:
            self.contact[:] = np.nan
            self.tip_wrench[:] = np.nan
            self._frame[:] = np.nan
            self.shape[:] = np.nan
        return st
