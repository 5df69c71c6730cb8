"""One phantom of a study: draw it, simulate its probing runs, estimate, image, detect.

:func:`run_phantom` is a pure function of its :class:`PhantomSpec` (the random draws
and the twin's noise depend on the study seed and the phantom index only), so a task
may run on any worker, or twice, and give the same row. Everything stays in memory:
no run file is written. Each scenario subset is imaged from the same simulated runs
(estimated once).
"""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..imaging.types import Source
from ..notices import Notices
from .config import StudyConfig
from .draw import PhantomDraw, build_phantom, draw_phantom
from .null_twin import paired_signal
from .second_look import second_look
from .sim_cache import simulate_specs

#: the threshold of a calibration run (``null_only``): nothing is decided
NO_DECISION = 1e6

__all__ = ["PhantomSpec", "Detection", "PhantomResult", "run_phantom", "result_row",
           "twin_seed", "DETECTION_FIELDS"]

#: per-subset result columns, prefixed ``<subset>:`` in the results table
DETECTION_FIELDS = ("detected", "found", "score", "x_t", "y_t", "error_mm", "contrast", "z",
                    "t_survey", "t_final", "threshold", "looks", "look_s")
#: the null twin's columns (``twin:``), with the headline subset only
TWIN_FIELDS = ("declared", "score", "t_final", "paired_rise_pct", "paired_z", "tip_over",
               "detectable")


@dataclass(frozen=True)
class PhantomSpec:
    """Everything a worker needs for one phantom (plain data; no file is read there).

    Attributes
    ----------
    index : phantom index in the study (0-based)
    seed : study seed
    config : the study configuration
    phantom : the base phantom, as a TOML-shaped dict
    robot : the robot config, as a TOML-shaped dict
    imaging : :class:`~palpate.imaging.ImagingSettings` overrides, grouped as a settings
        file (``{"detection": {"map": "paper"}}``)
    delay_s : sleep this long before starting (tests: to kill a worker mid-task)
    cache : directory of the simulated-run cache (:mod:`.sim_cache`), or None
    """

    index: int
    seed: int
    config: StudyConfig
    phantom: dict[str, Any]
    robot: dict[str, Any]
    imaging: dict[str, Any] = field(default_factory=dict)
    delay_s: float = 0.0
    cache: str | None = None


@dataclass(frozen=True)
class Detection:
    """The continuum probe's detection on one scenario subset (lengths in m).

    ``score`` is the detection's confidence in [0, 1] (also given when nothing is
    declared), the quantity the ROC curve thresholds. ``found`` = detected within the
    study's ``match_radius`` of a true nodule. ``error_mm`` is NaN unless both a
    detection and a nodule exist.
    """

    detected: bool
    found: bool
    score: float
    x_t: float
    y_t: float
    error_mm: float
    contrast: float
    z: float
    t_survey: float = math.nan
    t_final: float = math.nan
    threshold: float = math.nan
    looks: int = 0
    look_s: float = 0.0


@dataclass(frozen=True)
class PhantomResult:
    """What one phantom gave: its draw, one detection per subset, and the cost;
    ``notices`` are the estimation's and the headline subset's imaging's
    (:class:`~palpate.notices.Notices`)."""

    index: int
    draw: PhantomDraw
    detections: dict[str, Detection]
    status: str
    time_s: float
    cpu_s: float
    runs: int
    invalid_samples: int
    worker: str
    twin: dict[str, Any] | None = None
    pass_offset_mm: float = math.nan
    notices: Notices = field(default_factory=Notices)


def pass_offset_mm(x_t: float, centre: float, spacing: float, passes: int) -> float:
    """|x_t − the nearest pass line| [mm] (``passes`` lines ``spacing`` apart about
    ``centre``, as the study plans them)."""
    lines = [centre + (k - (passes - 1) / 2.0) * spacing for k in range(passes)]
    return 1e3 * min(abs(x_t - lx) for lx in lines)


def hump_near(d: PhantomDraw, within: float = 0.007) -> bool:
    """A hump within ``within`` [m] of the nut's centre."""
    return bool(d.hump and math.hypot(d.hump_x - d.x_t, d.hump_y - d.y_t) <= within)


def twin_seed(seed: int, index: int) -> int:
    """Seed of the twin's noise and run-to-run variation for phantom ``index``."""
    return int(np.random.SeedSequence([int(seed), int(index), 1]).generate_state(1)[0])


def _nan(x) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v


def _detection(core, draw: PhantomDraw, radius: float) -> Detection:
    """The continuum probe's (B) detection of an imaging result; the rigid probe's (R)
    when the subset has no continuum scenario."""
    nod = core.nodule
    src = nod.map_name.split("+")[0].rsplit("_", 1)[-1]
    m = core.metrics
    m = m.to_dict() if hasattr(m, "to_dict") else m  # a record with to_dict, or a dict
    want = "B" if "nodule_B" in m else ("R" if "nodule_R" in m else src)
    if src == want:
        det, cen, score, con, z = nod.detected, nod.centre, nod.confidence, nod.contrast, nod.z
    else:
        d = m.get(f"nodule_{want}") or {}
        det, cen, score = bool(d.get("detected")), d.get("centre_m"), d.get("confidence")
        con = z = math.nan
    x, y = (float(cen[0]), float(cen[1])) if det and cen is not None else (math.nan, math.nan)
    err = math.nan
    if det and draw.nodule:
        err = 1e3 * math.hypot(x - draw.x_t, y - draw.y_t)
    found = bool(det and draw.nodule and err <= 1e3 * radius)
    t = thr = math.nan
    rec = getattr(core, "coef", {}).get(Source.B) if want == "B" else None
    if rec is not None:
        t, thr = rec.result.t_max, rec.result.threshold
    return Detection(bool(det), found, _nan(score), x, y, err, _nan(con), _nan(z), t, t, thr)


def _simulate(spec: PhantomSpec, phantom, robot, run_specs=None):
    from ..sim import plan_runs

    e = spec.config.experiment
    if run_specs is None:
        # the passes follow lines centred on the block, not on the (unknown) nodule
        planner = phantom.model_copy(update={"nodule": phantom.nodule.model_copy(
            update={"enabled": False})})
        run_specs = plan_runs(planner, e.scenarios, e.repeats, e.passes)
    return simulate_specs(phantom, robot, run_specs, twin_seed(spec.seed, spec.index), e.noise,
                          spec.robot, spec.cache)


def _entry(res) -> dict[str, Any]:
    s = res.spec
    return {"file": s.file, "scenario": s.scenario, "repeat": s.repeat, "probe": s.probe,
            "pass_x": float(res.info["pass_x"]), "line_x": s.line_x, "indentation": s.indentation}


def _image_phantom(spec: PhantomSpec, base, draw: PhantomDraw, subsets):
    from ..config import robot_from_dict
    from ..estimation import estimate_runs
    from ..imaging import process_runs, settings_from_mapping
    from ..io.manifest import MANIFEST_FORMAT, manifest_from_dict

    cfg = spec.config
    robot = robot_from_dict(spec.robot, "study robot")
    phantom = build_phantom(base, draw, cfg.experiment.duration)
    sims = _simulate(spec, phantom, robot)
    n_bad = int(sum(r.info["invalid_samples"] for r in sims))
    su = phantom.setup
    man = manifest_from_dict({
        "format": MANIFEST_FORMAT, "robot": spec.robot, "phantom": phantom.to_dict(),
        "surface_height": su.surface_height, "slider_speed": su.slider_speed,
        "runs": [_entry(r) for r in sims]}, f"study phantom {spec.index}")
    imaging = dict(spec.imaging)
    null_only = cfg.experiment.null_only
    if null_only:  # a calibration set: no decision, every phantom gets its second look
        imaging["detection"] = {**imaging.get("detection", {}), "threshold": NO_DECISION}
    settings = settings_from_mapping(imaging, f"study phantom {spec.index} imaging")
    runs, notes = estimate_runs([r.record for r in sims], robot, settings.for_estimation,
                                rigid_sensor_offset=man.rigid_sensor_offset)
    truth = (draw.x_t, draw.y_t) if draw.nodule else None
    dets, cores, surveys = {}, {}, {}
    for k, (name, scen) in enumerate(subsets):
        sub = [r for r in runs if r.scenario in scen]
        core = process_runs(sub, settings, surface_height=su.surface_height, true_nodule=truth,
                            warnings=notes)
        surveys[name] = core
        det = _detection(core, draw, cfg.experiment.match_radius)
        if k == 0 and cfg.experiment.second_look:
            look = second_look(core, sub, phantom, robot, spec.robot, settings,
                               twin_seed(spec.seed, spec.index), cfg.experiment.noise,
                               cfg.experiment.duration, cfg.experiment.second_look, truth,
                               spec.cache, always=null_only)
            if look.core is not None:
                t0 = det.t_survey
                core = look.core
                det = _detection(core, draw, cfg.experiment.match_radius)
                det = replace(det, t_survey=t0, t_final=max(t0, det.t_final) if null_only
                              else det.t_final, looks=len(look.lanes), look_s=look.extra_s)
        dets[name] = det
        cores[name] = core
    return dets, len(sims), n_bad, cores, surveys, (phantom, robot, settings)


def _twin(spec: PhantomSpec, base, draw: PhantomDraw, subsets, survey_nut, settings) -> dict:
    """Image the nut phantom's null twin (same draw and noise seed, nut off) and pair it.

    The pairing compares the two *surveys*, probed identically by construction: each
    phantom's second look goes where its own candidate is, so the looked-at maps differ
    in their lanes and bins and have no common cells to pair (the twin's own decision,
    ``declared``, does include its second look).
    """
    dets, _, _, _, surveys, _ = _image_phantom(spec, base, replace(draw, nodule=False),
                                               subsets[:1])
    name = subsets[0][0]
    d = dets[name]
    ps = paired_signal(survey_nut, surveys[name], (draw.x_t, draw.y_t), draw.size,
                       settings.coef.noise_corr_length)
    return {"declared": int(d.detected), "score": d.score, "t_final": d.t_final,
            "paired_rise_pct": ps.rise_pct, "paired_z": ps.z, "tip_over": int(ps.tip_over),
            "detectable": int(ps.detectable)}


def run_phantom(spec: PhantomSpec) -> PhantomResult:
    """Simulate, estimate, image and detect one phantom of a study.

    Never raises for a phantom that cannot be simulated or imaged: the result then has
    ``status`` = ``"error: ..."`` and NaN detections, and the study carries on.
    """
    from ..config import validate_config
    from ..sim import PhantomConfig

    t0, c0 = time.perf_counter(), time.process_time()
    if spec.delay_s > 0:
        time.sleep(spec.delay_s)
    cfg = spec.config
    base = validate_config(PhantomConfig, spec.phantom, "study base phantom")
    draw = draw_phantom(cfg, spec.seed, spec.index, base.tissue.youngs_modulus)
    worker = f"{socket.gethostname()}:{os.getpid()}"
    # a calibration set needs the headline subset only (its statistic); the others are NaN
    subsets = cfg.subset_names()
    nan_det = Detection(False, False, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)
    n_runs = n_bad = 0
    cores = {}
    twin = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # NaN slices of empty map cells
            if cfg.experiment.null_only:
                draw = replace(draw, nodule=False)
            dets, n_runs, n_bad, cores, surveys, (_, _, settings) = _image_phantom(
                spec, base, draw, subsets[:1] if cfg.experiment.null_only else subsets)
            dets.update({n: nan_det for n, _ in subsets if n not in dets})
            if cfg.experiment.null_twins:
                twin = (_twin(spec, base, draw, subsets, surveys[subsets[0][0]], settings)
                        if draw.nodule else {})
        status = "ok"
    except Exception as err:  # noqa: BLE001 - a bad phantom is data, the study carries on
        tb = traceback.extract_tb(err.__traceback__)[-1]
        status = f"error: {type(err).__name__}: {err} ({os.path.basename(tb.filename)}:{tb.lineno})"
        dets = {name: nan_det for name, _ in subsets}
    head = cores.get(subsets[0][0])
    return PhantomResult(spec.index, draw, dets, status, time.perf_counter() - t0,
                         time.process_time() - c0, n_runs, n_bad, worker, twin,
                         pass_offset_mm(draw.x_t, base.tissue.centre[0], base.setup.pass_spacing,
                                        cfg.experiment.passes),
                         head.warnings if head is not None else Notices())


def result_row(res: PhantomResult) -> dict[str, Any]:
    """The results-table row of a phantom: truth, one block of detection columns per
    subset (``<subset>:<field>``), status and cost."""
    d = res.draw
    row: dict[str, Any] = {
        "index": res.index, "nodule": int(d.nodule), "true_x_t": d.x_t, "true_y_t": d.y_t,
        "depth_mm": 1e3 * d.depth, "size": d.size, "rotation_deg": d.rotation,
        "youngs_modulus_kpa": 1e-3 * d.youngs_modulus, "hump": int(d.hump),
        "hump_x_t": d.hump_x, "hump_y_t": d.hump_y, "hump_height_mm": 1e3 * d.hump_height,
        "hump_width_mm": 1e3 * d.hump_width,
    }
    for name, det in res.detections.items():
        for f in DETECTION_FIELDS:
            v = getattr(det, f)
            row[f"{name}:{f}"] = int(v) if isinstance(v, bool) else v
    if res.twin is not None:
        row.update({f"twin:{k}": res.twin.get(k, math.nan) for k in TWIN_FIELDS})
    row.update(pass_offset_mm=res.pass_offset_mm, hump_near=int(hump_near(d)))
    row.update(status=res.status, runs=res.runs, invalid_samples=res.invalid_samples,
               time_s=res.time_s, cpu_s=res.cpu_s, worker=res.worker)
    return row
