"""The records the imaging stages pass along: runs in, profiles, pairs, maps, Table I
rows, the nodule detection and the whole result out (paper §II-B, §III; docs/model.md §9).

Channel and map names are ``<quantity>_<source>`` (``kz_B``, ``ky_star_T``, ``fz_true``),
built with :meth:`Source.key`; the sources are :class:`Source`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from ..io.columns import TRUTH_COLUMNS
from .preprocess import ContactWindow
from .settings import ImagingSettings
from .stats import Stat

if TYPE_CHECKING:
    from .free_air import PressureOffsetFit
    from .metrics import Metrics

__all__ = ["Source", "RunData", "RunProfile", "PairProfile", "Maps", "TableRow",
           "NoduleDetection", "ImagingCore", "TRUTH_COLUMNS", "ALL_SCENARIOS", "sem_key"]


class Source(StrEnum):
    """Where a tip load (and so a channel or map) comes from.

    ``B`` = estimated from the base readings (the paper's method), ``T`` = the tip
    sensor transformed to the base frame with the estimated tip frame, ``R`` = the rigid
    probe (its sensor, scenario IV), ``TRUE`` = the simulator's ground truth.
    """

    B = "B"
    T = "T"
    R = "R"
    TRUE = "true"

    def key(self, quantity: str) -> str:
        """Channel or map name of ``quantity`` from this source: ``Source.B.key("kz")``
        is ``"kz_B"``."""
        return f"{quantity}_{self.value}"


def sem_key(name: str) -> str:
    """Name of the standard-error map of map ``name``."""
    return f"sem_{name}"


#: name of the fit over all continuum scenarios together (a "pair" of K >= 3 runs)
ALL_SCENARIOS = "all"



@dataclass
class RunData:
    """One probing run as arrays (the input of the core). SI units, base frame.

    Attributes
    ----------
    name : str, run file name (used in messages)
    scenario : str, e.g. ``"I"``; repeat : int; probe : ``"continuum" | "rigid"``
    pass_x : float, m, offset of the pass across the phantom
    t : (N,) s
    slider_y : (N,) m, phantom displacement ``s_y``
    contact : (N, 3) m, contact point ``c`` (estimated; the probe tip for a rigid probe)
    load_B : (N, 6) or None, tip load [F_t (N), M_t (N·m about c)] from the base readings
    load_T : (N, 6) or None, tip load from the tip sensor, in the base frame
    pressures : (N, 3) Pa or None;  base_wrench : (N, 6) or None (raw base readings)
    sim_status, est_status : (N,) int or None; non-zero samples are excluded and counted
    truth : dict column name -> (N,) for the ``true_*`` columns present
    indentation : m, the rigid probe's set indentation (manifest), or None
    line_x : m, the phantom line x_t the pass follows (manifest ``line_x``), or None:
        then the run's median x_t groups it with the runs of the same line
    tare_note : what the shell's tare removed (for the report)
    pressure_fit : the pressure offsets fitted on the free-air stretch
        (docs/model.md §9.1), or None
    cov_B : (N, 2, 9, 9) or None, covariance of (contact, load_B) per sample, white and
        per-run offset parts (:mod:`palpate.imaging.confidence`)
    """

    name: str
    scenario: str
    repeat: int
    probe: str
    pass_x: float
    t: np.ndarray
    slider_y: np.ndarray
    contact: np.ndarray
    load_B: np.ndarray | None = None
    load_T: np.ndarray | None = None
    pressures: np.ndarray | None = None
    base_wrench: np.ndarray | None = None
    sim_status: np.ndarray | None = None
    est_status: np.ndarray | None = None
    truth: dict[str, np.ndarray] = field(default_factory=dict)
    indentation: float | None = None
    line_x: float | None = None
    tare_note: str = ""
    pressure_fit: PressureOffsetFit | None = None
    cov_B: np.ndarray | None = None

    @property
    def primary(self) -> np.ndarray | None:
        """The tip load the imaging uses: B for a continuum probe, T for a rigid one."""
        return self.load_B if self.probe == "continuum" else self.load_T


@dataclass
class RunProfile:
    """One run after pre-processing, on the common grid.

    ``channels`` maps names to (G,) arrays: ``x`` (x_t), ``d`` (indentation), ``fx_B``
    ``fy_B fz_B mx_B my_B mz_B``, the same with ``_T``, ``ky_B kz_B ky_T kz_T``,
    ``fbx fby fbz mbx mby mbz`` (base readings), ``p1 p2 p3``, and truth ``d_true``,
    ``fx_true fy_true fz_true``, ``kz_true ky_true surface_true`` where present.
    """

    run: RunData
    window: ContactWindow
    n_samples: int
    n_excluded: dict[str, int]
    channels: dict[str, np.ndarray]
    y_range: tuple[float, float]
    notes: list[str]
    used: bool = True
    pass_index: int = 0


@dataclass
class PairProfile:
    """``k*`` and ``e`` from two scenarios (or the rigid probe's indentations).

    ``channels`` maps ``ky_star_B kz_star_B e_B`` (and ``_T``), the truth ``kz_true
    ky_true`` (the same two-run formula applied to the true tip loads and contact
    points: what ideal sensors and estimator would give), ``surface_true`` (mean of the
    runs' true surface), ``e_ideal`` (e from the true loads and contact points) and
    ``dd`` (indentation spread) to (R, G) arrays, one row per matched repeat.
    """

    name: str
    pass_index: int
    pass_x: float
    members: list[tuple[str, ...]]
    channels: dict[str, np.ndarray]
    notes: list[str]


@dataclass
class Maps:
    """Maps over (x_t, y_t): ``values[name]`` is (P, G); ``x`` (P,), ``y`` (G,) in m.

    Names: ``kz_B ky_B kz_T ky_T`` (mean flat-surface k over continuum runs),
    ``kz_star_B ky_star_B e_B`` (+ ``_T``; mean over pairs), ``kz_R ky_R kz_star_R
    ky_star_R e_R`` (rigid probe), truth ``kz_true ky_true surface_true`` (continuum
    runs), ``kz_star_true ky_star_true e_true`` (pairs), ``kz_R_true ...`` (rigid), and
    ``sem_<name>`` (standard error of each map value) for the detection's noise level.
    Scenarios (or rigid indentations) are combined with inverse-variance weights; the
    truth maps use the weights of the estimate they are compared with. A map that
    follows the tip has one row per x_t bin (``x_bins`` centres, ``x_step`` wide; ``x``
    is the mean x_t of the samples in each); otherwise one row per pass.
    """

    x: np.ndarray
    y: np.ndarray
    values: dict[str, np.ndarray]
    x_bins: np.ndarray | None = None
    x_step: float | None = None

    def rows_of(self, x: np.ndarray) -> np.ndarray | None:
        """Map row of each x_t (-1: outside) when the map follows the tip, else None."""
        if self.x_bins is None or self.x_step is None or not len(self.x_bins):
            return None
        idx = np.floor((np.asarray(x, float) - self.x_bins[0]) / self.x_step + 0.5)
        ok = np.isfinite(idx) & (idx >= 0) & (idx < len(self.x_bins))
        return np.where(ok, np.where(ok, idx, 0), -1).astype(int)


@dataclass(frozen=True)
class TableRow:
    """One quantity in one scenario of Table I (SI values; ``unit`` for display)."""

    group: str
    quantity: str
    unit: str
    scenario: str
    stat: Stat


@dataclass
class ImagingCore:
    """Everything the core computes (see :func:`process_runs`)."""

    settings: ImagingSettings
    surface_height: float
    grid: np.ndarray
    passes: np.ndarray
    runs: list[RunProfile]
    pairs: list[PairProfile]
    table: list[TableRow]
    pair_table: list[TableRow]
    maps: Maps
    nodule: NoduleDetection
    true_nodule: tuple[float, float] | None
    metrics: Metrics
    warnings: list[str]
    excluded: dict[str, int]
    #: detection_map = matched: per continuum source, the C maps and the matched filter's
    #: decision (:class:`~palpate.imaging.detect_coef.CoefDetection`)
    coef: dict = field(default_factory=dict)


@dataclass(frozen=True)
class NoduleDetection:
    """Result of :func:`detect_nodule` (lengths in m, stiffness in N/m).

    Attributes
    ----------
    detected : bool
    centre : (x_t, y_t) or None
    extent : (x, y) full widths at half contrast, or None; x is None with one pass
    confidence : float in [0, 1] (also given when nothing is detected)
    peak : (x_t, y_t) of the map's maximum
    peak_value, background, noise : N/m
    contrast : peak contrast relative to the background, (peak - b)/b
    z : peak contrast in units of the noise
    map_name : which map was used
    ky_peak_y : y_t of the k_y maximum in the nodule's pass(es) (mean), or None
    ky_lead : centre y minus ``ky_peak_y`` [m] (> 0: k_y peaks before), or None
    ky_precedes : the paper's finding holds here (k_y peaks within ``ky_lead_max``
        before the centre), or None without a k_y map
    reason : one sentence on why it was (not) detected
    centre_sigma : (σ_x, σ_y) [m] of the centre, or None; ``centre_sigma_method`` says
        how it was found (a bootstrap over the repeats)
    bootstrap_rate : fraction of the bootstrap draws in which the k_z peak passed
    """

    detected: bool
    centre: tuple[float, float] | None
    extent: tuple[float | None, float] | None
    confidence: float
    peak: tuple[float, float] | None
    peak_value: float
    background: float
    noise: float
    contrast: float
    z: float
    map_name: str
    ky_peak_y: float | None
    ky_lead: float | None
    ky_precedes: bool | None
    reason: str
    centre_sigma: tuple[float, float] | None = None
    centre_sigma_method: str = ""
    bootstrap_rate: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)
