"""The controller's settings and its plan: lanes over the surface at force set-points.

SI units throughout (m, s, N, Pa), base frame (z down, into the tissue). Strict pydantic
(one config base): an unknown or out-of-range key is an error naming the key.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, model_validator

from ..config import StrictModel

__all__ = ["ControlSettings", "Lane", "SweepPlan", "raster_plan"]


class ControlSettings(StrictModel):
    """How :class:`~palpate.control.controller.HybridController` probes (docs/control.md §4).

    The gains are bandwidths of the integral feedback (per axis, Hz); the tissue model of
    the feedforward Jacobian is a level surface of ``tissue_stiffness`` with Coulomb
    ``friction`` against the path's direction.
    """

    sweep_speed: float = Field(0.007, gt=0, description="[m/s] along a lane (the paper's 7 mm/s)")
    free_speed: float = Field(0.010, gt=0, description="[m/s] moves in free air between lanes")
    approach_speed: float = Field(0.004, gt=0, description="[m/s] down to contact, and up at lift-off")
    start_clearance: float = Field(0.002, ge=0, description="[m] above the expected surface where the approach starts")
    max_approach_depth: float = Field(
        0.008, gt=0, description="[m] below the expected surface: no contact by then: skip the lane")
    lift_height: float = Field(0.002, gt=0, description="[m] above the contact height at lift-off")
    contact_force: float = Field(0.05, gt=0, description="[N] estimated normal force that means contact")
    contact_persist: float = Field(0.005, ge=0, description="[s] it must last this long")
    force_ramp_time: float = Field(0.3, gt=0, description="[s] from the contact force to the set-point")
    settle_time: float = Field(0.2, ge=0, description="[s] held at the lane start before sweeping")
    force_bandwidth: float = Field(6.0, gt=0, description="[Hz] integral feedback on the normal force")
    position_bandwidth: float = Field(3.0, gt=0, description="[Hz] integral feedback on the contact point")
    tissue_stiffness: float = Field(500.0, gt=0, description="[N/m] the model's local normal stiffness")
    friction: float = Field(0.2, ge=0, description="the model's Coulomb coefficient along the path")
    lag_compensation: bool = Field(True, description="lead the commands by the pump's time constant")
    max_force: float = Field(2.0, gt=0, description="[N] estimated normal force that vents")
    max_pressure: float | None = Field(
        None, gt=0, description="[Pa] measured pressure that vents; default the pump's max_pressure")
    watchdog: float = Field(0.020, gt=0, description="[s] sensor silence that vents")
    tare_time: float = Field(0.1, gt=0, description="[s] in free air at the vent pressure, to tare the base sensor")
    pressure_tare: bool = Field(
        False, description="zero the pressure transmitters at the vent during the tare (their per-run offsets)")
    max_failed_estimates: int = Field(20, ge=1, description="consecutive failed estimates that vent")

    @model_validator(mode="after")
    def _check(self) -> ControlSettings:
        if self.lift_height > self.max_approach_depth + self.start_clearance:
            raise ValueError("lift_height: larger than the whole approach stroke")
        return self


@dataclass(frozen=True)
class Lane:
    """One straight lane of a sweep: contact point from ``start`` to ``end`` ((2,) x, y in
    the base frame [m]) at the normal force ``force`` [N]."""

    start: tuple[float, float]
    end: tuple[float, float]
    force: float

    @property
    def length(self) -> float:
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))


@dataclass(frozen=True)
class SweepPlan:
    """The lanes in order and the expected surface height ``surface_z`` [m] (base frame z of
    the undeformed surface, roughly: the approach starts above it and looks for contact)."""

    lanes: tuple[Lane, ...]
    surface_z: float

    def __post_init__(self):
        if not self.lanes:
            raise ValueError("a sweep plan needs at least one lane")
        for i, ln in enumerate(self.lanes):
            if not ln.force > 0 or not np.isfinite(ln.force):
                raise ValueError(f"lane {i}: force {ln.force} N must be positive")
            if not ln.length > 0:
                raise ValueError(f"lane {i}: start and end coincide")


def raster_plan(x_lanes, y_range: tuple[float, float], forces, surface_z: float) -> SweepPlan:
    """Lanes along +y at each ``x`` of ``x_lanes`` [m], over ``y_range`` [m], each swept once
    at every force of ``forces`` [N] (two or more give the two-force k*, docs/model.md §9)."""
    lanes = []
    for x in x_lanes:
        for f in forces:
            lanes.append(Lane((float(x), float(y_range[0])), (float(x), float(y_range[1])), float(f)))
    return SweepPlan(tuple(lanes), float(surface_z))
