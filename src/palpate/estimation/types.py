"""The record the estimation stage hands on: a run with its tip load estimated.

No numba, no rod: the imaging imports this module for the type alone.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..io.runs import RunData

if TYPE_CHECKING:
    from .free_air import PressureOffsetFit

__all__ = ["EstimatedRun"]


@dataclass(frozen=True)
class EstimatedRun:
    """One run after the estimation stage (:func:`palpate.estimation.estimate_runs`).

    SI units, base frame. Arrays have one entry per sample of ``run``.

    Attributes
    ----------
    run : the run record as read (raw readings, the manifest's facts)
    contact : (N, 3) m, contact point ``c``: on the tip axis (docs/model.md §7) for a
        continuum run, the probe tip for a rigid one
    load_B : (N, 6) or None, tip load [F_t (N), M_t (N·m about c)] from the base readings
    load_T : (N, 6) or None, tip load from the tip sensor, in the base frame
    tip_frame : (N, 3, 3) or None, the estimated tip frame R(l_m)
    est_status : (N,) int or None; non-zero samples are excluded by the imaging
    pressures : (N, 3) Pa or None, the pressures the estimate used (offsets removed)
    base_wrench : (N, 6) or None, the base readings it used (tared)
    cov_B : (N, 2, 9, 9) or None, covariance of (contact, load_B) per sample, white and
        per-run offset parts (docs/uncertainty.md)
    tare_note : what the tare removed (for the report)
    pressure_fit : the pressure offsets fitted on the free-air stretch
        (docs/model.md §9.1), or None
    sphere_radius : m, the tip sphere's radius (0: a point tip, or the rigid probe)
    truth : the twin's ground truth (default: the run's), name -> (N,)
    """

    run: RunData
    contact: np.ndarray
    load_B: np.ndarray | None = None
    load_T: np.ndarray | None = None
    tip_frame: np.ndarray | None = None
    est_status: np.ndarray | None = None
    pressures: np.ndarray | None = None
    base_wrench: np.ndarray | None = None
    cov_B: np.ndarray | None = None
    tare_note: str = ""
    pressure_fit: PressureOffsetFit | None = None
    sphere_radius: float = 0.0
    truth: Mapping[str, np.ndarray] = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.truth is None:
            object.__setattr__(self, "truth", dict(self.run.truth))

    # the manifest's facts and the raw time base, read through
    @property
    def name(self) -> str:
        return self.run.name

    @property
    def scenario(self) -> str:
        return self.run.info.scenario

    @property
    def repeat(self) -> int:
        return self.run.info.repeat

    @property
    def probe(self) -> str:
        return self.run.info.probe

    @property
    def pass_x(self) -> float:
        return self.run.info.pass_x

    @property
    def line_x(self) -> float | None:
        return self.run.info.line_x

    @property
    def indentation(self) -> float | None:
        return self.run.info.indentation

    @property
    def t(self) -> np.ndarray:
        return self.run.t

    @property
    def slider_y(self) -> np.ndarray:
        return self.run.slider_y

    @property
    def sim_status(self) -> np.ndarray | None:
        return self.run.sim_status

    @property
    def primary(self) -> np.ndarray | None:
        """The tip load the imaging uses: B for a continuum probe, T for a rigid one."""
        return self.load_B if self.probe == "continuum" else self.load_T
