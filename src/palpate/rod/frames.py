"""Frame transforms between the tip load and the force/torque sensors that read it (numpy only).

The one place these transforms are written. They are plain numpy (no numba), so the
imaging, the simulator and the tests can use them without compiling a kernel.

Two sensors (docs/model.md §7 and §10):

- the **tip sensor** of the continuum appendage, with axes ``R = R(l_m)`` (columns
  d1, d2, d3 in the base frame) and origin ``o_s = ρ(l_m) + l_s d3``; the contact point
  is ``c = ρ(l_m) + l_t d3``, so ``c - o_s = (l_t - l_s) d3``;
- the **rigid probe's** sensor, with the base axes and its origin ``sensor_offset``
  above the contact point, so ``c - o_s = [0, 0, sensor_offset]`` (z points into the
  tissue).

A sensor reads the load the tissue exerts on the tip, ``[f, τ]``, with
``f = Rᵀ F_t`` and ``τ = Rᵀ (M_t + (c - o_s) × F_t)``, where ``[F_t, M_t]`` is the tip
load in the base frame with its moment about ``c``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "tip_sensor_reading_from_load",
    "tip_load_from_sensor_reading",
    "rigid_probe_reading_from_load",
    "rigid_probe_load_from_reading",
]


def _cross(a, b):
    """``np.cross`` of (..., 3) arrays: the same products and differences, in the same order
    (so the same bits), without its axis handling (~20 µs a call, paid per sample by a
    streaming twin)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def tip_sensor_reading_from_load(tip_frame: ArrayLike, tip_wrench: ArrayLike, lever: float) -> NDArray[np.float64]:
    """Tip-sensor reading from the tip load.

    Parameters
    ----------
    tip_frame : (..., 3, 3)
        R(l_m), columns d1, d2, d3 in the base frame.
    tip_wrench : (..., 6)
        Tip load [F_t (N), M_t (N·m)], base frame, moment about the contact point.
    lever : float
        ``l_t - l_s`` [m]: how far the contact point lies beyond the sensor origin along d3.

    Returns
    -------
    (..., 6) ``[f, τ]`` in the sensor frame, moment about the sensor origin [N, N·m].
    """
    R = np.asarray(tip_frame, dtype=float)
    W = np.asarray(tip_wrench, dtype=float)
    arm = lever * R[..., :, 2]
    F = W[..., :3]
    M = W[..., 3:] + _cross(arm, F)
    f = np.einsum("...ji,...j->...i", R, F)
    tau = np.einsum("...ji,...j->...i", R, M)
    return np.concatenate([f, tau], axis=-1)


def tip_load_from_sensor_reading(tip_frame: ArrayLike, reading: ArrayLike, lever: float) -> NDArray[np.float64]:
    """Inverse of :func:`tip_sensor_reading_from_load`.

    Parameters
    ----------
    tip_frame : (..., 3, 3)
        R(l_m), columns d1, d2, d3 in the base frame.
    reading : (..., 6)
        ``[f (N), τ (N·m)]`` in the sensor frame, moment about the sensor origin.
    lever : float
        ``l_t - l_s`` [m].

    Returns
    -------
    (..., 6) tip load [F_t, M_t], base frame, moment about the contact point.
    """
    R = np.asarray(tip_frame, dtype=float)
    s = np.asarray(reading, dtype=float)
    F = np.einsum("...ij,...j->...i", R, s[..., :3])
    M_os = np.einsum("...ij,...j->...i", R, s[..., 3:6])
    arm = lever * R[..., :, 2]
    return np.concatenate([F, M_os - _cross(arm, F)], axis=-1)


def rigid_probe_reading_from_load(tip_wrench: ArrayLike, sensor_offset: float) -> NDArray[np.float64]:
    """Rigid-probe sensor reading from the tip load (sensor axes = base axes).

    Parameters
    ----------
    tip_wrench : (..., 6)
        Tip load [F_t (N), M_t (N·m)], base frame, moment about the contact point.
    sensor_offset : float
        Height of the sensor origin above the contact point [m].

    Returns
    -------
    (..., 6) ``[f, τ]``, base axes, moment about the sensor origin.
    """
    W = np.asarray(tip_wrench, dtype=float)
    arm = np.array([0.0, 0.0, sensor_offset])  # c - o_s
    return np.concatenate([W[..., :3], W[..., 3:6] + _cross(arm, W[..., :3])], axis=-1)


def rigid_probe_load_from_reading(reading: ArrayLike, sensor_offset: float) -> NDArray[np.float64]:
    """Inverse of :func:`rigid_probe_reading_from_load`: tip load about the contact point."""
    r = np.asarray(reading, dtype=float)
    F = r[..., :3]
    lever = np.array([0.0, 0.0, sensor_offset])  # c - o_s
    return np.concatenate([F, r[..., 3:6] - _cross(lever, F)], axis=-1)
