"""The groups of :class:`~palpate.imaging.settings.ImagingSettings`, one table per stage.

Each field defaults to the paper's choice (Sadati et al., RA-L 2020, §III) where the
paper makes one, and to a documented choice of ours where it does not (docs/imaging.md).
SI units: m, s, N, Pa. In a settings file each group is a TOML table (``[smoothing]``);
on the command line a key is dotted (``--set smoothing.window=50``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from ..config import StrictModel

__all__ = ["ExperimentSettings", "TrimSettings", "SmoothingSettings", "GridSettings",
           "StiffnessSettings", "MapSettings", "DetectionSettings", "CoefSettings", "HumpSettings",
           "OutputSettings"]


class ExperimentSettings(StrictModel):
    """``[experiment]``: what the runs are, where the manifest does not say."""

    surface_height: float | None = Field(
        None, gt=0, description="h [m], nominal surface plane z = h (docs/model.md §9); "
        "None = the manifest's surface_height, else 0.089")
    sample_rate: float | None = Field(
        None, gt=0, description="[Hz]; None = the manifest's, else from the time column")
    slider_speed: float | None = Field(
        None, gt=0, description="V_y [m/s], only used when a run has no slider_y column; "
        "None = the manifest's slider_speed, else 0.007")
    rigid_scenario: str = Field("IV", description="scenario label of rigid-probe runs")
    truth_surface: Literal["auto", "depth", "z"] = Field(
        "auto", description="true_surface column is a depth below the plane (like e) or a "
        "base-frame z; auto decides from its magnitude")


class TrimSettings(StrictModel):
    """``[trim]``: the contact onset and the transient after it (paper §III: pressure
    jumps and force); the onset thresholds themselves are in ``[estimation]``."""

    detect: bool = Field(True, description="detect and trim the approach, contact onset and "
                         "the transient after it")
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
    end_s: float = Field(0.0, ge=0, description="[s] trimmed before the last contact sample")
    manual: dict[str, tuple[float, float]] = Field(
        default_factory=dict, description="run file -> (t_start, t_end) [s] used instead "
        "of the detection")

    @model_validator(mode="after")
    def _check(self) -> TrimSettings:
        for k, (a, b) in self.manual.items():
            if not a < b:
                raise ValueError(f"manual: [{k!r}] = ({a}, {b}): t_start must be < t_end")
        return self


class SmoothingSettings(StrictModel):
    """``[smoothing]`` (paper: Matlab smooth, moving average, 100 samples at 50 Hz)."""

    method: Literal["moving_average", "savgol", "none", "kalman", "rts"] = Field(
        "moving_average", description="kalman / rts: the random-walk Kalman filter / RTS "
        "smoother on the per-sample covariance for contact and tip load, lag at most "
        "(window-1)/2 (docs/uncertainty.md); needs the robot's [noise] table")
    window: int = Field(25, ge=1, description="[samples] an even window uses window-1, "
                        "centred, like Matlab smooth; the paper used 100 (2 s, 14 mm of "
                        "slide: it flattens the nodule)")
    savgol_order: int = Field(2, ge=0, le=6, description="polynomial order for savgol")
    truth: bool = Field(False, description="also smooth the ground-truth columns "
                        "(False: estimates are judged against the raw truth)")
    sweep_length: float = Field(
        3.5e-3, gt=0, description="[m] force-controlled sweeps (runs with control_phase, "
        "docs/control.md §7) are smoothed along y_t, not in time: the samples of each grid "
        "cell averaged, then a running mean over this length (the slider default's slide: "
        "25 samples at 50 Hz and 7 mm/s; coef.noise_corr_length). The tip's uneven speed "
        "(stick, slip) would make a window in samples cover different tissue in each run")


class GridSettings(StrictModel):
    """``[grid]``: resampling onto y_t (paper: interp1, linear)."""

    step: float = Field(0.25e-3, gt=0, description="[m] y_t grid spacing")
    range: Literal["intersection", "union"] = Field(
        "intersection", description="common y_t range: where all runs overlap "
        "(intersection), or all of it with NaN where a run has no data (union)")
    y_range: tuple[float, float] | None = Field(None, description="[m] explicit y_t range")
    min_overlap: float = Field(0.01, gt=0, description="[m] shortest usable y_t overlap")
    max_gap: float = Field(2e-3, gt=0, description="[m] grid points farther than this "
                           "from any valid sample are NaN, not interpolated")

    @model_validator(mode="after")
    def _check(self) -> GridSettings:
        if self.y_range is not None and not self.y_range[0] < self.y_range[1]:
            raise ValueError(f"y_range: {self.y_range}: the first value must be smaller")
        return self


class StiffnessSettings(StrictModel):
    """``[stiffness]``: the stiffness and surface estimates (docs/model.md §9)."""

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

    @model_validator(mode="after")
    def _check(self) -> StiffnessSettings:
        for p in self.pairs:
            if p[0] == p[1]:
                raise ValueError(f"pairs: {p} pairs a scenario with itself")
        return self


class MapSettings(StrictModel):
    """``[maps]``: the maps over (x_t, y_t)."""

    follow_tip: bool = Field(
        True, description="maps over each sample's estimated (x_t, y_t), binned in x_t by "
        "x_step; False = one row per pass at the pass's mean x_t")
    x_step: float | None = Field(
        None, gt=0, description="[m] x_t bin width of the maps; None = the spacing of the "
        "pass lines (4 mm with one pass), bins centred on them")
    min_runs: int = Field(2, ge=1, description="a cell of a tip-following map needs this "
                          "many runs (pairs) there, else NaN")


class DetectionSettings(StrictModel):
    """``[detection]``: the nodule decision, its threshold and where it places the nodule."""

    map: Literal["matched", "paper", "both", "kz_star", "kz"] = Field(
        "matched", description="maps the nodule detection uses: matched = a matched filter "
        "of nut-sized discs over the Hertz contact-coefficient map C (imaging/contact_coef.py, "
        "imaging/matched_filter.py; hump-proof: a hump moves the surface e, not C), its "
        "threshold set for a false-alarm budget on null phantoms; paper = flat-surface k_z on "
        "top of the nodule confirmed by a k_y peak just before it (paper §III, Fig. 9), "
        "vetoed where k*_z shows the rise is a surface hump; both = k_z and two-run k*_z "
        "must both pass; or one of k_z, k*_z alone")
    min_extent: float = Field(
        2e-3, ge=0, description="[m] narrowest nodule region (FWHM in y_t) taken as one: "
        "the smoothing alone widens any real feature beyond this; narrower is a spike")
    sigma: float = Field(5.0, gt=0, description="peak contrast needed, in units of the "
                         "map's robust noise level")
    min_rel: float = Field(0.08, ge=0, description="peak contrast needed, as a fraction of "
                           "the background stiffness")
    ky_sigma: float = Field(3.0, gt=0, description="k_y peak needed, in units of its map's "
                            "noise, to confirm a k_z peak (map = paper)")
    ky_lead_max: float = Field(0.015, gt=0, description="[m] how far before the k_z peak a "
                               "k_y peak counts as 'just before' (paper §III, Fig. 9)")
    threshold: float | None = Field(
        None, description="map = matched: the threshold on the matched filter's T; "
        "None = from the null-phantom calibration at false_alarm_rate")
    false_alarm_rate: float = Field(0.05, gt=0, lt=1, description="map = matched: the "
                                    "false-alarm budget per phantom the threshold is set for")
    calibration: str | None = Field(
        None, description="map = matched: a null-phantom calibration (TOML with t_null, "
        "from `palpate study --null-only`); None = the one shipped with palpate")
    bootstrap: int = Field(40, ge=0, le=1000, description="draws of the bootstrap over "
                           "repeats that gives the centre's standard deviation (0 = none)")
    localise: Literal["push", "push_x", "deflection", "filter"] = Field(
        "push", description="map = matched: where the detected nut is placed, from the "
        "deepest scenario's sideways push inside the filter's disc (imaging/localise.py): "
        "push = x_t where the push changes sign between passes, y_t the mean of the "
        "filter's and the push's; push_x = x_t from the push, y_t the filter's; deflection "
        "= both from the push; filter = the matched filter's best disc centre")
    second_look_sigma: float = Field(1e-3, gt=0, description="[m] a candidate whose centre "
                                     "σ exceeds this gets a second look (imaging/next_lane.py)")


class CoefSettings(StrictModel):
    """``[coef]``: the Hertz contact-coefficient map C and its matched filter
    (``detection.map = matched``)."""

    scenarios: tuple[str, ...] | None = Field(
        ("II", "III"), description="the continuum scenarios the C fit uses (None = all). "
        "Scenario I is left out by default: its tilted tip's contact point is off by up to "
        "1 mm in d on the twin (docs/imaging.md), which the Hertz line through the depths "
        "cannot absorb")
    max_dx: float | None = Field(
        None, gt=0, description="a C-map cell keeps only samples within max_dx/2 of their "
        "median x_t [m] (None = every sample in the bin). On the development phantoms 1.5 mm "
        "cut the nuts' signal more than the humps' (docs/imaging.md)")
    x_step: float | None = Field(None, gt=0, description="[m] x_t bin width of the C map; "
                                 "None = as the other maps (maps.x_step)")
    background: float = Field(0.04, gt=0, description="[m] window of the running median "
                              "along y_t that is the C map's background (and the repeats' "
                              "slow level): over twice the largest nut")
    noise_corr_length: float = Field(3.5e-3, gt=0, description="[m] correlation length of the "
                                     "C map's noise along y_t (the smoothing window's slide)")
    nut_templates: dict[str, float] = Field(
        {"M6": 0.01105, "M8": 0.01438, "M10": 0.01777}, description="the nut sizes looked "
        "for, name -> width across the corners [m] (ISO 4032 e_min); each gives a disc "
        "template of half that radius")
    edge: float = Field(3e-3, ge=0, description="[m] a matched-filter maximum this close "
                        "to the end of the scanned y_t range is passed over (a trend)")
    by_pass: bool = Field(True, description="fit each pass's samples in a C-map cell apart "
                          "and combine the fits by their precision: a tip pushed into the "
                          "next pass's bin (off a hump's flank) rides on another strip of "
                          "surface, and one line through both would read the step as C "
                          "(imaging/contact_coef.py fit_by_pass)")
    push_scale: float | None = Field(
        7e-4, gt=0, description="[m] the excess push (imaging/push_excess.py) that counts as "
        "one unit of the matched filter's T; it joins the C map's candidates as T = U / "
        "push_scale (None = the channel off)")
    min_coverage: float = Field(0.25, ge=0, le=1, description="a matched-filter maximum "
                                "whose disc has C values on less than this fraction of its "
                                "cells is passed over")


class HumpSettings(StrictModel):
    """``[hump]``: telling a stiffer inclusion from a surface hump (imaging/hump.py)."""

    test: Literal["depth", "kstar"] = Field(
        "depth", description="how the continuum probe tells a stiffer inclusion from a "
        "surface hump: depth = the flat k_z rise must hold at the deepest scenario's "
        "indentation as at the shallowest (a hump's fades with depth); kstar = the two-run "
        "k*_z must rise over the region (needs same-point pairs there)")
    depth_ratio_min: float = Field(
        0.5, gt=0, description="test = depth: log(1+c_deep)/log(1+c_shallow) of the "
        "scenarios' flat k_z rises needed to call a rise stiffer tissue (about 1; a hump's "
        "rise fades with depth; 0.5 = the midpoint)")
    min_height: float = Field(0.1e-3, ge=0, description="[m] smallest surface hump taken "
                              "to explain a flat-k_z rise that k*_z does not share")
    confirm_ratio: float = Field(0.6, ge=0, description="k*_z must rise at least this much "
                                 "of the flat k_z's rise (log contrasts) to confirm a nodule: "
                                 "1 for stiffer tissue, ~1/3 for a hump on Hertzian tissue")


class OutputSettings(StrictModel):
    """``[output]``: figures and the report."""

    formats: tuple[Literal["png", "svg", "pdf"], ...] = Field(("png",), description="figure formats")
    dpi: int = Field(110, ge=30, le=600)
    embed: bool = Field(True, description="embed PNGs in index.html (base64)")
    example_scenario: str = Field("III", description="scenario shown in Figs 4, 6, 7 "
                                  "(the paper shows III)")

    @model_validator(mode="after")
    def _check(self) -> OutputSettings:
        if not self.formats:
            raise ValueError("formats: at least one format is needed")
        return self
