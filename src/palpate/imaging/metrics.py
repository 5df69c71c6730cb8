"""Metrics stage of the imaging: the headline numbers against the ground truth (tip
force, surface, stiffness maps, nodule), as frozen records. ``Metrics.to_dict()`` is the
JSON-ready form that ``summary.json`` and ``imaging.json`` carry.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .paper_figures import PaperComparison, comparison_from_maps
from .profiles import stack_channel
from .settings import ImagingSettings
from .stats import mean_abs_error, nanmean
from .types import ALL_SCENARIOS, Maps, NoduleDetection, PairProfile, RunProfile, Source, TableRow

__all__ = ["Metrics", "SurfaceError", "StiffnessError", "NoduleSummary", "ProbeDetection",
           "compute_metrics", "probe_detection"]


@dataclass(frozen=True)
class SurfaceError:
    """Mean ``|e − e_true|`` [mm]: the final map, per pair, and with ideal sensors (the
    same fit on the true loads and contact points: the method's own floor)."""

    map: float
    pairs: dict[str, float]
    mean_over_pairs: float
    ideal_sensors_map: float
    ideal_sensors_pairs: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class StiffnessError:
    """Mean relative error [%] of a stiffness map vs its truth map (k_z or k_y)."""

    map: float
    map_kind: str
    flat_map: float
    pair_map: float
    flat_T_map: float
    rigid_map: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class NoduleSummary:
    """The headline detection (lengths in m); ``probe`` = source of its maps."""

    detected: bool
    centre_m: tuple[float, float] | None
    extent_m: tuple[float | None, float] | None
    confidence: float
    true_centre_m: list[float] | None
    ky_precedes_kz: bool | None
    ky_lead_m: float | None
    map: str
    reason: str
    probe: str
    centre_sigma_m: tuple[float, float] | None = None
    centre_sigma_method: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ProbeDetection:
    """One probe's detection; ``error_mm`` from the true centre when both exist."""

    detected: bool
    centre_m: tuple[float, float] | None
    confidence: float
    reason: str
    error_mm: float | None
    centre_sigma_m: tuple[float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Metrics:
    """Headline numbers of one imaging (see ``docs/imaging.md``, "Result").

    Attributes
    ----------
    tip_force_error_pct : scenario -> {fx, fy, fz, norm, mean_abs_N}, B vs truth [%]
    tip_force_error_pct_vs_T : the same, B vs the tip sensor
    surface_error_mm : :class:`SurfaceError`
    indentation_error_mm : mean ``|d_B − d_true|`` [mm], or None without truth
    kz_error_pct, ky_error_pct : :class:`StiffnessError`
    stiffness_error_pct_by_scenario : scenario -> quantity -> % vs truth
    nodule : :class:`NoduleSummary`
    nodule_error_mm : headline centre error [mm], None without detection or truth
    nodule_error_xy_mm : its (x, y) components [mm], or None
    probes : ``B``, ``T``, ``R``, ``ideal_sensors`` -> :class:`ProbeDetection`
        (``to_dict`` names them ``nodule_<key>``)
    excluded_samples : counts by reason, and ``samples`` in total
    paper_comparison : the paper's Fig. 9 figures of these maps
        (:mod:`.paper_figures`), and the same on the truth maps (ideal sensors); None
        without a nodule position (``to_dict`` then leaves them out)

    ``to_dict`` also gives ``continuum_only``: the continuum probe's own detection
    (base readings, scenarios I–III; the rigid probe left out).
    """

    tip_force_error_pct: dict[str, dict[str, float]]
    tip_force_error_pct_vs_T: dict[str, dict[str, float]]
    surface_error_mm: SurfaceError
    indentation_error_mm: float | None
    kz_error_pct: StiffnessError
    ky_error_pct: StiffnessError
    stiffness_error_pct_by_scenario: dict[str, dict[str, float]]
    nodule: NoduleSummary
    nodule_error_mm: float | None
    nodule_error_xy_mm: tuple[float, float] | None
    probes: dict[str, ProbeDetection]
    excluded_samples: dict[str, int]
    paper_comparison: PaperComparison | None = None
    paper_comparison_ideal_sensors: PaperComparison | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (the keys of ``summary.json``'s ``imaging``); absent
        quantities (no truth) are left out, as they always were."""
        out: dict[str, Any] = {
            "tip_force_error_pct": {k: dict(v) for k, v in self.tip_force_error_pct.items()},
            "tip_force_error_pct_vs_T": {k: dict(v) for k, v in
                                         self.tip_force_error_pct_vs_T.items()},
            "surface_error_mm": self.surface_error_mm.to_dict(),
        }
        if self.indentation_error_mm is not None:
            out["indentation_error_mm"] = self.indentation_error_mm
        out["kz_error_pct"] = self.kz_error_pct.to_dict()
        out["ky_error_pct"] = self.ky_error_pct.to_dict()
        out["stiffness_error_pct_by_scenario"] = {
            k: dict(v) for k, v in self.stiffness_error_pct_by_scenario.items()}
        out["nodule"] = self.nodule.to_dict()
        out["nodule_error_mm"] = self.nodule_error_mm
        if self.nodule_error_xy_mm is not None:
            out["nodule_error_xy_mm"] = list(self.nodule_error_xy_mm)
        for k, v in self.probes.items():
            out[f"nodule_{k}"] = v.to_dict()
        out["excluded_samples"] = dict(self.excluded_samples)
        if self.paper_comparison is not None:
            out["paper_comparison"] = self.paper_comparison.to_dict()
        if self.paper_comparison_ideal_sensors is not None:
            out["paper_comparison_ideal_sensors"] = self.paper_comparison_ideal_sensors.to_dict()
        b = self.probes.get("B")
        out["continuum_only"] = {
            "detected": bool(b.detected) if b else False,
            "centre_m": list(b.centre_m) if b and b.centre_m is not None else None,
            "error_mm": b.error_mm if b else None,
            "centre_sigma_m": list(b.centre_sigma_m) if b and b.centre_sigma_m else None}
        return out


def _map_err(maps: Maps, est: str, ref: str) -> float:
    if est not in maps.values or ref not in maps.values:
        return math.nan
    return mean_abs_error(maps.values[est], maps.values[ref])[1]


def _tip_force(core_runs: list[RunProfile], G: int):
    """B vs truth and B vs T, per scenario, on the pre-processed grid."""
    nan = math.nan
    tf_true: dict[str, dict[str, float]] = {}
    tf_T: dict[str, dict[str, float]] = {}
    B = Source.B
    for sc in sorted({r.run.scenario for r in core_runs if r.used and r.run.probe == "continuum"}):
        pr = [r for r in core_runs if r.used and r.run.scenario == sc]
        for ref, dest in ((Source.TRUE, tf_true), (Source.T, tf_T)):
            if not all(ref.key("fz") in r.channels and B.key("fz") in r.channels for r in pr):
                continue
            d: dict[str, float] = {}
            for comp in ("fx", "fy", "fz"):
                d[comp] = mean_abs_error(stack_channel(pr, B.key(comp), G),
                                         stack_channel(pr, ref.key(comp), G))[1]
            # vector: mean |F_B - F_ref| / mean |F_ref|
            FB = np.stack([stack_channel(pr, B.key(c), G) for c in ("fx", "fy", "fz")], -1)
            FR = np.stack([stack_channel(pr, ref.key(c), G) for c in ("fx", "fy", "fz")], -1)
            m = np.isfinite(FB).all(-1) & np.isfinite(FR).all(-1)
            if m.any():
                num = np.linalg.norm(FB - FR, axis=-1)[m].mean()
                den = np.linalg.norm(FR, axis=-1)[m].mean()
                d["norm"] = float(100 * num / den) if den > 0 else nan
                d["mean_abs_N"] = float(num)
            dest[sc] = d
    return tf_true, tf_T


def _surface(pairs: list[PairProfile], maps: Maps, s: ImagingSettings) -> SurfaceError:
    nan = math.nan
    surf: dict[str, float] = {}
    for p_name in dict.fromkeys(p.name for p in pairs):
        pp = [p for p in pairs if p.name == p_name and "e_B" in p.channels
              and "surface_true" in p.channels]
        if pp:
            e = np.concatenate([p.channels["e_B"] for p in pp])
            t = np.concatenate([p.channels["surface_true"] for p in pp])
            surf[p_name] = 1e3 * mean_abs_error(e, t)[0]
        ppR = [p for p in pairs if p.name == p_name and "e_T" in p.channels
               and "surface_true" in p.channels and p.name == s.experiment.rigid_scenario]
        if ppR:
            e = np.concatenate([p.channels["e_T"] for p in ppR])
            t = np.concatenate([p.channels["surface_true"] for p in ppR])
            surf[p_name] = 1e3 * mean_abs_error(e, t)[0]
    cont_surf = [v for k, v in surf.items() if k not in (s.experiment.rigid_scenario, ALL_SCENARIOS)
                 and math.isfinite(v)]
    v = maps.values
    return SurfaceError(
        map=1e3 * mean_abs_error(v["e_B"], v["e_true"])[0]
        if "e_B" in v and "e_true" in v else nan,
        pairs=surf,
        mean_over_pairs=float(np.mean(cont_surf)) if cont_surf else nan,
        # the same estimate from the true loads and contact points: what the method
        # itself (linear/Hertz extrapolation, seating offsets) allows with ideal sensors
        ideal_sensors_map=1e3 * mean_abs_error(v["e_ideal"], v["e_true"])[0]
        if "e_ideal" in v and "e_true" in v else nan,
        ideal_sensors_pairs={
            nm: 1e3 * mean_abs_error(np.concatenate([p.channels["e_ideal"] for p in pp]),
                                     np.concatenate([p.channels["surface_true"] for p in pp]))[0]
            for nm in dict.fromkeys(p.name for p in pairs)
            if (pp := [p for p in pairs if p.name == nm and "e_ideal" in p.channels
                       and "surface_true" in p.channels])},
    )


def _stiffness(maps: Maps, q: str) -> StiffnessError:
    lab = {"kz": "k_z = -F_tz/d", "ky": "k_y = -F_ty/d"}[q]
    B, T, R, TRUE = Source.B, Source.T, Source.R, Source.TRUE
    return StiffnessError(
        map=_map_err(maps, B.key(q), TRUE.key(q)),
        map_kind=f"flat-surface {lab} (B) vs true_{q}",
        flat_map=_map_err(maps, B.key(q), TRUE.key(q)),
        pair_map=_map_err(maps, B.key(f"{q}_star"), TRUE.key(f"{q}_star")),
        flat_T_map=_map_err(maps, T.key(q), TRUE.key(q)),
        rigid_map=_map_err(maps, R.key(q), TRUE.key(R.key(q))),
    )


def probe_detection(n: NoduleDetection, true_nodule: tuple[float, float] | None
                    ) -> ProbeDetection:
    """One probe's detection with its error against the true centre."""
    err = None
    if n.detected and true_nodule is not None:
        err = 1e3 * math.hypot(n.centre[0] - true_nodule[0], n.centre[1] - true_nodule[1])
    return ProbeDetection(n.detected, n.centre, n.confidence, n.reason, err, n.centre_sigma)


def compute_metrics(core_runs: list[RunProfile], pairs: list[PairProfile], maps: Maps,
                    table: list[TableRow], pair_table: list[TableRow],
                    nodule: NoduleDetection, nodule_source: Source | None,
                    true_nodule: tuple[float, float] | None, s: ImagingSettings,
                    probes: dict[str, NoduleDetection], excluded: dict[str, int]) -> Metrics:
    """Headline numbers (the demo's summary.json draws on these).

    ``probes`` maps ``B``, ``T``, ``R``, ``ideal_sensors`` to each detection;
    ``nodule_source`` is the source of the headline ``nodule`` (None: no usable map).
    """
    tf_true, tf_T = _tip_force(core_runs, len(maps.y))
    dd = [p.channels["d"] - p.channels["d_true"] for p in core_runs
          if p.used and "d_true" in p.channels]
    ind = 1e3 * float(nanmean(np.abs(np.concatenate(dd)))) if dd else None
    per_sc: dict[str, dict[str, float]] = {}
    for row in table:
        if row.quantity in ("k_zB", "k_yB") and math.isfinite(row.stat.pct_true):
            per_sc.setdefault(row.scenario, {})[row.quantity] = row.stat.pct_true
    for row in pair_table:
        if row.quantity in ("k*_zB", "k*_yB", "k*_zT") and math.isfinite(row.stat.pct_true):
            per_sc.setdefault(row.scenario, {})[row.quantity] = row.stat.pct_true
    nd = nodule.to_dict()
    summ = NoduleSummary(
        detected=nodule.detected, centre_m=nd["centre"], extent_m=nd["extent"],
        confidence=nodule.confidence, true_centre_m=list(true_nodule) if true_nodule else None,
        ky_precedes_kz=nodule.ky_precedes, ky_lead_m=nodule.ky_lead, map=nodule.map_name,
        reason=nodule.reason, probe=nodule_source.value if nodule_source else "none",
        centre_sigma_m=nodule.centre_sigma, centre_sigma_method=nodule.centre_sigma_method)
    # the Fig. 9 figures are read around the true nodule, else the detected one
    ref = true_nodule or (nodule.centre if nodule.detected else None)
    ref = (float(ref[0]), float(ref[1])) if ref is not None else None
    err = err_xy = None
    if nodule.detected and true_nodule is not None:
        dx = nodule.centre[0] - true_nodule[0]
        dy = nodule.centre[1] - true_nodule[1]
        err = float(1e3 * math.hypot(dx, dy))
        err_xy = (float(1e3 * dx), float(1e3 * dy))
    return Metrics(
        tip_force_error_pct=tf_true, tip_force_error_pct_vs_T=tf_T,
        surface_error_mm=_surface(pairs, maps, s), indentation_error_mm=ind,
        kz_error_pct=_stiffness(maps, "kz"), ky_error_pct=_stiffness(maps, "ky"),
        stiffness_error_pct_by_scenario=per_sc, nodule=summ, nodule_error_mm=err,
        nodule_error_xy_mm=err_xy,
        probes={k: probe_detection(n, true_nodule) for k, n in probes.items()},
        excluded_samples=dict(excluded),
        paper_comparison=comparison_from_maps(maps, ref) if ref else None,
        paper_comparison_ideal_sensors=comparison_from_maps(maps, ref, truth=True) if ref else None)
