"""Settings of the imaging pipeline: every pre-processing and estimation choice.

The settings are grouped by stage (:mod:`.settings_groups`): ``experiment``,
``estimation`` (the estimation stage's :class:`~palpate.estimation.EstimationSettings`),
``trim``, ``smoothing``, ``grid``, ``stiffness``, ``maps``, ``detection``, ``coef``,
``hump``, ``output``; ``preset`` and ``confidence`` are top-level. A settings file has one
TOML table per group; ``--set`` takes dotted keys (``smoothing.window=50``). A key of
the flat layout before issue 16 (``smoothing_window``) is refused with its new name
(:data:`MOVED`), like any unknown key. The settings used are written to the output
(``settings.json`` and the HTML report), grouped the same way.

Build with ``ImagingSettings(smoothing={"window": 50})`` or :func:`settings_from_mapping`;
a bad value raises :class:`ImagingSettingsError` whose message names the file and key.
"""

from __future__ import annotations

import difflib
import json
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, ValidationError, model_validator

from ..config import StrictModel, format_validation
from ..estimation.settings import EstimationSettings
from .settings_groups import (
    CoefSettings,
    DetectionSettings,
    ExperimentSettings,
    GridSettings,
    HumpSettings,
    MapSettings,
    OutputSettings,
    SmoothingSettings,
    StiffnessSettings,
    TrimSettings,
)

__all__ = ["ImagingSettings", "ImagingSettingsError", "PRESETS", "MOVED", "GROUPS", "settings_from_mapping",
           "load_settings", "parse_overrides", "for_sweeps"]


class ImagingSettingsError(ValueError):
    """Settings that cannot be used; the message names the key."""


#: the named presets: the settings each one fixes (unless given explicitly), by group
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    # docs/model.md §9.1: contact at the sphere's lowest point, Hertz surface fit,
    # per-run pressure offsets from the free-air stretch
    "default": {"stiffness": {"contact_point": "sphere", "surface_exponent": 1.5},
                "estimation": {"pressure_offsets": True}},
    # docs/model.md §9 as the paper defines it: contact on the tip axis, the linear
    # surface formula e = d + F_tz/k*_z, the pressures as read
    "paper": {"stiffness": {"contact_point": "axis", "surface_exponent": 1.0},
              "estimation": {"pressure_offsets": False}},
}

#: the groups (tables) and their models
GROUPS: dict[str, type[StrictModel]] = {
    "experiment": ExperimentSettings, "estimation": EstimationSettings, "trim": TrimSettings,
    "smoothing": SmoothingSettings, "grid": GridSettings, "stiffness": StiffnessSettings,
    "maps": MapSettings, "detection": DetectionSettings, "coef": CoefSettings,
    "hump": HumpSettings, "output": OutputSettings,
}

#: the flat keys before the settings were grouped (issue 16) -> their dotted key now;
#: refused with this name, not mapped, so that one file has one meaning
MOVED: dict[str, str] = {
    "surface_height": "experiment.surface_height", "sample_rate": "experiment.sample_rate",
    "slider_speed": "experiment.slider_speed", "rigid_scenario": "experiment.rigid_scenario",
    "truth_surface": "experiment.truth_surface",
    "tare": "estimation.tare", "tare_margin_s": "estimation.tare_margin_s",
    "tare_min_samples": "estimation.tare_min_samples",
    "pressure_offsets": "estimation.pressure_offsets", "free_air_min_s": "estimation.free_air_min_s",
    "free_air_span_min": "estimation.free_air_span_min", "baseline_s": "estimation.baseline_s",
    "onset_sigma": "estimation.onset_sigma", "onset_force_floor": "estimation.onset_force_floor",
    "onset_pressure_floor": "estimation.onset_pressure_floor",
    "onset_persist_s": "estimation.onset_persist_s",
    "contact_detection": "trim.detect", "settle_window_s": "trim.settle_window_s",
    "settle_pressure_tol": "trim.settle_pressure_tol", "settle_force_tol": "trim.settle_force_tol",
    "transient_min_s": "trim.transient_min_s", "transient_extra_s": "trim.transient_extra_s",
    "trim_end_s": "trim.end_s", "manual_trim": "trim.manual",
    "smoothing": "smoothing.method", "smoothing_window": "smoothing.window",
    "savgol_order": "smoothing.savgol_order", "smooth_truth": "smoothing.truth",
    "grid_step": "grid.step", "grid_range": "grid.range", "y_range": "grid.y_range",
    "min_overlap": "grid.min_overlap", "max_gap": "grid.max_gap",
    "min_indentation": "stiffness.min_indentation",
    "min_delta_indentation": "stiffness.min_delta_indentation",
    "contact_point": "stiffness.contact_point", "surface_exponent": "stiffness.surface_exponent",
    "pair_max_dx": "stiffness.pair_max_dx", "pairs": "stiffness.pairs",
    "combine_scenarios": "stiffness.combine_scenarios",
    "map_follow_tip": "maps.follow_tip", "map_x_step": "maps.x_step", "map_min_runs": "maps.min_runs",
    "detection_map": "detection.map", "detection_min_extent": "detection.min_extent",
    "detection_sigma": "detection.sigma", "detection_min_rel": "detection.min_rel",
    "ky_sigma": "detection.ky_sigma", "ky_lead_max": "detection.ky_lead_max",
    "detection_threshold": "detection.threshold", "false_alarm_rate": "detection.false_alarm_rate",
    "detection_calibration": "detection.calibration", "bootstrap": "detection.bootstrap",
    "localise": "detection.localise", "second_look_sigma": "detection.second_look_sigma",
    "coef_scenarios": "coef.scenarios", "coef_max_dx": "coef.max_dx", "coef_x_step": "coef.x_step",
    "coef_background": "coef.background", "noise_corr_length": "coef.noise_corr_length",
    "nut_templates": "coef.nut_templates", "coef_edge": "coef.edge",
    "coef_min_coverage": "coef.min_coverage",
    "hump_test": "hump.test", "depth_ratio_min": "hump.depth_ratio_min",
    "hump_min_height": "hump.min_height", "confirm_ratio": "hump.confirm_ratio",
    "figure_formats": "output.formats", "dpi": "output.dpi", "embed_figures": "output.embed",
    "example_scenario": "output.example_scenario",
}


def _as_dict(v: Any) -> Any:
    """A group given as a model: its explicitly set keys (a preset fills the rest)."""
    return v.model_dump(exclude_unset=True) if isinstance(v, BaseModel) else v


def _moved_keys(data: dict[str, Any]) -> None:
    """Refuse the flat keys of before the grouping, naming the key and its new name."""
    for key, val in data.items():
        new = MOVED.get(key)
        if new is None or (key in GROUPS and isinstance(val, (dict, BaseModel))):
            continue  # `smoothing` is both an old key (a method) and a group (a table)
        raise ValueError(f"{key}: settings are grouped now (docs/imaging.md): this key is "
                         f"`{new}` ([{new.split('.')[0]}] table in a file, --set {new}=...)")


class ImagingSettings(StrictModel):
    """All choices of the imaging pipeline, one group per stage (SI units: m, s, N, Pa).

    See :mod:`.settings_groups` for each group's fields and ``docs/imaging.md`` for their
    reasoning. ``preset`` names a set of definitions (``default`` = docs/model.md §9.1,
    ``paper`` = §9); fields given explicitly win over the preset.
    """

    preset: Literal["default", "paper"] = Field(
        "default", description="named definitions: default = docs/model.md §9.1 (sphere "
        "contact point, Hertz surface, pressure offsets from free air); paper = §9 (axis "
        "contact point, linear surface, pressures as read)")
    confidence: bool = Field(False, description="carry the per-sample σ (robot [noise]) to "
                             "σ maps of k_z, k_y and the nodule's model significance")
    experiment: ExperimentSettings = ExperimentSettings()
    estimation: EstimationSettings = Field(
        EstimationSettings(), description="the estimation stage: tare, pressure offsets and "
        "the contact onset (its covariance is also on when confidence or a kalman/rts "
        "smoothing needs it, see for_estimation)")
    trim: TrimSettings = TrimSettings()
    smoothing: SmoothingSettings = SmoothingSettings()
    grid: GridSettings = GridSettings()
    stiffness: StiffnessSettings = StiffnessSettings()
    maps: MapSettings = MapSettings()
    detection: DetectionSettings = DetectionSettings()
    coef: CoefSettings = CoefSettings()
    hump: HumpSettings = HumpSettings()
    output: OutputSettings = OutputSettings()

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        _moved_keys(data)
        name = data.get("preset", "default")
        if name in PRESETS:
            data = dict(data)
            for group, fixed in PRESETS[name].items():
                given = _as_dict(data.get(group, {}))
                if isinstance(given, dict):
                    data[group] = {**fixed, **given}
        return data

    @property
    def for_estimation(self) -> EstimationSettings:
        """The estimation stage's settings: the ``estimation`` group, with the covariance
        on when the smoothing (kalman, rts) or the σ maps (``confidence``) need it."""
        cov = self.estimation.covariance or self.confidence or self.smoothing.method in ("kalman", "rts")
        return self.estimation.model_copy(update={"covariance": cov})

    def to_json_dict(self) -> dict[str, Any]:
        """The settings as plain JSON types, grouped as in a settings file (tuples become lists)."""
        return json.loads(self.model_dump_json())


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` on top of ``base``, group by group (a group's other keys are kept)."""
    out = dict(base)
    for k, v in over.items():
        v = _as_dict(v)
        out[k] = {**out[k], **v} if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def settings_from_mapping(data: dict[str, Any] | None = None, source: str = "settings",
                          base: ImagingSettings | None = None) -> ImagingSettings:
    """Validate ``data`` (grouped, as a settings file; optionally on top of ``base``);
    errors name ``source`` and the dotted key (:class:`ImagingSettingsError`)."""
    data = dict(data or {})
    merged = base.model_dump(exclude_unset=True) if base is not None else {}
    if "preset" in data:
        # a new preset replaces what the base's preset fixed, unless given here
        for name in PRESETS:
            for group, fixed in PRESETS[name].items():
                g = merged.get(group)
                if isinstance(g, dict):
                    given = _as_dict(data.get(group))
                    merged[group] = {k: v for k, v in g.items()
                                     if k not in fixed or (isinstance(given, dict) and k in given)}
    merged = _merge(merged, data)
    try:
        return ImagingSettings.model_validate(merged)
    except ValidationError as err:
        raise ImagingSettingsError(format_validation(err, source)) from None


def load_settings(path: str | Path) -> ImagingSettings:
    """Read settings from a TOML or JSON file (one table per group, as ``settings.json``)."""
    p = Path(path)
    if not p.is_file():
        raise ImagingSettingsError(f"{p}: settings file not found")
    text = p.read_text()
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as err:
        raise ImagingSettingsError(f"{p}: cannot parse settings: {err}") from None
    return settings_from_mapping(data, str(p))


def _known_keys() -> list[str]:
    top = [k for k in ImagingSettings.model_fields if k not in GROUPS]
    return top + [f"{g}.{f}" for g, m in GROUPS.items() for f in m.model_fields]


def parse_overrides(items: list[str], base: ImagingSettings | None = None) -> ImagingSettings:
    """Apply ``KEY=VALUE`` overrides, ``KEY`` dotted (``smoothing.window``) or top-level
    (``preset``, ``confidence``); VALUE parsed as JSON, else taken as a string."""
    data: dict[str, Any] = {}
    known = _known_keys()
    for item in items:
        key, sep, val = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ImagingSettingsError(f"--set {item!r}: expected KEY=VALUE")
        if key in MOVED and key not in known:
            raise ImagingSettingsError(f"--set {item!r}: [{key}] settings are grouped now: "
                                       f"use --set {MOVED[key]}={val}")
        if key not in known:
            close = difflib.get_close_matches(key, known, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ImagingSettingsError(f"--set {item!r}: [{key}] unknown setting{hint} "
                                       "(keys: docs/imaging.md, or a settings.json written by palpate image)")
        try:
            value = json.loads(val)
        except json.JSONDecodeError:
            value = val
        group, _, field = key.rpartition(".")
        if group:
            data.setdefault(group, {})[field] = value
        else:
            data[field] = value
    return settings_from_mapping(data, "--set", base)


def for_sweeps(s: ImagingSettings, scenarios) -> ImagingSettings:
    """The settings for force-controlled sweeps whose set-points are the scenarios
    ``scenarios`` (``sweep-0.2N``, ...; docs/control.md §7): unless given explicitly, the
    pairs for ``k*`` are every two of them, the C map fits them all, the nut is placed at
    the matched filter's centre (``detection.localise = "filter"``: the controller holds
    the contact point on its lane, so there is no free sideways push to read; for the same
    reason the excess-push channel is off, ``coef.push_scale = None``) and the
    figures show the last by name (a sweep's runs are smoothed along y_t, ``smoothing.sweep_length``,
    in :mod:`.profiles`). The slider's scenario names (``I``, ``II``, ``III``) mean nothing to a sweep. No
    scenario: ``s`` unchanged."""
    names = sorted(set(scenarios))
    if not names:
        return s
    upd = {}
    if "pairs" not in s.stiffness.model_fields_set:
        pairs = tuple((a, b) for i, a in enumerate(names) for b in names[i + 1:])
        upd["stiffness"] = s.stiffness.model_copy(update={"pairs": pairs})
    coef = {}
    if "scenarios" not in s.coef.model_fields_set:
        coef["scenarios"] = tuple(names)
    if "push_scale" not in s.coef.model_fields_set:
        # the excess push (rule v4) reads the free sideways push too: on a sweep it would
        # read the controller's tracking error, and it has no null calibration there
        coef["push_scale"] = None
    if coef:
        upd["coef"] = s.coef.model_copy(update=coef)
    if "localise" not in s.detection.model_fields_set:
        # the push localisation reads the tip's free sideways deflection (a slider run's);
        # a sweep's controller servoes the contact point onto its lane, so what is left of
        # the push is its tracking error: the matched filter's own centre places the nut
        upd["detection"] = s.detection.model_copy(update={"localise": "filter"})
    if "example_scenario" not in s.output.model_fields_set:
        upd["output"] = s.output.model_copy(update={"example_scenario": names[-1]})
    return s.model_copy(update=upd) if upd else s
