"""What an imaging produced: the computed core, and the files the app wrote for it."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..io.manifest import Manifest
from ..notices import Notices
from .core import ImagingCore
from .settings import ImagingSettings

__all__ = ["ImagingResult", "jsonable"]


@dataclass(frozen=True)
class ImagingResult:
    """What :func:`palpate.app.image.image_experiment` produced; frozen (the app builds
    each stage's copy with :func:`dataclasses.replace`), ``files`` and ``figures``
    read-only mappings.

    Attributes
    ----------
    core : :class:`~palpate.imaging.core.ImagingCore`
        All computed quantities (profiles, pairs, Table I rows, maps, detection).
    out_dir : Path
    files : dict name -> Path of every file written (``report``, ``table1_md``, ...)
    figures : dict figure name -> list of Paths (one per format)
    warnings : :class:`~palpate.notices.Notices`, every problem met, in order (also in the
        report)
    elapsed_s : wall time of the whole imaging [s]
    complete : True when the full report was written
    manifest : the manifest as read (None if it could not be)
    manifest_path : the file it was read from
    links : (label, relative URL) of related reports, shown at the top of this one
    """

    core: ImagingCore
    out_dir: Path
    files: Mapping[str, Path] = field(default_factory=dict)
    figures: Mapping[str, tuple[Path, ...]] = field(default_factory=dict)
    warnings: Notices = field(default_factory=Notices)
    elapsed_s: float = 0.0
    complete: bool = False
    manifest: Manifest | None = None
    manifest_path: Path | None = None
    links: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "files", MappingProxyType(dict(self.files)))
        object.__setattr__(self, "figures", MappingProxyType({k: tuple(v) for k, v in self.figures.items()}))
        object.__setattr__(self, "warnings", Notices(self.warnings))
        object.__setattr__(self, "links", tuple(tuple(x) for x in self.links))

    @property
    def settings(self) -> ImagingSettings:
        return self.core.settings

    @property
    def nodule(self):
        """The :class:`~palpate.imaging.detect.NoduleDetection`."""
        return self.core.nodule

    @property
    def report_path(self) -> Path | None:
        return self.files.get("report")

    def summary(self) -> dict[str, Any]:
        """JSON-ready headline numbers (the demo's ``summary.json`` draws on these).

        Keys: ``tip_force_error_pct`` (per scenario: fx, fy, fz, norm [%], B vs truth),
        ``tip_force_error_pct_vs_T`` (B vs tip sensor), ``surface_error_mm`` (``map``,
        per pair, ``mean_over_pairs``), ``kz_error_pct`` / ``ky_error_pct`` (``map``:
        the primary map vs the truth map, plus ``flat_map``, ``pair_map``, ...),
        ``stiffness_error_pct_by_scenario``, ``nodule`` (detected, centre_m, extent_m,
        confidence, true_centre_m, ky_precedes_kz, ...), ``nodule_error_mm`` (None if no
        detection or no truth), ``excluded_samples``, ``n_warnings``, ``imaging_s``.
        NaN becomes None.
        """
        m = self.core.metrics.to_dict()
        m["n_warnings"] = len(self.warnings)
        m["imaging_s"] = self.elapsed_s
        m["report"] = str(self.files.get("report")) if self.files.get("report") else None
        return jsonable(m)


def jsonable(x):
    """``x`` with numpy scalars, arrays and paths made JSON-ready; NaN and inf become None."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, Path):
        return str(x)
    return x
