"""The functional core of stiffness imaging: per-run arrays in, profiles, pairs,
tables, maps, metrics and the nodule detection out. No file I/O, no plotting.

Data flow (paper §II-B, §III; docs/model.md §9), one module per stage:

1. :mod:`.profiles` — per run: exclude invalid samples (``sim_status`` ≠ 0, estimator
   status ≠ 0, non-finite) -> contact onset and transient -> trim -> smooth -> phantom
   coordinates ``(x_t, y_t, d)``; a common ``y_t`` grid; every run resampled onto it;
   flat-surface ``k_y, k_z`` per run;
2. :mod:`.pairs` — ``k*_y, k*_z`` and the surface ``e`` per scenario pair (and from the
   rigid probe's several indentations);
3. :mod:`.tables` — Table-I statistics; :mod:`.maps` — maps over (x_t, y_t);
4. :mod:`.detect` — the nodule detection per probe; :mod:`.metrics` — the headline
   errors against the ground truth where the runs carry it.

The records they pass along are in :mod:`.types`; channel sources (B, T, R, true) are
:class:`~palpate.imaging.types.Source`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..estimation.types import EstimatedRun
from ..notices import NoticeKind, Notices
from .confidence import sigma_maps
from .detect import bootstrap_centre, detect_probe
from .detect_coef import matched_sources
from .estimates import place_contact
from .maps import build_maps, truth_maps
from .metrics import Metrics, compute_metrics
from .pairs import pair_profiles
from .paper_figures import PaperComparison, comparison_from_maps
from .preprocess import common_grid
from .profiles import check_profiles, grid_channels, pass_groups, prepare_run
from .settings import ImagingSettings, for_sweeps
from .tables import pair_table, run_table
from .types import Maps, NoduleDetection, PairProfile, RunProfile, Source, TableRow

__all__ = ["ImagingCore", "ImagingInputError", "process_runs", "paper_comparison"]


class ImagingInputError(ValueError):
    """An experiment that cannot be imaged at all; the message says why."""


@dataclass(frozen=True)
class ImagingCore:
    """Everything the core computes (see :func:`process_runs`), frozen once built.

    Lengths in m, stiffness in N/m. ``grid`` (G,) is the common y_t grid, ``passes``
    (P,) the x_t of the pass lines; ``warnings`` every stage's
    :class:`~palpate.notices.Notices`, in order. The profiles, pairs and maps are frozen
    records with read-only arrays.
    """

    settings: ImagingSettings
    surface_height: float
    grid: np.ndarray
    passes: np.ndarray
    runs: tuple[RunProfile, ...]
    pairs: tuple[PairProfile, ...]
    table: tuple[TableRow, ...]
    pair_table: tuple[TableRow, ...]
    maps: Maps
    nodule: NoduleDetection
    true_nodule: tuple[float, float] | None
    metrics: Metrics
    warnings: Notices
    excluded: dict[str, int]
    #: detection.map = matched: per continuum source, the C maps and the matched filter's
    #: decision (:class:`~palpate.imaging.detect_coef.CoefDetection`)
    coef: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "warnings", Notices(self.warnings))


def process_runs(runs: Sequence[EstimatedRun], settings: ImagingSettings | None = None, *,
                 surface_height: float = 0.089,
                 true_nodule: tuple[float, float] | None = None,
                 warnings: Notices | None = None) -> ImagingCore:
    """Run the imaging core on in-memory runs.

    Parameters
    ----------
    runs : the estimated runs (:func:`palpate.estimation.estimate_runs`)
    settings : :class:`ImagingSettings` (defaults if None)
    surface_height : m, ``h`` (``settings.experiment.surface_height`` wins when set)
    true_nodule : (x_t, y_t) m, the true nodule centre if known
    warnings : the earlier stages' :class:`~palpate.notices.Notices`, carried into the result

    Returns
    -------
    :class:`ImagingCore`. Never raises for bad data: problems become notices, and the
    affected quantities are NaN or absent.
    """
    s = settings or ImagingSettings()
    # force-controlled sweeps: their set-points are the scenarios (docs/control.md §7)
    s = for_sweeps(s, [r.scenario for r in runs if r.run.control_phase is not None and r.probe == "continuum"])
    h = s.experiment.surface_height if s.experiment.surface_height is not None else surface_height
    warns = Notices(warnings or ())
    # the contact point the maps use (docs/model.md §9.1: the sphere's lowest point)
    runs = [place_contact(r, s.stiffness.contact_point, h) for r in runs]
    excluded = {"sim_status": 0, "est_status": 0, "non_finite": 0, "trimmed": 0,
                "samples": 0}
    prepared = []
    for r in runs:
        prep, notes = prepare_run(r, s, h)
        warns += notes
        for k in ("sim_status", "est_status", "non_finite", "trimmed"):
            excluded[k] += prep.counts[k]
        excluded["samples"] += len(r.t)
        prepared.append(prep)
    passes, pidx = pass_groups([p.line_key for p in prepared])
    prepared = [replace(p, pass_index=pi) for p, pi in zip(prepared, pidx, strict=True)]
    gc = common_grid([p.y_range for p in prepared], s.grid.step, s.grid.range, s.grid.min_overlap,
                     s.grid.y_range, [p.run.name for p in prepared])
    warns += gc.notes
    grid = gc.grid
    G = len(grid)
    profiles: list[RunProfile] = []
    for i, p in enumerate(prepared):
        gch, notes = grid_channels(p, grid, s) if G else ({}, Notices())
        warns += notes
        used = i not in gc.excluded and G > 0
        profiles.append(RunProfile(p.run, p.window, len(p.run.t), p.counts, gch, p.y_range,
                                   Notices(), used, p.pass_index))
    if G == 0:
        warns += Notices.one(NoticeKind.NOTHING, "no run has usable contact samples: nothing to image")
    # NaN estimates after all that: say so
    profiles, notes = check_profiles(profiles, s)
    warns += notes
    pairs, notes = pair_profiles(profiles, s, G, len(passes), passes)
    warns += notes
    scen = list(dict.fromkeys(sorted({r.scenario for r in runs},
                                     key=lambda x: (len(x), x))))
    table = run_table(profiles, scen, G, len(passes))
    ptable = pair_table(pairs)
    maps = build_maps(profiles, pairs, passes, grid, s)
    maps = maps.with_values(sigma_maps(profiles, len(passes), G, pairs, s.experiment.rigid_scenario))
    # per probe: the continuum probe from its base readings (B, the method), its tip
    # sensor (T, a reference only), the rigid probe (R); the headline is the more
    # confident confirmed detection of B and R (B on a tie)
    by_src = {src: detect_probe(profiles, pairs, maps, s, src)
              for src in (Source.B, Source.T, Source.R)
              if src.key("kz") in maps.values or src.key("kz_star") in maps.values}
    # detection.map = matched: the continuum probe's C map and matched filter (issue 17)
    coef = matched_sources(profiles, maps, s, by_src)
    found = [by_src[k] for k in (Source.B, Source.R) if k in by_src and by_src[k][0].detected]
    head = max(found, key=lambda n: n[0].confidence) if found else None
    if coef and Source.R in by_src and by_src[Source.R][0].detected:
        # the matched detection's confidence (logistic of T over its threshold) is on no
        # common scale with the paper policy's: the rigid probe, the reference, heads
        head = by_src[Source.R]
    if head is None:
        head = next((by_src[k] for k in (Source.B, Source.R, Source.T) if k in by_src),
                    None) or detect_probe(profiles, pairs, maps, s)
    # the centre's uncertainty: a bootstrap over the repeats, for each detection
    for src, (n, used_src) in list(by_src.items()):
        if n.detected and used_src is not None and s.detection.bootstrap and n.centre_sigma is None:
            sig, rate, how = bootstrap_centre(profiles, passes, grid, s, used_src, s.detection.bootstrap)
            by_src[src] = (replace(n, centre_sigma=sig, centre_sigma_method=how,
                                   bootstrap_rate=rate), used_src)
            if head[0] is n:
                head = by_src[src]
    nod, nod_src = head
    # diagnostics: each probe's detection, and the same detection with ideal sensors
    probes = {src.value: n for src, (n, _) in by_src.items()}
    tm = truth_maps(maps)
    if Source.B.key("kz") in tm.values:
        probes["ideal_sensors"] = detect_probe([], [], tm, s, Source.B)[0]
    metrics = compute_metrics(profiles, pairs, maps, table, ptable, nod, nod_src, true_nodule,
                              s, probes, excluded)
    return ImagingCore(s, h, grid, passes, tuple(profiles), tuple(pairs), tuple(table),
                       tuple(ptable), maps, nod, true_nodule, metrics, warns, excluded, coef)


def paper_comparison(core: ImagingCore, *, truth: bool = False) -> PaperComparison:
    """The paper's Fig. 9 figures of an imaging result (see the module docstring).

    The nodule position is ``core.true_nodule`` when known, else the detected centre;
    with neither, every figure is NaN.
    """
    centre = core.true_nodule
    if centre is None and core.nodule.detected:
        centre = core.nodule.centre
    if centre is None:
        nan = math.nan
        return PaperComparison(nan, nan, nan, nan, nan, nan)
    return comparison_from_maps(core.maps, (float(centre[0]), float(centre[1])), truth=truth)

