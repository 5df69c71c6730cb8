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
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .config import StudyConfig
from .draw import PhantomDraw, build_phantom, draw_phantom

__all__ = ["PhantomSpec", "Detection", "PhantomResult", "run_phantom", "result_row",
           "twin_seed", "DETECTION_FIELDS"]

#: per-subset result columns, prefixed ``<subset>:`` in the results table
DETECTION_FIELDS = ("detected", "found", "score", "x_t", "y_t", "error_mm", "contrast", "z")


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
    imaging : :class:`~palpate.imaging.ImagingSettings` overrides, as a dict
    delay_s : sleep this long before starting (tests: to kill a worker mid-task)
    """

    index: int
    seed: int
    config: StudyConfig
    phantom: dict[str, Any]
    robot: dict[str, Any]
    imaging: dict[str, Any] = field(default_factory=dict)
    delay_s: float = 0.0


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


@dataclass(frozen=True)
class PhantomResult:
    """What one phantom gave: its draw, one detection per subset, and the cost."""

    index: int
    draw: PhantomDraw
    detections: dict[str, Detection]
    status: str
    time_s: float
    cpu_s: float
    runs: int
    invalid_samples: int
    worker: str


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
    return Detection(bool(det), found, _nan(score), x, y, err, _nan(con), _nan(z))


def _simulate(spec: PhantomSpec, phantom, robot):
    from ..sim import ContactLaw, SimulationWarning, plan_runs, simulate_continuum_run, simulate_rigid_run
    from ..sim.phantom import RIGID_SCENARIO

    e = spec.config.experiment
    # the passes follow lines centred on the block, not on the (unknown) nodule
    planner = phantom.model_copy(update={"nodule": phantom.nodule.model_copy(update={"enabled": False})})
    specs = plan_runs(planner, e.scenarios, e.repeats, e.passes)
    law = ContactLaw.from_phantom(phantom, robot.tip.sphere_radius)
    seed = twin_seed(spec.seed, spec.index)
    results = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)
        for rs in specs:
            if rs.scenario == RIGID_SCENARIO:
                results.append(simulate_rigid_run(phantom, rs, seed=seed, noise=e.noise))
            else:
                results.append(simulate_continuum_run(robot, phantom, rs, seed=seed, noise=e.noise,
                                                      law=law))
    return results


def _entry(res) -> dict[str, Any]:
    s = res.spec
    return {"file": s.file, "scenario": s.scenario, "repeat": s.repeat, "probe": s.probe,
            "pass_x": float(res.info["pass_x"]), "line_x": s.line_x, "indentation": s.indentation}


def _image_phantom(spec: PhantomSpec, base, draw: PhantomDraw, subsets):
    from ..config import robot_from_dict
    from ..estimation import estimate_runs
    from ..imaging import ImagingSettings, process_runs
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
    settings = ImagingSettings(**spec.imaging)
    runs, _ = estimate_runs([r.record for r in sims], robot, settings.estimation,
                            rigid_sensor_offset=man.rigid_sensor_offset)
    truth = (draw.x_t, draw.y_t) if draw.nodule else None
    dets = {}
    for name, scen in subsets:
        sub = [r for r in runs if r.scenario in scen]
        core = process_runs(sub, settings, surface_height=su.surface_height, true_nodule=truth)
        dets[name] = _detection(core, draw, cfg.experiment.match_radius)
    return dets, len(sims), n_bad


def run_phantom(spec: PhantomSpec) -> PhantomResult:
    """Simulate, estimate, image and detect one phantom of a study.

    Never raises for a phantom that cannot be simulated or imaged: the result then has
    ``status`` = ``"error: ..."`` and NaN detections, and the study carries on.
    """
    from ..sim import phantom_from_dict

    t0, c0 = time.perf_counter(), time.process_time()
    if spec.delay_s > 0:
        time.sleep(spec.delay_s)
    cfg = spec.config
    base = phantom_from_dict(spec.phantom, "study base phantom")
    draw = draw_phantom(cfg, spec.seed, spec.index, base.tissue.youngs_modulus)
    worker = f"{socket.gethostname()}:{os.getpid()}"
    subsets = cfg.subset_names()
    nan_det = Detection(False, False, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)
    n_runs = n_bad = 0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # NaN slices of empty map cells
            dets, n_runs, n_bad = _image_phantom(spec, base, draw, subsets)
        status = "ok"
    except Exception as err:  # noqa: BLE001 - a bad phantom is data, the study carries on
        tb = traceback.extract_tb(err.__traceback__)[-1]
        status = f"error: {type(err).__name__}: {err} ({os.path.basename(tb.filename)}:{tb.lineno})"
        dets = {name: nan_det for name, _ in subsets}
    return PhantomResult(spec.index, draw, dets, status, time.perf_counter() - t0,
                         time.process_time() - c0, n_runs, n_bad, worker)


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
    row.update(status=res.status, runs=res.runs, invalid_samples=res.invalid_samples,
               time_s=res.time_s, cpu_s=res.cpu_s, worker=res.worker)
    return row
