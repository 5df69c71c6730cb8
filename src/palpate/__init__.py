"""palpate: stiffness imaging with a soft continuum probe.

The public API. Frames, signs and units: ``docs/conventions.md``; the rod state
layout: :mod:`palpate.rod.state`.

- configuration: :func:`load_robot`, :class:`RobotConfig`, :class:`ConfigError`
- the core: :func:`estimate` (batch), :class:`Estimator` (streaming), :func:`solve`
  (shooting), :func:`tip_sensor_reading`, :class:`Status`
- files: :func:`read_run`, :func:`write_estimate`, :func:`estimate_file`, …
- the digital twin and imaging: :mod:`palpate.sim`, :mod:`palpate.imaging`
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ._version import __version__
from .config import ConfigError, RobotConfig, builtin_robot_path, load_robot, robot_from_dict
from .io import (
                 OutputExistsError,
                 RunFileError,
                 read_estimate,
                 read_run,
                 read_shape,
                 write_estimate,
                 write_run,
                 write_shape,
)
from .units import UnitError, from_pascal, parse_pressure, to_pascal

# the core loads numba: its names load on first use (PEP 562), so that importing
# palpate, or starting a command, does not wait for the kernels
_LAZY = {
    "estimate_file": ".estimation.batch",
    **dict.fromkeys(("EstimateResult", "EstimationError", "Estimator", "SampleEstimate", "ShootingError",
                     "ShootResult", "Status", "estimate", "solve", "tip_sensor_reading",
                     "tip_wrench_from_sensor"), ".rod"),
}

if TYPE_CHECKING:
    from .estimation.batch import estimate_file
    from .rod import (
                     EstimateResult,
                     EstimationError,
                     Estimator,
                     SampleEstimate,
                     ShootingError,
                     ShootResult,
                     Status,
                     estimate,
                     solve,
                     tip_sensor_reading,
                     tip_wrench_from_sensor,
    )


def __getattr__(name: str):
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(where, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "__version__",
    "ConfigError", "RobotConfig", "builtin_robot_path", "load_robot", "robot_from_dict",
    "estimate", "Estimator", "EstimateResult", "EstimationError", "SampleEstimate",
    "solve", "ShootResult", "ShootingError", "Status", "tip_sensor_reading",
    "tip_wrench_from_sensor",
    "read_run", "write_run", "read_estimate", "write_estimate", "read_shape", "write_shape",
    "estimate_file", "RunFileError", "OutputExistsError",
    "parse_pressure", "to_pascal", "from_pascal", "UnitError",
]
