"""Checks of the arguments of the public entry points of :mod:`palpate.rod`.

One place for the shape, finiteness and tolerance checks of :func:`~palpate.rod.estimate`,
:meth:`~palpate.rod.Estimator.update`, :func:`~palpate.rod.solve` and
:func:`~palpate.rod.tip_sensor_reading`, so that every entry point words its errors the
same way: the argument's name, the shape it expects and the shape it got.

Per-sample values are not checked for finiteness here: a non-finite sample gets the
status ``BAD_INPUT`` and the rest of the batch carries on.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .params import L_M

__all__ = ["ORDER_NOTE", "check_tolerances", "check_solver_settings", "as_samples", "check_trailing",
           "copy_sample", "shape_points_s"]

#: the argument orders, which differ between the batch and the streaming calls
ORDER_NOTE = ("mind the argument order: estimate(robot, base_wrench, pressures), "
              "Estimator.update(t, pressures, base_wrench), solve(robot, pressures, tip_wrench)")

#: expected width of each named per-sample argument, for the swapped-order hint
_WIDTHS = {"pressures": 3, "base_wrench": 6, "tip_wrench": 6}


def _swap_hint(name: str, got_width: int | None) -> str:
    """The order note when the argument looks like the other one of the pair."""
    want = _WIDTHS.get(name)
    if want is None or got_width is None or got_width == want:
        return ""
    if got_width in set(_WIDTHS.values()) - {want}:
        return f" ({ORDER_NOTE})"
    return ""


def check_tolerances(rtol: float, atol: float) -> None:
    """Raise ValueError unless 0 < rtol < 1 and atol > 0 (both finite)."""
    if not (0 < rtol < 1):
        raise ValueError(f"rtol must be in (0, 1); got {rtol}")
    if not (atol > 0) or not np.isfinite(atol):
        raise ValueError(f"atol must be a finite number > 0; got {atol}")


def check_solver_settings(tol_force: float, tol_moment: float, max_iter: int) -> None:
    """Raise ValueError unless the shooting tolerances are finite and > 0 and max_iter >= 1."""
    for name, v in (("tol_force", tol_force), ("tol_moment", tol_moment)):
        if not (v > 0) or not np.isfinite(v):
            raise ValueError(f"{name} must be a finite number > 0; got {v}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1; got {max_iter!r}")


def as_samples(name: str, a: ArrayLike, width: int) -> NDArray[np.float64]:
    """``a`` as a C-contiguous float64 array of shape (N, width); a (width,) vector is one sample.

    Raises
    ------
    ValueError
        Naming the argument, the expected shape and the shape given (and the argument
        order of the entry points when the width is that of the other argument).
    """
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1 and arr.shape[0] == width:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        got = arr.shape[-1] if arr.ndim in (1, 2) else None
        raise ValueError(f"{name} must have shape (N, {width}) or ({width},); got {np.shape(a)}"
                         f"{_swap_hint(name, got)}")
    return np.ascontiguousarray(arr)


def batch_inputs(base_wrench: ArrayLike, pressures: ArrayLike
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The batch entry points' inputs: base readings (N, 6) and pressures (N, 3) as
    :func:`as_samples` makes them, with the same N (else a ValueError saying so)."""
    W = as_samples("base_wrench", base_wrench, 6)
    Pr = as_samples("pressures", pressures, 3)
    if W.shape[0] != Pr.shape[0]:
        raise ValueError(f"base_wrench has {W.shape[0]} samples but pressures has {Pr.shape[0]}")
    return W, Pr


def check_trailing(name: str, a: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``a`` as float64 with trailing axes ``shape`` (any leading batch axes)."""
    arr = np.asarray(a, dtype=float)
    k = len(shape)
    if arr.ndim < k or arr.shape[arr.ndim - k:] != shape:
        want = ", ".join(["..."] + [str(d) for d in shape])
        raise ValueError(f"{name} must have shape ({want}); got {arr.shape}")
    return arr


def copy_sample(dst: NDArray[np.float64], value: ArrayLike, name: str) -> None:
    """``dst[:] = value`` for one streaming sample, with a clear error when it does not fit.

    The happy path is the bare assignment (no extra cost per sample at the sensor rate).
    """
    try:
        dst[:] = value
    except (ValueError, TypeError) as err:
        shape = np.shape(value) if not isinstance(err, TypeError) else "not numeric"
        got = np.shape(value)[-1] if isinstance(shape, tuple) and len(shape) >= 1 else None
        raise ValueError(f"{name} must have shape ({dst.shape[0]},); got {shape}"
                         f"{_swap_hint(name, got)}") from None


def shape_points_s(P: NDArray[np.float64], shape_points: int | ArrayLike | None) -> NDArray[np.float64] | None:
    """Arc lengths [m] of the requested shape output points, or None for no shape.

    ``shape_points`` is 0/None (no shape), a count >= 2 (evenly spaced over the module)
    or a strictly increasing 1-D array of arc lengths.
    """
    if shape_points is None or (np.isscalar(shape_points) and int(shape_points) == 0):
        return None
    if np.isscalar(shape_points):
        m = int(shape_points)
        if m < 2:
            raise ValueError("shape_points must be 0 (no shape) or at least 2")
        return np.linspace(0.0, P[L_M], m)
    s = np.asarray(shape_points, dtype=float)
    if s.ndim != 1 or np.any(np.diff(s) <= 0):
        raise ValueError("shape_points must be a count or a strictly increasing array of arc lengths")
    return s
