"""The appendage as a static Cosserat rod: model, integrators, forward estimator, shooting.

State layout and status codes: :mod:`palpate.rod.state`. Equations: docs/model.md, cited
by section in the kernels.

The names below load on first use (PEP 562): importing the package, or a numba-free
module of it (:mod:`~palpate.rod.state`, :mod:`~palpate.rod.tolerances`), does not load
numba, so a command can start reading its input while the kernels load.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: public name -> the module of the package that defines it
_WHERE = {
    "estimate": "forward", "Estimator": "forward", "EstimateResult": "forward",
    "SampleEstimate": "forward", "EstimationError": "forward",
    "solve": "shooting", "ShootResult": "shooting", "ShootingError": "shooting", "ContactLaw": "shooting",
    "tip_sensor_reading": "tip_sensor", "tip_wrench_from_sensor": "tip_sensor",
    "pack_params": "params", "Status": "state",
    "DEFAULT_RTOL": "tolerances", "DEFAULT_ATOL": "tolerances",
}

__all__ = [
    "estimate", "Estimator", "EstimateResult", "SampleEstimate", "EstimationError",
    "solve", "ShootResult", "ShootingError", "ContactLaw",
    "tip_sensor_reading", "tip_wrench_from_sensor", "pack_params", "Status",
    "DEFAULT_RTOL", "DEFAULT_ATOL",
]

if TYPE_CHECKING:
    from .forward import EstimateResult, EstimationError, Estimator, SampleEstimate, estimate
    from .params import pack_params
    from .shooting import ContactLaw, ShootingError, ShootResult, solve
    from .state import Status
    from .tip_sensor import tip_sensor_reading, tip_wrench_from_sensor
    from .tolerances import DEFAULT_ATOL, DEFAULT_RTOL


def __getattr__(name: str):
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{where}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
