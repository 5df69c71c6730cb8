"""``[pump]``: the pressure supply of the chamber pairs, as a controller sees it.

A pressure-commanding controller (``palpate.control``) and the twin's fixed-phantom
plant (``palpate.sim.plant``) share this one description: each pair's pressure follows
its command through a first-order lag, no faster than a rate limit, and inside the
pressure limits. SI units: Pa gauge, s, Pa/s. The defaults are a small hydraulic
syringe-pump supply (ours, *twin*: the paper does not describe its pump); a real rig
gives its own.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from .base import StrictModel

__all__ = ["PumpConfig"]


class PumpConfig(StrictModel):
    """``[pump]``: first-order lag, rate limit and pressure limits of each chamber pair.

    ``p' = clip((clip(p_cmd, min, max) - p) / time_constant, -max_rate, max_rate)``
    per pair (docs/control.md §1). ``vent_pressure`` is what the pump goes to when a
    controller vents (the safe state: no actuation).
    """

    time_constant: float = Field(0.05, gt=0, description="[s] first-order lag of each pair")
    max_rate: float = Field(2.0e5, gt=0, description="[Pa/s] largest |dp/dt| of a pair")
    min_pressure: float = Field(0.0, description="[Pa] gauge, lowest pressure a pair can hold")
    max_pressure: float = Field(9.0e4, gt=0, description="[Pa] gauge, highest pressure of a pair")
    vent_pressure: float = Field(0.0, description="[Pa] gauge, the vented (safe) pressure")

    @model_validator(mode="after")
    def _check(self) -> PumpConfig:
        if not self.max_pressure > self.min_pressure:
            raise ValueError(f"max_pressure: {self.max_pressure} Pa must exceed min_pressure "
                             f"({self.min_pressure} Pa)")
        if not self.min_pressure <= self.vent_pressure <= self.max_pressure:
            raise ValueError(f"vent_pressure: {self.vent_pressure} Pa lies outside "
                             f"[min_pressure, max_pressure] = [{self.min_pressure}, "
                             f"{self.max_pressure}] Pa")
        return self

    def step(self, p, command, dt: float):
        """Pressures (3,) [Pa] after ``dt`` [s] from ``p`` (3,) under ``command`` (3,) [Pa].

        The lag is integrated exactly over ``dt`` (``1 - exp(-dt/τ)`` of the way to the
        clipped command), then the change is limited to ``max_rate · dt`` per pair.
        A non-finite command is refused (ValueError): a pump is never sent NaN.
        """
        c = np.asarray(command, dtype=float)
        if not np.all(np.isfinite(c)):
            raise ValueError(f"pump command {c.tolist()} Pa is not finite")
        if not dt >= 0:
            raise ValueError(f"dt ({dt} s) must be non-negative")
        p = np.asarray(p, dtype=float)
        target = np.clip(c, self.min_pressure, self.max_pressure)
        change = (target - p) * -np.expm1(-dt / self.time_constant)
        lim = self.max_rate * dt
        return p + np.clip(change, -lim, lim)
