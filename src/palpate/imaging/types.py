"""The records the imaging stages pass along: profiles, pairs, maps, Table I rows and the
nodule detection (the runs in are :class:`~palpate.estimation.EstimatedRun`; the whole
result out is :class:`~palpate.imaging.core.ImagingCore`) (paper §II-B, §III; docs/model.md §9).

Channel and map names are ``<quantity>_<source>`` (``kz_B``, ``ky_star_T``, ``fz_true``),
built with :meth:`Source.key`; the sources are :class:`Source`. The records hold them in
a :class:`~palpate.imaging.keys.Channels`, which refuses a name outside the grammar of
:mod:`palpate.imaging.keys`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from enum import StrEnum

import numpy as np

from ..estimation.onset import ContactWindow
from ..estimation.types import EstimatedRun
from ..notices import Notices
from .keys import Channels, is_name
from .stats import Stat

__all__ = ["Source", "RunProfile", "PairProfile", "Maps", "TableRow", "NoduleDetection",
           "ALL_SCENARIOS", "sem_key"]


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
        is ``"kz_B"``; a name outside :mod:`palpate.imaging.keys`' grammar raises KeyError."""
        name = f"{quantity}_{self.value}"
        if not is_name(name):
            raise KeyError(f"{quantity!r} from source {self.value}: {name!r} is not a channel or "
                           "map name (imaging/keys.py)")
        return name


def sem_key(name: str) -> str:
    """Name of the standard-error map of map ``name``."""
    return f"sem_{name}"


#: name of the fit over all continuum scenarios together (a "pair" of K >= 3 runs)
ALL_SCENARIOS = "all"


def _frozen(obj, name: str) -> None:
    """Set ``obj.name`` (a frozen record's mapping of arrays) to a read-only checked
    :class:`~palpate.imaging.keys.Channels`: built once, never changed after."""
    ch = getattr(obj, name)
    if not (isinstance(ch, Channels) and ch._frozen):
        ch = Channels(ch).freeze()  # a wrong name fails loudly; arrays read-only
    object.__setattr__(obj, name, ch)


@dataclass(frozen=True)
class RunProfile:
    """One run after pre-processing, on the common grid; frozen, its channels and their
    arrays read-only (:func:`dataclasses.replace` makes a changed copy).

    ``channels`` maps names to (G,) arrays: ``x`` (x_t), ``d`` (indentation), ``fx_B``
    ``fy_B fz_B mx_B my_B mz_B``, the same with ``_T``, ``ky_B kz_B ky_T kz_T``,
    ``fbx fby fbz mbx mby mbz`` (base readings), ``p1 p2 p3``, and truth ``d_true``,
    ``fx_true fy_true fz_true``, ``kz_true ky_true surface_true`` where present.
    """

    run: EstimatedRun
    window: ContactWindow
    n_samples: int
    n_excluded: Mapping[str, int]
    channels: Mapping[str, np.ndarray]
    y_range: tuple[float, float]
    notes: Notices = field(default_factory=Notices)
    used: bool = True
    pass_index: int = 0

    def __post_init__(self) -> None:
        _frozen(self, "channels")
        object.__setattr__(self, "notes", Notices(self.notes))


@dataclass(frozen=True)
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
    members: tuple[tuple[str, ...], ...]
    channels: Mapping[str, np.ndarray]
    notes: Notices = field(default_factory=Notices)

    def __post_init__(self) -> None:
        _frozen(self, "channels")
        object.__setattr__(self, "members", tuple(tuple(m) for m in self.members))
        object.__setattr__(self, "notes", Notices(self.notes))


@dataclass(frozen=True)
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
    is the mean x_t of the samples in each); otherwise one row per pass. Frozen once
    built: ``values`` and every array are read-only (add maps with :meth:`with_values`).
    """

    x: np.ndarray
    y: np.ndarray
    values: Mapping[str, np.ndarray]
    x_bins: np.ndarray | None = None
    x_step: float | None = None

    def __post_init__(self) -> None:
        _frozen(self, "values")
        for a in (self.x, self.y, self.x_bins):
            if isinstance(a, np.ndarray):
                a.flags.writeable = False

    def with_values(self, more: Mapping[str, np.ndarray]) -> Maps:
        """A copy with ``more`` maps added (a name already present is replaced)."""
        return Maps(self.x, self.y, {**self.values, **more}, self.x_bins, self.x_step)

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
