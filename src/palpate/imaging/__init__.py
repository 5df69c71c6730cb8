"""Stiffness imaging from probing runs (paper §II-B, §III; docs/model.md §9).

The functional core (:func:`process_runs`) works on runs already estimated
(:func:`palpate.estimation.estimate_runs`); :class:`ImagingResult` holds what an
imaging produced. Writing tables, figures and the report is the app's job
(:func:`palpate.app.image.image_experiment`). Importing this package imports neither the
Cosserat core (:mod:`palpate.rod`) nor matplotlib.
"""

from .core import ImagingCore, ImagingInputError, paper_comparison, process_runs
from .detect import detect_nodule, detect_probe
from .estimates import (
    flat_stiffness,
    indentation_fit,
    pair_stiffness,
    phantom_coordinates,
    surface_depth,
)
from .metrics import Metrics, NoduleSummary, ProbeDetection, StiffnessError, SurfaceError
from .paper_figures import PaperComparison, comparison_from_maps
from .preprocess import common_grid, resample, smooth
from .result import ImagingResult
from .settings import ImagingSettings, ImagingSettingsError, load_settings, parse_overrides, settings_from_mapping
from .stats import mean_abs_error, mstd
from .types import (
    ALL_SCENARIOS,
    Maps,
    NoduleDetection,
    PairProfile,
    RunProfile,
    Source,
    TableRow,
)

__all__ = [
    "ImagingResult", "ImagingInputError", "process_runs", "ImagingCore", "RunProfile", "PairProfile", "Maps",
    "TableRow", "Source", "ALL_SCENARIOS",
    "Metrics", "SurfaceError", "StiffnessError", "NoduleSummary", "ProbeDetection",
    "ImagingSettings", "ImagingSettingsError", "load_settings", "parse_overrides",
    "settings_from_mapping",
    "smooth", "resample", "common_grid",
    "phantom_coordinates", "flat_stiffness", "pair_stiffness", "surface_depth",
    "indentation_fit",
    "mstd", "mean_abs_error",
    "NoduleDetection", "detect_nodule", "detect_probe",
    "PaperComparison", "paper_comparison", "comparison_from_maps",
]
