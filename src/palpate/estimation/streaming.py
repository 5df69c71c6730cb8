"""The estimation stage one sample at a time: what ``palpate live`` (and its replay, and
its view) estimates with.

:func:`sample_estimator` is the streaming :class:`palpate.rod.Estimator` behind the
robot's set-up tables (:func:`palpate.calibration.setup.raw_to_model`), so that a live
sample is estimated on the same road as the same row through ``palpate estimate``
(:func:`palpate.estimation.estimate_samples`): raw channels in, the model's inputs to the
kernel. A robot without set-up tables gets the kernel's estimator itself (nothing to map,
nothing added to the per-sample latency).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..config import RobotConfig

__all__ = ["sample_estimator", "MappedEstimator"]


class MappedEstimator:
    """A streaming estimator whose samples are a rig's raw channels (see the module
    docstring); the same ``update`` / ``update_in_place`` and output arrays as
    :class:`palpate.rod.Estimator`, which it wraps.

    Parameters
    ----------
    robot : the config whose set-up tables map the raw channels
    inner : the estimator of the model's inputs (a :class:`palpate.rod.Estimator`)
    """

    def __init__(self, robot: RobotConfig, inner) -> None:
        from ..calibration.setup import setup_tables

        self.robot, self.inner = robot, inner
        self._base, self._pressure = setup_tables(robot)
        # the tables as arrays, once: the per-sample cost is a few small products
        # (the formulas of calibration.setup.base_reading and pair_pressures)
        m = robot.mount
        self._bias = np.asarray(robot.bias.base, dtype=float)
        self._RKt = (np.asarray(m.rotation, dtype=float) @ np.asarray(m.force_gain, dtype=float)).T.copy()
        self._Rt = np.asarray(m.rotation, dtype=float).T.copy()
        self._fs, self._ms = float(m.force_scale), float(m.moment_scale)
        self._off = np.asarray(m.offset, dtype=float)
        self._p_off = np.asarray(robot.pressure.offsets, dtype=float)
        self._order = np.argsort(np.asarray(robot.pressure.pairs) - 1)  # pair j <- channel order[j]
        self._bias_l = self._bias.tolist()
        self._RK_l = self._RKt.T.tolist()
        self._R_l = self._Rt.T.tolist()
        self._off_l = self._off.tolist()
        self._w = np.empty(6)

    def _map(self, pressures, base_wrench):
        p = np.asarray(pressures, dtype=float)
        if self._pressure:
            p = (p - self._p_off)[self._order]
        if not self._base:
            return p, base_wrench
        # six floats: plain arithmetic beats numpy's per-call overhead at this size
        b = self._bias_l
        w0, w1, w2, w3, w4, w5 = (x + y for x, y in zip(np.asarray(base_wrench, dtype=float).tolist(), b))
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = self._RK_l
        fs, ms = self._fs, self._ms
        F0 = fs * (w0 * a00 + w1 * a01 + w2 * a02)
        F1 = fs * (w0 * a10 + w1 * a11 + w2 * a12)
        F2 = fs * (w0 * a20 + w1 * a21 + w2 * a22)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._R_l
        o0, o1, o2 = self._off_l
        out = self._w
        out[0], out[1], out[2] = F0, F1, F2
        out[3] = ms * (w3 * r00 + w4 * r01 + w5 * r02) + (o1 * F2 - o2 * F1)
        out[4] = ms * (w3 * r10 + w4 * r11 + w5 * r12) + (o2 * F0 - o0 * F2)
        out[5] = ms * (w3 * r20 + w4 * r21 + w5 * r22) + (o0 * F1 - o1 * F0)
        return p, out

    def update(self, t: float, pressures, base_wrench):
        """:meth:`palpate.rod.Estimator.update` on the raw channels (pressures (3,) [Pa],
        base F/T (6,) [N, N·m], sensor frame)."""
        return self.inner.update(t, *self._map(pressures, base_wrench))

    def update_in_place(self, t: float, pressures, base_wrench) -> int:
        """:meth:`palpate.rod.Estimator.update_in_place` on the raw channels."""
        return self.inner.update_in_place(t, *self._map(pressures, base_wrench))

    # the outputs of the last update_in_place (the inner estimator's arrays)
    contact = property(lambda self: self.inner.contact)
    tip_wrench = property(lambda self: self.inner.tip_wrench)
    tip_frame = property(lambda self: self.inner.tip_frame)
    shape = property(lambda self: self.inner.shape)
    shape_s = property(lambda self: self.inner.shape_s)
    last_t = property(lambda self: self.inner.last_t)


def sample_estimator(robot: RobotConfig, *, rtol: float | None = None, atol: float | None = None,
                     shape_points: int = 0, estimator: Callable | None = None):
    """The streaming estimator of the stage for ``robot`` (module docstring).

    Parameters
    ----------
    robot : the robot config
    rtol, atol : integrator tolerances (None: the kernel's defaults)
    shape_points : backbone points per sample (0: none)
    estimator : the class of the kernel's streaming estimator (default
        :class:`palpate.rod.Estimator`; same constructor and methods)

    Returns
    -------
    an object with ``update(t, pressures (3,), base_wrench (6,))``,
    ``update_in_place(...) -> status`` and the arrays ``contact`` (3,) [m], ``tip_wrench``
    (6,) [N, N·m], ``tip_frame`` (3, 3), ``shape`` (M, 3) [m], ``shape_s``.
    """
    from ..calibration.setup import setup_tables

    if estimator is None:
        from ..rod import Estimator as estimator
    tol = {k: v for k, v in (("rtol", rtol), ("atol", atol)) if v is not None}
    inner = estimator(robot, shape_points=shape_points, **tol)
    return MappedEstimator(robot, inner) if any(setup_tables(robot)) else inner
