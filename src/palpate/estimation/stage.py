"""The one estimation stage: run records in, estimated runs out (docs/architecture.md).

:func:`estimate_runs` is what ``palpate image``, ``demo``, ``study`` and the benchmarks
run on every run before the imaging: for a continuum run it maps the raw channels by
the robot's set-up tables, tares the base and tip sensors on the free-air stretch
before contact, fits the pressure offsets there (docs/model.md §9.1), estimates the
contact point and tip load from the base readings with the Cosserat-rod model (the
paper's method, "B"), transforms the tip sensor to the base frame with the estimated
tip frame ("T", docs/model.md §7), and propagates the covariance when asked; for a
rigid-probe run it tares the tip sensor and moves its moment to the contact point.

Nothing here stops at a bad run: what is assumed or skipped becomes a
:class:`~palpate.notices.Notice`, returned with the estimates (never printed here).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..config import RobotConfig
from ..io.experiment import Experiment, read_experiment
from ..io.manifest import Manifest
from ..io.plausibility import check_pressure_units
from ..io.runs import RunData
from ..notices import NoticeKind, Notices
from ..rod.frames import rigid_probe_load_from_reading, tip_load_from_sensor_reading
from .free_air import fit_pressure_offsets
from .settings import EstimationSettings
from .tare import free_air, free_reading, tare
from .types import EstimatedRun

__all__ = ["estimate_runs", "estimate_experiment", "estimate_manifest", "experiment_robot", "tip_sensor_to_base",
           "run_covariance", "Estimator"]

#: ``f(robot, base_wrench (N,6), pressures (N,3))`` -> an object with ``contact (N,3)``,
#: ``tip_wrench (N,6)``, ``tip_frame (N,3,3)``, ``status (N,)`` (:func:`palpate.rod.estimate`)
Estimator = Callable


def experiment_robot(exp: Experiment) -> tuple[RobotConfig, Notices]:
    """The robot of an experiment: its manifest's ``[robot]``, else the built-in
    stiff-flop config (and a notice that says so)."""
    from ..config import load_robot, robot_from_dict

    if exp.manifest.robot:
        return robot_from_dict(exp.manifest.robot, "manifest [robot]"), Notices()
    return load_robot("stiff-flop"), Notices.one(
        NoticeKind.ASSUMED, "manifest has no [robot]: using the built-in stiff-flop robot config")


def estimate_experiment(exp: Experiment, settings: EstimationSettings | None = None, *,
                        estimator: Estimator | None = None,
                        progress: Callable[[str], None] | None = None
                        ) -> tuple[tuple[EstimatedRun, ...], Notices]:
    """:func:`estimate_runs` on an experiment's runs, with its manifest's robot and rigid
    probe; returns (estimated runs, the reader's notices and the stage's)."""
    notes = exp.warnings
    robot = None
    if any(r.info.probe == "continuum" for r in exp.runs):
        robot, more = experiment_robot(exp)
        notes += more
    est, more = estimate_runs(exp.runs, robot, settings, estimator=estimator, progress=progress,
                              rigid_sensor_offset=exp.manifest.rigid_sensor_offset)
    return est, notes + more


def estimate_manifest(manifest_path, settings: EstimationSettings | None = None, *,
                      slider_speed: float | None = None, estimator: Estimator | None = None,
                      progress: Callable[[str], None] | None = None
                      ) -> tuple[tuple[EstimatedRun, ...], Manifest, Notices]:
    """Read an experiment (:func:`palpate.io.read_experiment`) and estimate its runs
    (:func:`estimate_experiment`); returns (estimated runs, manifest, notices).

    ``progress`` is called with each manifest run's name, read or skipped."""
    exp = read_experiment(manifest_path, slider_speed=slider_speed)
    est, warns = estimate_experiment(exp, settings, estimator=estimator, progress=progress)
    if progress:
        for name in {e.file for e in exp.manifest.runs} - {r.name for r in exp.runs}:
            progress(name)  # skipped while reading
    return est, exp.manifest, warns


def tip_sensor_to_base(reading: np.ndarray, tip_frame: np.ndarray, tip_length: float,
                       sensor_offset: float) -> np.ndarray:
    """Tip-sensor reading (its own frame) -> tip load in the base frame about ``c``.

    Inverts docs/model.md §7: the sensor, with axes ``R = R(l_m)`` and origin
    ``o_s = ρ(l_m) + R [0, 0, l_s]``, reads ``f = Rᵀ F_t``, ``τ = Rᵀ (M_t + (c - o_s) × F_t)``
    with ``c = ρ(l_m) + R [0, 0, l_t]``. Hence ``F_t = R f`` and
    ``M_t = R τ - (c - o_s) × F_t`` where ``c - o_s = (l_t - l_s) d3``. The paper uses the
    *estimated* tip frame for this (its "T" values, §II-A).

    Parameters
    ----------
    reading : (N, 6) [f (N), τ (N·m)] in the tip-sensor frame, about its origin
    tip_frame : (N, 3, 3) R(l_m), columns d1, d2, d3 in the base frame
    tip_length, sensor_offset : m, ``l_t`` and ``l_s`` (robot ``[tip]`` table)

    Returns
    -------
    (N, 6) [F_t, M_t], base frame, moment about the contact point.
    """
    return tip_load_from_sensor_reading(tip_frame, reading, tip_length - sensor_offset)


def run_covariance(robot, base_wrench: np.ndarray, pressures: np.ndarray, ok: np.ndarray
                   ) -> np.ndarray | None:
    """(N, 2, 9, 9) covariance of (c, F_t, M_t) per sample: [white, per-run offset], NaN
    where not ``ok``; None when the robot has no ``[noise]`` table. The offset part holds
    the pressure transmitters' offsets only: the stage tares the base sensor."""
    if robot.noise is None:
        return None
    from ..rod.uncertainty import estimate_uncertainty, propagate

    n = base_wrench.shape[0]
    cov = np.full((n, 2, 9, 9), np.nan)
    if ok.any():
        u = estimate_uncertainty(robot, base_wrench[ok], pressures[ok], include_bias=False)
        Sb = robot.noise.bias_covariance()
        Sb[:6, :6] = 0.0  # tared
        cov[ok, 0] = u.cov_white
        cov[ok, 1] = propagate(u.jacobian, Sb)
    return cov


def _rigid(run: RunData, s: EstimationSettings, offset: float | None
           ) -> tuple[EstimatedRun | None, Notices]:
    tip, pc = run.tip_sensor, run.probe_position
    if pc is None or tip is None:
        return None, Notices.one(NoticeKind.RUN_SKIPPED, f"{run.name}: a rigid-probe run needs probe_x, "
                                 "probe_y, probe_z and tip_fx … tip_mz; skipped", run=run.name)
    # sensor axes = base axes (interfaces.md); the moment moves from the sensor origin
    # (sensor_offset above the contact, z points down) to the contact
    off = float(offset) if offset is not None else 0.0
    note = ""
    if s.tare != "none":
        ok = np.isfinite(tip).all(1) & (run.sim_status == 0 if run.sim_status is not None else True)
        bias, note, _ = tare(run.t, tip, None, ok, s, None)
        note = "tip sensor " + note
        if bias is not None:
            tip = tip - bias
    return EstimatedRun(run, contact=pc, load_T=rigid_probe_load_from_reading(tip, off),
                        tare_note=note), Notices()


def _continuum(run: RunData, robot: RobotConfig, s: EstimationSettings, estimator: Estimator
               ) -> tuple[EstimatedRun | None, Notices]:
    from ..calibration.setup import raw_to_model
    from ..rod.state import Status

    name, t = run.name, run.t
    if run.base_wrench is None or run.pressures is None:
        return None, Notices.one(NoticeKind.RUN_SKIPPED,
                                 f"{name}: missing the base reading or the pressures; skipped", run=name)
    found = Notices()
    n = len(t)
    # a real rig's set-up tables ([mount], [bias], [pressure]) map the raw channels
    bw, pr = raw_to_model(robot, run.base_wrench, run.pressures)
    tip = run.tip_sensor
    ok = np.isfinite(bw).all(1) & np.isfinite(pr).all(1)
    if run.sim_status is not None:
        ok &= run.sim_status == 0
    notes = []
    base_force = bw[:, :3]
    # docs/model.md §9.1: pressure offsets from the free air where there is enough of it;
    # the base is then tared on its forces only (at one pressure its moment bias and the
    # offsets are not separable). A fit that is not determined well enough is reported
    # and the run gets the tare of `tare` instead.
    pfit = None
    if s.pressure_offsets:
        free, _ = free_air(t, base_force, pr, ok, s)
        if free is None or free.sum() < 2:
            notes.append("pressure offsets not fitted: no free-air samples")
        else:
            bw_f = bw
            if s.tare != "none":
                fb, fnote, more = tare(t, bw, pr, ok, s, free_reading(robot, "force", name),
                                       force_signal=base_force)
                found += more
                if fb is not None:
                    bw_f = bw - fb
            pfit = fit_pressure_offsets(estimator, robot, t, bw_f, pr, free,
                                        min_duration=s.free_air_min_s, span_min=s.free_air_span_min)
            notes.append(pfit.note)
            if pfit.applied:
                notes.append("base " + fnote if s.tare != "none" else "base not tared")
                bw = bw_f.copy()
                pr = pr - np.asarray(pfit.offsets_pa)
                if pfit.moment_bias is not None:
                    bw[:, 3:] -= np.asarray(pfit.moment_bias)
    if s.tare != "none":
        if pfit is None or not pfit.applied:
            bias, note, more = tare(t, bw, pr, ok, s, free_reading(robot, s.tare, name),
                                    force_signal=base_force)
            found += more
            notes.append("base " + note)
            if bias is not None:
                bw = bw - bias
        if tip is not None:
            okt = ok & np.isfinite(tip).all(1)
            tb, tnote, _ = tare(t, tip, pr, okt, s, None, force_signal=base_force)
            notes.append("tip sensor " + tnote)
            if tb is not None:
                tip = tip - tb
    contact = np.full((n, 3), np.nan)
    wrench = np.full((n, 6), np.nan)
    frame = np.full((n, 3, 3), np.nan)
    est_status = np.zeros(n, int)
    if ok.any():
        est = estimator(robot, bw[ok], pr[ok])
        contact[ok] = np.asarray(est.contact)
        wrench[ok] = np.asarray(est.tip_wrench)
        frame[ok] = np.asarray(est.tip_frame)
        est_status[ok] = np.asarray(est.status).astype(int)
    cov = None
    if s.covariance:
        cov = run_covariance(robot, bw, pr, ok & (est_status == 0))
        if cov is None:
            found += Notices.one(NoticeKind.NO_UNCERTAINTY,
                                 f"{name}: the robot has no [noise] table: no σ, moving average", run=name)
    # a wrong pressure unit estimates without error, to a wrong answer: say so
    root_fail = est_status[ok] == int(Status.NO_STRETCH_ROOT)
    found += Notices.wrap(NoticeKind.PLAUSIBILITY, check_pressure_units(
        pr[ok], np.where(root_fail, "no_stretch_root", "other"), unit="Pa", source=name, robot=robot), run=name)
    load_T = None
    if tip is not None:
        load_T = tip_sensor_to_base(tip, frame, robot.tip.length, robot.tip.sensor_offset)
    return EstimatedRun(run, contact=contact, load_B=wrench, load_T=load_T, tip_frame=frame,
                        est_status=est_status, pressures=pr, base_wrench=bw, cov_B=cov,
                        tare_note="; ".join(notes), pressure_fit=pfit,
                        sphere_radius=float(robot.tip.sphere_radius)), found


def estimate_runs(runs: Sequence[RunData], robot: RobotConfig | None,
                  settings: EstimationSettings | None = None, *,
                  estimator: Estimator | None = None,
                  rigid_sensor_offset: float | None = None,
                  progress: Callable[[str], None] | None = None
                  ) -> tuple[tuple[EstimatedRun, ...], Notices]:
    """Estimate every run (see the module docstring).

    Parameters
    ----------
    runs : the run records (each run's ``info.probe`` picks its road)
    robot : the robot config (needed for a continuum run)
    settings : the stage's settings (defaults if None)
    estimator : the batch estimator (default :func:`palpate.rod.estimate`); see
        :data:`Estimator`
    rigid_sensor_offset : m, the rigid probe's sensor origin above its contact point
        (None: moments about the sensor origin)
    progress : called with each run's name after it is estimated

    Returns
    -------
    (estimated runs, :class:`~palpate.notices.Notices`). A run that cannot be estimated
    is left out, and said.
    """
    s = settings or EstimationSettings()
    notes = Notices()
    out: list[EstimatedRun] = []
    for run in runs:
        if run.info.probe == "rigid":
            est, more = _rigid(run, s, rigid_sensor_offset)
        else:
            if robot is None:
                raise ValueError("estimate_runs: a continuum run needs the robot config")
            if estimator is None:
                from ..rod import estimate as estimator
            est, more = _continuum(run, robot, s, estimator)
        notes += more
        if est is not None:
            out.append(est)
        if progress:
            progress(run.name)
    return tuple(out), notes
