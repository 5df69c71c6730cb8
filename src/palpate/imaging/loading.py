"""Loading an experiment for the imaging: manifest and run files in, core inputs out.

:func:`load_runs` reads a validated :class:`~palpate.io.manifest.Manifest` and its run
CSVs (docs/interfaces.md) with the io readers, estimates the tip load of every continuum
run from its base readings with :func:`palpate.rod.estimate` (the paper's method, "B"),
transforms a tip-sensor reading to the base frame with the estimated tip frame ("T",
docs/model.md §7), and returns the arrays for :func:`palpate.imaging.process_runs`.

Nothing here stops at the first bad run: a missing file or missing columns become
warnings, and the rest is still loaded.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..io.columns import BASE_COLUMNS, PRESSURE_COLUMNS, PROBE_COLUMNS, TIP_COLUMNS, TRUTH_COLUMNS
from ..io.errors import RunFileError
from ..io.manifest import Manifest, ManifestRun, read_manifest
from ..io.plausibility import check_pressure_units
from ..io.table import read_numeric_table
from ..rod.frames import rigid_probe_load_from_reading
from .estimates import sphere_contact, tip_sensor_to_base
from .free_air import fit_pressure_offsets
from .settings import ImagingSettings
from .types import RunData

__all__ = ["ImagingInputError", "load_runs", "runs_from_tables"]


class ImagingInputError(ValueError):
    """An experiment that cannot be imaged at all; the message says why."""


def _col(cols: dict[str, np.ndarray], names: tuple[str, ...]) -> np.ndarray | None:
    if not all(n in cols for n in names):
        return None
    return np.stack([cols[n] for n in names], axis=1)


def _robot(man: Manifest, warns: list[str]):
    from ..config import load_robot, robot_from_dict

    if man.robot:
        return robot_from_dict(man.robot, "manifest [robot]")
    warns.append("manifest has no [robot]: using the built-in stiff-flop robot config")
    return load_robot("stiff-flop")


def _free_air(t, force_signal, pressures, valid, s: ImagingSettings):
    """(mask of the valid samples before the contact onset, onset time) or (None, nan)."""
    from .preprocess import detect_contact

    fs = np.where(valid[:, None], force_signal, np.nan)
    p = None if pressures is None else np.where(valid[:, None], pressures, np.nan)
    w = detect_contact(t, fs, p, baseline_s=s.baseline_s, sigma=s.onset_sigma,
                       force_floor=s.onset_force_floor, pressure_floor=s.onset_pressure_floor,
                       persist_s=s.onset_persist_s)
    if w.onset is None:
        return None, math.nan
    return valid & (t < t[w.onset] - s.tare_margin_s), float(t[w.onset])


def _tare(t, reading, pressures, valid, s: ImagingSettings, predicted=None,
          force_signal=None):
    """Bias of a sensor from the samples before the contact onset.

    Parameters
    ----------
    reading : (N, 6) the sensor's reading
    predicted : callable(pre-contact mean pressures (3,) or None) -> (6,) reading the
        sensor should show without contact, with NaN for components it cannot predict
    force_signal : (N, 3) the signal whose rise marks contact (default reading[:, :3])

    Returns
    -------
    (bias (6,) or None, note)
    """
    pre, onset = _free_air(t, reading[:, :3] if force_signal is None else force_signal,
                           pressures, valid, s)
    if pre is None:
        return None, "no tare: no contact onset found, so no pre-contact samples"
    npre = int(pre.sum())
    if npre < s.tare_min_samples:
        return None, (f"no tare: only {npre} pre-contact samples (< {s.tare_min_samples}) before "
                      f"the onset at t = {onset:.2f} s")
    meas = np.nanmean(reading[pre], axis=0)
    pm = None if pressures is None else np.nanmean(pressures[pre], axis=0)
    pred = np.asarray(predicted(pm), float) if predicted is not None else np.zeros(6)
    bias = np.where(np.isfinite(pred), meas - pred, 0.0)
    note = (f"tared on {npre} samples before t = {onset:.2f} s: bias F = "
            f"[{', '.join(f'{1e3 * v:.1f}' for v in bias[:3])}] mN, M = "
            f"[{', '.join(f'{1e3 * v:.3f}' for v in bias[3:])}] mN·m")
    return bias, note


def _free_reading(robot, mode: str, warns: list[str], name: str):
    """Predicted base reading of the free-hanging appendage (no tip load)."""
    g = np.asarray(robot.environment.gravity, float)
    weight = robot.total_mass * g  # base force = the whole weight (docs/model.md §6-§7)

    def force_only(_p):
        return np.concatenate([weight, np.full(3, np.nan)])

    if mode == "force":
        return force_only

    def full(p):
        try:
            from ..rod import solve

            res = solve(robot, p, tip_wrench=np.zeros(6))
            if bool(np.asarray(res.converged).ravel()[0]):
                return np.asarray(res.base_wrench)[0]
        except Exception as err:  # noqa: BLE001 - fall back, and say so
            warns.append(f"{name}: free-hanging solve failed ({err}); tared forces only")
            return force_only(p)
        warns.append(f"{name}: free-hanging solve did not converge; tared forces only")
        return force_only(p)

    return full


def _sphere_truth(truth: dict[str, np.ndarray], frame: np.ndarray, r_s: float,
                  h: float) -> None:
    """Move the true contact point to the sphere's lowest point, like the estimate.

    x, y use the estimated tip frame (error r·δθ, tens of µm); z uses the twin's
    ``true_indentation`` + ``true_surface`` when present (exact), else the frame too.
    The flat-surface truth k is recomputed with this d, so B and truth use one definition.
    """
    if not all(k in truth for k in ("true_px", "true_py", "true_pz")):
        return
    c = np.stack([truth["true_px"], truth["true_py"], truth["true_pz"]], 1)
    cs = sphere_contact(c, frame, r_s)
    if "true_indentation" in truth and "true_surface" in truth:
        ind = truth["true_indentation"]
        cs[:, 2] = np.where(ind > 0, h + truth["true_surface"] + ind, cs[:, 2])
    truth["true_px"], truth["true_py"], truth["true_pz"] = cs[:, 0], cs[:, 1], cs[:, 2]
    if "true_fz" in truth:
        d = cs[:, 2] - h
        pressing = truth["true_fz"] < 0
        with np.errstate(invalid="ignore", divide="ignore"):
            truth["true_kz"] = np.where(pressing & (d > 0), -truth["true_fz"] / d, np.nan)
            if "true_fy" in truth:
                truth["true_ky"] = np.where(pressing & (d > 0), -truth["true_fy"] / d, np.nan)


def load_runs(manifest_path: str | Path, settings: ImagingSettings | None = None, *,
              estimator: Callable | None = None, progress: Callable[[str], None] | None = None
              ) -> tuple[list[RunData], Manifest, list[str]]:
    """Read a manifest and its runs, estimate the tip loads, return core inputs.

    Parameters
    ----------
    manifest_path : the ``manifest.json`` (or its directory)
    settings : for the slider speed and surface height (override the manifest's)
    estimator : ``f(robot, base_wrench (N,6), pressures (N,3))`` returning an object with
        ``contact (N,3)``, ``tip_wrench (N,6)``, ``tip_frame (N,3,3)``, ``status (N,)``;
        default :func:`palpate.rod.estimate`
    progress : called with each run's name after it is read

    Returns
    -------
    (runs, manifest, warnings)

    Raises
    ------
    ManifestError
        The manifest itself cannot be used (missing, not JSON, a missing or bad key).
    """
    s = settings or ImagingSettings()
    mpath = Path(manifest_path)
    if mpath.is_dir():
        mpath = mpath / "manifest.json"
    man, warns = read_manifest(mpath)
    root = mpath.parent
    tables: list[tuple[ManifestRun, dict[str, np.ndarray] | None]] = []
    for i, entry in enumerate(man.runs):
        name = entry.file
        try:
            table = read_numeric_table(root / name)
        except RunFileError as err:
            warns.append(f"run {name} (manifest runs.{i}): {err}; skipped")
            tables.append((entry, None))
            continue
        warns.extend(table.notes)
        if table.n_bad:
            warns.append(f"{name}: {table.n_bad} non-numeric cells read as NaN (excluded)")
        tables.append((entry, table.columns))
    runs, more = runs_from_tables(man, tables, s, estimator=estimator, progress=progress)
    return runs, man, warns + more


def runs_from_tables(man: Manifest, tables: list[tuple[ManifestRun, dict[str, np.ndarray] | None]],
                     settings: ImagingSettings | None = None, *, estimator: Callable | None = None,
                     progress: Callable[[str], None] | None = None) -> tuple[list[RunData], list[str]]:
    """Core inputs from runs already in memory (what :func:`load_runs` does after reading).

    Parameters
    ----------
    man : the manifest (its robot, phantom, surface height and slider speed are used)
    tables : one (manifest run entry, columns name -> (N,) array) per run; columns None
        for a run that could not be read (skipped, already reported)
    settings, estimator, progress : as for :func:`load_runs`

    Returns
    -------
    (runs, warnings)
    """
    s = settings or ImagingSettings()
    warns: list[str] = []
    robot = None
    speed = s.slider_speed or man.slider_speed
    # rigid probe: moments about the sensor origin when the phantom does not give its offset
    rigid_offset = man.rigid_sensor_offset
    h = s.surface_height or man.surface_height
    runs: list[RunData] = []
    for entry, cols in tables:
        name = entry.file
        probe = entry.probe
        if cols is None:
            if progress:
                progress(name)
            continue
        if "t" not in cols:
            warns.append(f"{name}: no 't' column; skipped")
            continue
        t = cols["t"]
        n = len(t)
        if "slider_y" in cols:
            sy = cols["slider_y"]
        elif speed is None:
            warns.append(f"{name}: no slider_y column and no slider_speed in the manifest or "
                         "settings to reconstruct it; skipped")
            continue
        else:
            sy = speed * (t - t[0])
            warns.append(f"{name}: no slider_y column; used s_y = V_y (t - t0) with V_y = "
                         f"{1e3 * speed:.2f} mm/s")
        sim_status = cols["sim_status"].copy() if "sim_status" in cols else None
        if sim_status is not None:
            sim_status = np.where(np.isfinite(sim_status), sim_status, -1).astype(int)
        truth = {k: cols[k] for k in TRUTH_COLUMNS if k in cols}
        common = dict(name=name, scenario=entry.scenario, repeat=entry.repeat,
                      pass_x=entry.pass_x, line_x=entry.line_x,
                      t=t, slider_y=sy, sim_status=sim_status, truth=truth)
        tip = _col(cols, TIP_COLUMNS)
        if probe == "rigid":
            pc = _col(cols, PROBE_COLUMNS)
            if pc is None or tip is None:
                warns.append(f"{name}: a rigid-probe run needs probe_x, probe_y, probe_z and "
                             "tip_fx … tip_mz; skipped")
                continue
            # rigid probe: sensor axes = base axes (interfaces.md); moment moved from the
            # sensor origin (sensor_offset above the contact, z points down) to the contact
            off = float(rigid_offset) if rigid_offset is not None else 0.0
            tnote = ""
            if s.tare != "none":
                okt = np.isfinite(tip).all(1) & (sim_status == 0 if sim_status is not None
                                                  else True)
                tb, tnote = _tare(t, tip, None, okt, s, None)
                tnote = "tip sensor " + tnote
                if tb is not None:
                    tip = tip - tb
            runs.append(RunData(probe="rigid", contact=pc, load_T=rigid_probe_load_from_reading(tip, off),
                                indentation=entry.indentation, tare_note=tnote,
                                **common))
        else:
            bw = _col(cols, BASE_COLUMNS)
            pr = _col(cols, PRESSURE_COLUMNS)
            if bw is None or pr is None:
                miss = [c for c in (*BASE_COLUMNS, *PRESSURE_COLUMNS) if c not in cols]
                warns.append(f"{name}: missing column(s) {', '.join(miss)}; skipped")
                continue
            if robot is None:
                robot = _robot(man, warns)
            if estimator is None:
                try:
                    from ..rod import estimate as estimator  # lazy: the core is optional here
                except ImportError as err:
                    raise ImagingInputError(
                        f"palpate.rod.estimate is not available ({err}); cannot estimate "
                        "the tip load of continuum runs") from None
            ok = np.isfinite(bw).all(1) & np.isfinite(pr).all(1)
            if sim_status is not None:
                ok &= sim_status == 0
            notes = []
            base_force = bw[:, :3]
            # docs/model.md §9.1: pressure offsets from the free air where there is enough
            # of it; the base is then tared on its forces only (at one pressure its moment
            # bias and the offsets are not separable). A fit that is not determined well
            # enough is reported and the run gets the tare of `tare` instead.
            pfit = None
            if s.pressure_offsets:
                free, _ = _free_air(t, base_force, pr, ok, s)
                if free is None or free.sum() < 2:
                    notes.append("pressure offsets not fitted: no free-air samples")
                else:
                    bw_f = bw
                    if s.tare != "none":
                        fb, fnote = _tare(t, bw, pr, ok, s, _free_reading(robot, "force", warns, name),
                                       force_signal=base_force)
                        if fb is not None:
                            bw_f = bw - fb
                    pfit = fit_pressure_offsets(estimator, robot, t, bw_f, pr, free,
                                                min_duration=s.free_air_min_s,
                                                span_min=s.free_air_span_min)
                    notes.append(pfit.note)
                    if pfit.applied:
                        notes.append("base " + fnote if s.tare != "none" else "base not tared")
                        bw = bw_f.copy()
                        pr = pr - np.asarray(pfit.offsets_pa)
                        if pfit.moment_bias is not None:
                            bw[:, 3:] -= np.asarray(pfit.moment_bias)
            if s.tare != "none":
                if pfit is None or not pfit.applied:
                    bias, note = _tare(t, bw, pr, ok, s,
                                       _free_reading(robot, s.tare, warns, name),
                                       force_signal=base_force)
                    notes.append("base " + note)
                    if bias is not None:
                        bw = bw - bias
                if tip is not None:
                    okt = ok & np.isfinite(tip).all(1)
                    tb, tnote = _tare(t, tip, pr, okt, s, None, force_signal=base_force)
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
            cov_B = None
            if s.confidence or s.smoothing in ("kalman", "rts"):
                from .confidence import run_covariance

                cov_B = run_covariance(robot, bw, pr, ok & (est_status == 0))
                if cov_B is None:
                    warns.append(f"{name}: the robot has no [noise] table: no σ, moving average")
            # a wrong pressure unit estimates without error, to a wrong answer: say so
            from ..rod.state import Status  # lazy: importing the imaging needs no numba

            root_fail = est_status[ok] == int(Status.NO_STRETCH_ROOT)
            warns.extend(check_pressure_units(
                pr[ok], np.where(root_fail, "no_stretch_root", "other"), unit="Pa", source=name, robot=robot))
            load_T = None
            if tip is not None:
                load_T = tip_sensor_to_base(tip, frame, robot.tip.length, robot.tip.sensor_offset)
            r_s = robot.tip.sphere_radius
            if s.contact_point == "sphere" and r_s > 0:
                contact = sphere_contact(contact, frame, r_s)
                _sphere_truth(truth, frame, r_s, h)
            runs.append(RunData(probe="continuum", contact=contact, load_B=wrench, load_T=load_T,
                                pressures=pr, base_wrench=bw, est_status=est_status,
                                tare_note="; ".join(notes), pressure_fit=pfit, cov_B=cov_B,
                                **common))
        if progress:
            progress(name)
    return runs, warns


