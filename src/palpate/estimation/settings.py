"""Settings of the estimation stage: the tare and the pressure offsets (docs/model.md §9.1).

The imaging's :class:`~palpate.imaging.ImagingSettings` holds this model as its
``estimation`` group (a ``[estimation]`` table in a settings file, ``--set
estimation.tare=none``); its ``for_estimation`` adds the covariance its smoothing needs.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..config import StrictModel

__all__ = ["EstimationSettings"]


class EstimationSettings(StrictModel):
    """How a run's readings are prepared and estimated (SI units: s, N, Pa).

    The onset fields find the free-air stretch before contact (paper §III): the
    samples the tare and the pressure-offset fit use.
    """

    tare: Literal["full", "force", "none"] = Field(
        "full", description="remove each run's sensor bias from its pre-contact samples: "
        "full = base reading vs the solved free-hanging appendage, force = base force vs "
        "the weight only, none = as read; tip sensors are tared to zero unless none")
    tare_margin_s: float = Field(0.06, ge=0, description="[s] samples this close before the "
                                 "contact onset are left out of the tare")
    tare_min_samples: int = Field(5, ge=1, description="fewest pre-contact samples for a tare")
    pressure_offsets: bool = Field(True, description="fit each run's pressure offsets on its "
                                   "free-air stretch (docs/model.md §9.1)")
    free_air_min_s: float = Field(0.5, gt=0, description="[s] shortest free-air stretch fitted")
    free_air_span_min: float = Field(2000.0, gt=0, description="[Pa] pressure range over the "
                                     "free-air stretch above which the base-moment bias is fitted")
    baseline_s: float = Field(0.3, gt=0, description="[s] initial no-contact baseline")
    onset_sigma: float = Field(6.0, gt=0, description="onset: departure in baseline σ")
    onset_force_floor: float = Field(0.01, ge=0, description="[N] smallest force departure")
    onset_pressure_floor: float = Field(500.0, ge=0, description="[Pa] smallest pressure departure")
    onset_persist_s: float = Field(0.2, gt=0, description="[s] the departure must last this long")
    covariance: bool = Field(False, description="also propagate the per-sample covariance "
                             "(needs the robot's [noise] table)")
