"""A rig's raw channels → the model's inputs, one sample at a time (the controller's road).

The estimation stage maps a run's raw base F/T and pressure channels by the robot config's
set-up tables (``[bias]``, ``[mount]``, ``[pressure]``: what ``palpate calibrate`` writes)
with :func:`palpate.calibration.setup.raw_to_model` before it estimates. A controller
needs the same map per sample, in microseconds. The map is affine, so
:class:`RigInputs` takes its matrix and offset *from that function itself* (evaluated once
at zero and on the unit vectors): one map, the stage's, never a second copy of its
algebra. A config without set-up tables (the twin's, the paper's) passes the channels
through untouched, bit for bit.
"""

from __future__ import annotations

import numpy as np

from ..config import RobotConfig

__all__ = ["RigInputs"]


class RigInputs:
    """``raw_to_model`` of one robot config as an affine map per sample.

    Parameters
    ----------
    robot : the robot config (its ``[bias]``, ``[mount]``, ``[pressure]`` tables)

    Attributes
    ----------
    maps_base, maps_pressure : whether the config maps the base channels / the pressures
    base_matrix (6, 6), base_offset (6,), base_pressure_matrix (6, 3) :
        ``b_model = A b_raw + C p_raw + a`` [N, N·m], base frame about the backbone's base
        point, from the sensor's own frame (``C`` the lines' pull, ``mount.line_force``;
        zero without it)
    pressure_matrix (3, 3), pressure_offset (3,) : ``p_model = P p_raw + q`` [Pa], pair
        pressures from the channels p1..p3
    """

    def __init__(self, robot: RobotConfig):
        from ..calibration.setup import raw_to_model, setup_tables

        self.maps_base, self.maps_pressure = setup_tables(robot)
        b0, p0 = raw_to_model(robot, np.zeros((1, 6)), np.zeros((1, 3)))
        bi, _ = raw_to_model(robot, np.eye(6), np.zeros((6, 3)))
        bp, pi = raw_to_model(robot, np.zeros((3, 6)), np.eye(3))
        self.base_offset = np.asarray(b0[0], dtype=float)
        self.base_matrix = (np.asarray(bi, dtype=float) - self.base_offset).T  # column i: e_i's image
        self.base_pressure_matrix = (np.asarray(bp, dtype=float) - self.base_offset).T  # (6, 3)
        self._base_needs_pressure = bool(np.any(self.base_pressure_matrix))
        self.pressure_offset = np.asarray(p0[0], dtype=float)
        self.pressure_matrix = (np.asarray(pi, dtype=float) - self.pressure_offset).T

    def base(self, raw: np.ndarray, out: np.ndarray | None = None,
             pressures_raw: np.ndarray | None = None) -> np.ndarray:
        """Model base reading (6,) [N, N·m] of one raw base sample (6,) (sensor frame);
        ``pressures_raw`` (3,) [Pa], the same sample's raw channels, is needed when the config
        has the lines' pull (``mount.line_force``; ValueError without it)."""
        if not self.maps_base:
            if out is None:
                return np.array(raw, dtype=float)
            out[:] = raw
            return out
        res = self.base_matrix @ raw + self.base_offset
        if self._base_needs_pressure:
            if pressures_raw is None:
                raise ValueError("RigInputs.base: the config has mount.line_force; give the sample's raw pressures")
            res = res + self.base_pressure_matrix @ pressures_raw
        if out is None:
            return res
        out[:] = res
        return out

    def pressures(self, raw: np.ndarray) -> np.ndarray:
        """Pair pressures (3,) [Pa] of one raw pressure sample (3,) (channels p1..p3)."""
        if not self.maps_pressure:
            return np.array(raw, dtype=float)
        return self.pressure_matrix @ raw + self.pressure_offset
