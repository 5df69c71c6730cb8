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
        from ..calibration.setup import base_reading, pair_pressures, setup_tables

        self.robot, self.inner = robot, inner
        base, pressure = setup_tables(robot)
        ident = lambda _robot, x: x  # noqa: E731
        self._base = base_reading if base else ident
        self._pressure = pair_pressures if pressure else ident

    def _map(self, pressures, base_wrench):
        # (1, k) rows: the same arithmetic as a batch's rows (raw_to_model)
        p = self._pressure(self.robot, np.asarray(pressures, dtype=float).reshape(1, 3))[0]
        w = self._base(self.robot, np.asarray(base_wrench, dtype=float).reshape(1, 6))[0]
        return p, w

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
