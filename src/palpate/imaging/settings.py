"""Settings of the imaging pipeline: every pre-processing and estimation choice.

Each field defaults to the paper's choice (Sadati et al., RA-L 2020, §III) where the
paper makes one, and to a documented choice of ours where it does not. The settings
actually used are written to the output (``settings.json`` and the HTML report).

Build with ``ImagingSettings(**overrides)`` or :func:`settings_from_mapping`; a bad
value raises :class:`ImagingSettingsError` whose message names the key.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, model_validator

from ..config import StrictModel, format_validation
from ..estimation.settings import EstimationSettings

__all__ = ["ImagingSettings", "ImagingSettingsError", "PRESETS", "settings_from_mapping", "load_settings",
           "parse_overrides"]


class ImagingSettingsError(ValueError):
    """Settings that cannot be used; the message names the key."""


#: the named presets: the settings each one fixes (unless given explicitly)
PRESETS: dict[str, dict[str, Any]] = {
    # docs/model.md §9.1: contact at the sphere's lowest point, Hertz surface fit,
    # per-run pressure offsets from the free-air stretch
    "default": {"contact_point": "sphere", "surface_exponent": 1.5, "pressure_offsets": True},
    # docs/model.md §9 as the paper defines it: contact on the tip axis, the linear
    # surface formula e = d + F_tz/k*_z, the pressures as read
    "paper": {"contact_point": "axis", "surface_exponent": 1.0, "pressure_offsets": False},
}


class ImagingSettings(StrictModel):
    """All choices of the imaging pipeline (SI units: m, s, N, Pa).

    Attributes are grouped by stage; see ``docs/imaging.md`` for each one's reasoning.
    ``preset`` names a set of definitions (``default`` = docs/model.md §9.1, ``paper`` =
    §9); fields given explicitly win over the preset.
    """

    preset: Literal["default", "paper"] = Field(
        "default", description="named definitions: default = docs/model.md §9.1 (sphere "
        "contact point, Hertz surface, pressure offsets from free air); paper = §9 (axis "
        "contact point, linear surface, pressures as read)")

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        if isinstance(data, dict):
            name = data.get("preset", "default")
            if name in PRESETS:
                data = {**PRESETS[name], **data}
        return data

    # --- geometry -------------------------------------------------------------------
    surface_height: float | None = Field(
        None, gt=0, description="h [m], nominal surface plane z = h (docs/model.md §9); "
        "None = the manifest's surface_height, else 0.089")
    sample_rate: float | None = Field(
        None, gt=0, description="[Hz]; None = the manifest's, else from the time column")
    slider_speed: float | None = Field(
        None, gt=0, description="V_y [m/s], only used when a run has no slider_y column; "
        "None = the manifest's slider_speed, else 0.007")

    # --- contact onset and transient (paper §III: pressure jumps and force) ---------
    contact_detection: bool = Field(True, description="detect and trim the approach, "
                                    "contact onset and the transient after it")
    baseline_s: float = Field(0.3, gt=0, description="[s] initial span taken as the "
                              "no-contact baseline of pressures and force")
    onset_sigma: float = Field(6.0, gt=0, description="departure from the baseline, in "
                               "baseline standard deviations, that marks the onset")
    onset_force_floor: float = Field(0.01, ge=0, description="[N] smallest force "
                                     "departure taken as contact")
    onset_pressure_floor: float = Field(500.0, ge=0, description="[Pa] smallest pressure "
                                        "departure taken as contact (~0.005 atm)")
    onset_persist_s: float = Field(0.2, gt=0, description="[s] the departure must last "
                                   "this long (rejects noise spikes)")
    settle_window_s: float = Field(0.5, gt=0, description="[s] window over which the "
                                   "smoothed pressure must stop changing")
    settle_pressure_tol: float = Field(300.0, gt=0, description="[Pa] largest change of "
                                       "the smoothed pressure over settle_window_s once settled")
    settle_force_tol: float = Field(0.01, gt=0, description="[N] the same for the force "
                                    "(rigid probe / no pressure columns)")
    transient_min_s: float = Field(0.5, ge=0, description="[s] shortest transient trimmed "
                                   "after the onset")
    transient_extra_s: float = Field(0.0, ge=0, description="[s] extra margin trimmed "
                                     "after the detected end of the transient")
    trim_end_s: float = Field(0.0, ge=0, description="[s] trimmed before the last contact "
                              "sample")
    manual_trim: dict[str, tuple[float, float]] = Field(
        default_factory=dict, description="run file -> (t_start, t_end) [s] used instead "
        "of the detection")

    # --- tare (ours; the paper does not say) ------------------------------------------
    tare: Literal["full", "force", "none"] = Field(
        "full", description="remove each run's sensor bias from its pre-contact samples: "
        "full = base reading vs the solved free-hanging appendage (forces and moments, "
        "needs palpate.rod.solve), force = base force vs the weight only, none = as read; "
        "the tip sensors are tared to zero (no tip load before contact) unless none")
    tare_margin_s: float = Field(0.06, ge=0, description="[s] samples this close before "
                                 "the contact onset are left out of the tare")
    tare_min_samples: int = Field(5, ge=1, description="fewest pre-contact samples for a tare")
    pressure_offsets: bool = Field(
        True, description="docs/model.md §9.1: fit each run's three pressure offsets so "
        "that the estimator returns zero tip load on the free-air stretch (the base force "
        "is then tared against the weight only; its moment bias is fitted too where the "
        "stretch spans several pressures); False = the pressures as read")
    free_air_min_s: float = Field(0.5, gt=0, description="[s] shortest free-air stretch on "
                                  "which the pressure offsets are fitted")
    free_air_span_min: float = Field(2000.0, gt=0, description="[Pa] pressure range over the "
                                     "free-air stretch above which the base-moment bias is "
                                     "fitted with the offsets")

    # --- smoothing (paper: Matlab smooth, moving average, 100 samples at 50 Hz) -----
    smoothing: Literal["moving_average", "savgol", "none", "kalman", "rts"] = Field(
        "moving_average", description="kalman / rts: the random-walk Kalman filter / RTS "
        "smoother on the per-sample covariance for contact and tip load, lag at most "
        "(smoothing_window-1)/2 (docs/uncertainty.md); needs the robot's [noise] table")
    confidence: bool = Field(False, description="carry the per-sample σ (robot [noise]) to "
                             "σ maps of k_z, k_y and the nodule's model significance")
    smoothing_window: int = Field(25, ge=1, description="[samples] an even window "
                                  "uses window-1, centred, like Matlab smooth; the paper "
                                  "used 100 (2 s, 14 mm of slide: it flattens the nodule)")
    savgol_order: int = Field(2, ge=0, le=6, description="polynomial order for savgol")
    smooth_truth: bool = Field(False, description="also smooth the ground-truth columns "
                               "(False: estimates are judged against the raw truth)")

    # --- resampling onto y_t (paper: interp1, linear) -------------------------------
    grid_step: float = Field(0.25e-3, gt=0, description="[m] y_t grid spacing")
    grid_range: Literal["intersection", "union"] = Field(
        "intersection", description="common y_t range: where all runs overlap "
        "(intersection), or all of it with NaN where a run has no data (union)")
    y_range: tuple[float, float] | None = Field(None, description="[m] explicit y_t range")
    min_overlap: float = Field(0.01, gt=0, description="[m] shortest usable y_t overlap")
    max_gap: float = Field(2e-3, gt=0, description="[m] grid points farther than this "
                           "from any valid sample are NaN, not interpolated")

    # --- estimates (docs/model.md §9) ----------------------------------------------------
    min_indentation: float = Field(0.2e-3, ge=0, description="[m] points with indentation "
                                   "d below this give no flat-surface k (k = -F/d blows up)")
    min_delta_indentation: float = Field(0.3e-3, gt=0, description="[m] points where two "
                                         "runs' indentations differ by less give no k*")
    contact_point: Literal["sphere", "axis"] = Field(
        "sphere", description="sphere = the lowest point of the tip sphere, where a tilted "
        "tip really touches a level surface (docs/model.md §9.1, the default; uses the "
        "estimated tip frame and tip.sphere_radius); axis = §7's c on the tip axis (§9, "
        "preset paper)")
    surface_exponent: float = Field(
        1.5, gt=0, le=3, description="n in -F_tz = C (d - e)^n for the surface e from "
        "several indentations: 1.5 = Hertz (docs/model.md §9.1, the default), 1 = the "
        "paper's e = d + F_tz/k*_z (§9, preset paper)")
    pair_max_dx: float | None = Field(
        1.5e-3, gt=0, description="[m] runs are compared (k*, e) only at points whose "
        "estimated x_t differ by at most this: the tip is pushed sideways differently in "
        "each scenario; None = compare at the same y_t whatever x_t")
    pairs: tuple[tuple[str, str], ...] = Field(
        (("I", "II"), ("I", "III"), ("II", "III")), description="scenario pairs for k*, e")
    combine_scenarios: bool = Field(True, description="also fit k*, e over all continuum "
                                    "scenarios at once (least squares, 'all'); the maps use it")
    rigid_scenario: str = Field("IV", description="scenario label of rigid-probe runs")

    # --- maps and nodule detection --------------------------------------------------
    map_follow_tip: bool = Field(
        True, description="maps over each sample's estimated (x_t, y_t), binned in x_t by "
        "map_x_step; False = one row per pass at the pass's mean x_t")
    map_x_step: float | None = Field(
        None, gt=0, description="[m] x_t bin width of the maps; None = the spacing of the "
        "pass lines (4 mm with one pass), bins centred on them")
    map_min_runs: int = Field(2, ge=1, description="a cell of a tip-following map needs "
                              "this many runs (pairs) there, else NaN")
    detection_min_extent: float = Field(
        2e-3, ge=0, description="[m] narrowest nodule region (FWHM in y_t) taken as one: "
        "the smoothing alone widens any real feature beyond this; narrower is a spike")
    detection_map: Literal["matched", "paper", "both", "kz_star", "kz"] = Field(
        "matched", description="maps the nodule detection uses: matched = a matched filter "
        "of nut-sized discs over the Hertz contact-coefficient map C (imaging/contact_coef.py, "
        "imaging/matched_filter.py; hump-proof: a hump moves the surface e, not C), its "
        "threshold set for a false-alarm budget on null phantoms; paper = flat-surface k_z on "
        "top of the nodule confirmed by a k_y peak just before it (paper §III, Fig. 9), "
        "vetoed where k*_z shows the rise is a surface hump; both = k_z and two-run k*_z "
        "must both pass; or one of k_z, k*_z alone")
    ky_sigma: float = Field(3.0, gt=0, description="k_y peak needed, in units of its map's "
                            "noise, to confirm a k_z peak (detection_map = paper)")
    bootstrap: int = Field(40, ge=0, le=1000, description="draws of the bootstrap over "
                           "repeats that gives the centre's standard deviation (0 = none)")
    detection_sigma: float = Field(5.0, gt=0, description="peak contrast needed, in units "
                                   "of the map's robust noise level")
    detection_min_rel: float = Field(0.08, ge=0, description="peak contrast needed, as a "
                                     "fraction of the background stiffness")
    confirm_ratio: float = Field(0.6, ge=0, description="k*_z must rise at least this much "
                                 "of the flat k_z's rise (log contrasts) to confirm a nodule: "
                                 "1 for stiffer tissue, ~1/3 for a hump on Hertzian tissue")
    hump_test: Literal["depth", "kstar"] = Field(
        "depth", description="how the continuum probe tells a stiffer inclusion from a "
        "surface hump (imaging/hump.py): depth = the flat k_z rise must hold at the deepest "
        "scenario's indentation as at the shallowest (a hump's fades with depth); kstar = "
        "the two-run k*_z must rise over the region (needs same-point pairs there)")
    depth_ratio_min: float = Field(
        0.5, gt=0, description="hump_test = depth: log(1+c_deep)/log(1+c_shallow) of the "
        "scenarios' flat k_z rises needed to call a rise stiffer tissue (about 1; a hump's "
        "rise fades with depth; 0.5 = the midpoint)")
    hump_min_height: float = Field(0.1e-3, ge=0, description="[m] smallest surface hump "
                                   "taken to explain a flat-k_z rise that k*_z does not share")
    ky_lead_max: float = Field(0.015, gt=0, description="[m] how far before the k_z peak a "
                               "k_y peak counts as 'just before' (paper §III, Fig. 9)")
    nut_templates: dict[str, float] = Field(
        {"M6": 0.01105, "M8": 0.01438, "M10": 0.01777}, description="detection_map = matched: "
        "the nut sizes looked for, name -> width across the corners [m] (ISO 4032 e_min); each "
        "gives a disc template of half that radius")
    false_alarm_rate: float = Field(0.05, gt=0, lt=1, description="detection_map = matched: "
                                    "the false-alarm budget per phantom the threshold is set for")
    detection_threshold: float | None = Field(
        None, description="detection_map = matched: the threshold on the matched filter's T; "
        "None = from the null-phantom calibration at false_alarm_rate")
    detection_calibration: str | None = Field(
        None, description="detection_map = matched: a null-phantom calibration (TOML with "
        "t_null, from `palpate study --null-only`); None = the one shipped with palpate")
    noise_corr_length: float = Field(3.5e-3, gt=0, description="[m] correlation length of the "
                                     "C map's noise along y_t (the smoothing window's slide)")
    coef_scenarios: tuple[str, ...] | None = Field(
        ("II", "III"), description="detection_map = matched: the continuum scenarios the C "
        "fit uses (None = all). Scenario I is left out by default: its tilted tip's contact "
        "point is off by up to 1 mm in d on the twin (docs/imaging.md), which the Hertz line "
        "through the depths cannot absorb")
    coef_max_dx: float | None = Field(
        None, gt=0, description="detection_map = matched: a C-map cell keeps only samples "
        "within coef_max_dx/2 of their median x_t (None = every sample in the bin). On the "
        "development phantoms 1.5 mm cut the nuts' signal more than the humps' (docs/imaging.md)")
    coef_x_step: float | None = Field(None, gt=0, description="[m] x_t bin width of the C map; "
                                      "None = as the other maps (map_x_step)")
    coef_background: float = Field(0.04, gt=0, description="[m] window of the running "
                                   "median along y_t that is the C map's background (and the "
                                   "repeats' slow level): over twice the largest nut")
    localise: Literal["push_x", "deflection", "filter"] = Field(
        "push_x", description="detection_map = matched: where the detected nut is placed: "
        "push_x = y_t from the matched filter and x_t from where the deepest scenario's "
        "sideways push changes sign between passes, when that lies inside the filter's disc "
        "(imaging/localise.py); deflection = both from the push (inside the disc); "
        "filter = the matched filter's best disc centre")
    second_look_sigma: float = Field(1e-3, gt=0, description="[m] a candidate whose centre "
                                     "σ exceeds this gets a second look (imaging/next_lane.py)")
    coef_edge: float = Field(3e-3, ge=0, description="[m] a matched-filter maximum this close "
                             "to the end of the scanned y_t range is passed over (a trend)")
    coef_min_coverage: float = Field(0.25, ge=0, le=1, description="a matched-filter maximum "
                                     "whose disc has C values on less than this fraction of "
                                     "its cells is passed over")

    # --- output ---------------------------------------------------------------------
    figure_formats: tuple[Literal["png", "svg", "pdf"], ...] = ("png",)
    dpi: int = Field(110, ge=30, le=600)
    embed_figures: bool = Field(True, description="embed PNGs in index.html (base64)")
    example_scenario: str = Field("III", description="scenario shown in Figs 4, 6, 7 "
                                  "(the paper shows III)")
    truth_surface: Literal["auto", "depth", "z"] = Field(
        "auto", description="true_surface column is a depth below the plane (like e) or a "
        "base-frame z; auto decides from its magnitude")

    @model_validator(mode="after")
    def _check(self) -> ImagingSettings:
        if self.y_range is not None and not self.y_range[0] < self.y_range[1]:
            raise ValueError(f"y_range {self.y_range}: the first value must be smaller")
        for k, (a, b) in self.manual_trim.items():
            if not a < b:
                raise ValueError(f"manual_trim[{k!r}] = ({a}, {b}): t_start must be < t_end")
        for p in self.pairs:
            if p[0] == p[1]:
                raise ValueError(f"pairs: {p} pairs a scenario with itself")
        if not self.figure_formats:
            raise ValueError("figure_formats: at least one format is needed")
        return self

    @property
    def estimation(self) -> EstimationSettings:
        """The estimation stage's settings these give (tare, pressure offsets, onset;
        the covariance when the smoothing or the σ maps need it)."""
        keys = set(EstimationSettings.model_fields) - {"covariance"}
        return EstimationSettings(**{k: getattr(self, k) for k in keys},
                                  covariance=self.confidence or self.smoothing in ("kalman", "rts"))

    def to_json_dict(self) -> dict[str, Any]:
        """The settings as plain JSON types (tuples become lists)."""
        return json.loads(self.model_dump_json())


def settings_from_mapping(data: dict[str, Any] | None = None, source: str = "settings",
                          base: ImagingSettings | None = None) -> ImagingSettings:
    """Validate ``data`` (optionally on top of ``base``); errors name ``source`` and key."""
    merged = dict(base.model_dump() if base is not None else {})
    if data and "preset" in data:
        # a new preset replaces what the base's preset fixed, unless given here
        for key in set().union(*(PRESETS[k] for k in PRESETS)):
            if key not in data:
                merged.pop(key, None)
    merged.update(data or {})
    try:
        return ImagingSettings.model_validate(merged)
    except ValidationError as err:
        raise ImagingSettingsError(format_validation(err, source)) from None


def load_settings(path: str | Path) -> ImagingSettings:
    """Read settings from a TOML or JSON file (keys as in :class:`ImagingSettings`)."""
    p = Path(path)
    if not p.is_file():
        raise ImagingSettingsError(f"{p}: settings file not found")
    text = p.read_text()
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as err:
        raise ImagingSettingsError(f"{p}: cannot parse settings: {err}") from None
    return settings_from_mapping(data, str(p))


def parse_overrides(items: list[str], base: ImagingSettings | None = None) -> ImagingSettings:
    """Apply ``KEY=VALUE`` overrides (VALUE parsed as JSON, else taken as a string)."""
    data: dict[str, Any] = {}
    for item in items:
        key, sep, val = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ImagingSettingsError(f"--set {item!r}: expected KEY=VALUE")
        if key not in ImagingSettings.model_fields:
            raise ImagingSettingsError(
                f"--set {item!r}: [{key}] unknown setting; known: "
                + ", ".join(sorted(ImagingSettings.model_fields)))
        try:
            data[key] = json.loads(val)
        except json.JSONDecodeError:
            data[key] = val
    return settings_from_mapping(data, "--set", base)
