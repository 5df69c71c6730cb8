"""The whole calibration of a set-up: starting guesses, discrete choices, then staged fits.

1. Registration guesses from the rest samples (tracker offset, tip tracker sensor rotation).
2. Channel → pair map and layout angle: the model is symmetric about the backbone apart
   from the chamber layout, so the solve at layout 0 turned about z gives every layout; the
   best 2-D rotation (and scale) of predicted onto measured base moments, or tracked tip
   positions, ranks the six maps. A cyclic shift of the map is a turn of the layout by
   120°, so only its parity and the angle are determined; the cyclic representative with
   the angle in (-60°, 60°] is kept.
3. Stage A: the free, quasi-static samples by shooting (tracker and base readings).
4. The tip sensor's own model from free air (calibration/tip_sensor.py): bias, the cap
   beyond it, its rotation; the free/loaded split then uses the corrected force.
5. Stage B: all blocks together (adds the forward estimator against the tip sensor).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..config import RobotConfig
from ..io.recording import Recording, quaternion_to_matrix
from ..rod import estimate, solve
from .fit import Block, CalibrationError, FitResult, Weights, _steady, blocks_for, calibrate, model_outputs
from .params import apply_values, tracker_names
from .setup import base_reading, pair_pressures, registration_of, tip_reading, tracked_tip, vector_from_rotation
from .tip_sensor import FORCE_PARAMS, TipSensorFit, fit_tip_sensor

__all__ = ["CalibrationOutcome", "calibrate_setup", "cap_in_tip_body", "default_parameters", "free_mask",
           "input_noise"]

_PERMS = [tuple(p) for p in itertools.permutations((1, 2, 3))]

#: a cap lighter than this [kg] beyond the tip sensor (1 mN of weight) tells free air nothing
#: of the sensor's rotation: it is then fitted on the pushes
MIN_CAP_MASS = 1e-4


@dataclass
class CalibrationOutcome:
    robot: RobotConfig
    fit: FitResult
    stages: list[tuple[str, FitResult]]
    pairs: tuple[int, int, int]
    pairs_cost: dict[tuple[int, int, int], float]
    notes: list[str]
    tip_sensor: TipSensorFit | None = None
    remounts: dict[str, str] = field(default_factory=dict)


def default_parameters(recordings: Sequence[Recording], robot: RobotConfig,
                       remounts: dict[str, str] | None = None) -> tuple[list[str], list[str]]:
    """(stage A, stage B) parameter names the recordings' columns determine: E, the layout and
    the base sensor's tilt, one tracker registration for the rig and one per remount."""
    remounts = remounts or {}
    has_base = any(r.base is not None for r in recordings)
    a = ["youngs_modulus"]
    if has_base:
        a += ["layout_angle", "mount_rx", "mount_ry"]
    seen: set = set()
    for r in recordings:
        reg = remounts.get(r.name)
        if r.tracker_tip is not None and reg not in seen:
            seen.add(reg)
            a += tracker_names(reg, orientation=r.tracker_quat is not None)
    return a, list(a)


def _rest(rec: Recording, seconds: float = 1.0) -> np.ndarray:
    k = rec.t <= rec.t[0] + seconds
    return np.flatnonzero(k) if k.any() else np.arange(min(5, len(rec)))


def _initial_registration(robot: RobotConfig, rec: Recording, reg: str | None) -> RobotConfig:
    rest = _rest(rec)
    s = solve(robot, np.zeros((1, 3)), np.zeros((1, 6)))
    rho = s.contact[0] - robot.tip.length * s.tip_frame[0][:, 2]
    x_rest = rec.tracker_tip[rest].mean(0)
    at = "" if reg is None else f"@{reg}"
    try:
        R = np.asarray(registration_of(robot, reg).rotation)  # a turn set already (_initial_yaw)
    except (KeyError, ValueError):
        R = np.eye(3)
    names = [f"tracker_o{a}{at}" for a in "xyz"]
    vals = list(rho - R @ x_rest)
    if rec.tracker_quat is not None:
        Q = quaternion_to_matrix(rec.tracker_quat[rest].mean(0))
        names += [f"tracker_q{a}{at}" for a in "xyz"]
        vals += list(np.degrees(vector_from_rotation(s.tip_frame[0].T @ R @ Q)))
    return apply_values(robot, names, vals)


def _procrustes_2d(pred: np.ndarray, meas: np.ndarray) -> tuple[float, float, float]:
    """Best turn (deg) and scale of pred (n, 2) onto meas; returns (angle, scale, relative residual)."""
    a = np.sum(pred[:, 0] * meas[:, 0] + pred[:, 1] * meas[:, 1])
    b = np.sum(pred[:, 0] * meas[:, 1] - pred[:, 1] * meas[:, 0])
    ang = np.arctan2(b, a)
    c, s = np.cos(ang), np.sin(ang)
    rot = pred @ np.array([[c, s], [-s, c]])
    k = float(np.sum(rot * meas) / max(np.sum(rot * rot), 1e-300))
    res = float(np.sum((k * rot - meas) ** 2) / max(np.sum(meas**2), 1e-300))
    return float(np.degrees(ang)), k, res


def _pairs_and_layout(robot: RobotConfig, blocks: Sequence[Block]):
    """Rank the six channel maps (docstring of this module)."""
    sh = [b for b in blocks if b.kind == "shooting"]
    if not sh:
        return robot, {}, None
    b = sh[0]
    rec = b.recording
    idx = b.index[np.linspace(0, len(b.index) - 1, min(16, len(b.index))).astype(int)]
    costs, fits = {}, {}
    for perm in _PERMS:
        r = robot.model_copy(update={"pressure": robot.pressure.model_copy(update={"pairs": perm})})
        r0 = apply_values(r, ["layout_angle"], [0.0])
        s = solve(r0, pair_pressures(r0, rec.pressures[idx]), np.zeros((len(idx), 6)))
        if rec.base is not None:
            meas = base_reading(r0, rec.base[idx])[:, 3:5]
            pred = s.base_wrench[:, 3:5]
        else:
            x, _ = tracked_tip(registration_of(r0, b.registration), rec.tracker_tip[idx])
            meas = x[:, :2] - x[:, :2].mean(0)
            pred = s.contact[:, :2] - s.contact[:, :2].mean(0)
        ok = s.converged
        ang, k, res = _procrustes_2d(pred[ok], meas[ok])
        costs[perm] = res
        fits[perm] = (ang, k)
    # a cyclic shift of the map is a turn of the layout by 120 deg: among the maps that fit as
    # well as the best, keep the one with the smallest turn
    low = min(costs.values())
    tied = [p for p in _PERMS if costs[p] <= low * (1 + 1e-3) + 1e-12]
    perm = min(tied, key=lambda p: abs(fits[p][0]))
    ang, k = fits[perm]
    r = robot.model_copy(update={"pressure": robot.pressure.model_copy(update={"pairs": perm})})
    if rec.base is not None:
        r = apply_values(r, ["layout_angle"], [ang])  # the measured moments are the model's turned by ang
    else:
        r = apply_values(r, ["tracker_rz" + ("" if b.registration is None else f"@{b.registration}")], [-ang])
    return r, costs, (perm, ang, k)


def _initial_yaw(robot: RobotConfig, blocks: Sequence[Block]) -> RobotConfig:
    """Turn each registration about z so that the tracked tip's sideways path matches the
    model's (a 2-D Procrustes fit), then put the rest point back: a start near the right basin
    for the tracker yaw, which the model's layout could otherwise mimic (a local minimum)."""
    done: set = set()
    for b in blocks:
        if b.kind != "shooting" or b.registration in done or b.recording.base is None:
            continue
        done.add(b.registration)
        rec = b.recording
        idx = b.index[np.linspace(0, len(b.index) - 1, min(16, len(b.index))).astype(int)]
        s = solve(robot, pair_pressures(robot, rec.pressures[idx]), np.zeros((len(idx), 6)))
        reg = registration_of(robot, b.registration)
        x, _ = tracked_tip(reg, rec.tracker_tip[idx])
        ok = s.converged
        if ok.sum() < 3:
            continue
        meas = x[ok, :2] - x[ok, :2].mean(0)
        pred = s.contact[ok, :2] - s.contact[ok, :2].mean(0)
        ang, _, _ = _procrustes_2d(meas, pred)  # turn of the tracked path onto the model's
        at = "" if b.registration is None else f"@{b.registration}"
        v = np.degrees(vector_from_rotation(reg.rotation))
        robot = apply_values(robot, [f"tracker_r{a}{at}" for a in "xyz"], [v[0], v[1], v[2] + ang])
        robot = _initial_registration(robot, rec, b.registration)
    return robot


def _kabsch_tip(robot: RobotConfig, blocks: Sequence[Block]) -> RobotConfig:
    """A start for the tip sensor's rotation from the pushes (best turn of measured onto predicted)."""
    fw = [b for b in blocks if b.kind == "forward" and b.use_tip_force]
    if not fw:
        return robot
    b = fw[0]
    out = model_outputs(robot, b)
    eye = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    plain = robot.model_copy(update={"mount": robot.mount.model_copy(update={"tip_rotation": eye})})
    meas = tip_reading(plain, b.recording.tip[b.index])[:, :3]
    pred = out["tip_reading"][:, :3]
    ok = out["ok"] & (np.linalg.norm(meas, axis=1) > 0.1)
    if ok.sum() < 3:
        return robot
    H = meas[ok].T @ pred[ok]
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(U @ Vt))
    R = U @ np.diag([1, 1, d]) @ Vt  # meas -> pred
    v = np.degrees(vector_from_rotation(R))
    return apply_values(robot, ["tip_rx", "tip_ry", "tip_rz"], list(v))


def _force_on_pushes(robot: RobotConfig, blocks: Sequence[Block], remounts: dict[str, str]) -> list[Block]:
    """With a base force gain to fit: the forward blocks take every pushed sample (corrected tip
    force above LOADED_FORCE) besides their spread, and compare the tip force on those only.
    Free samples carry slow pressure-dependent base-force offsets (pneumatic tubes) that are no
    gain; a gain fitted on them misses the pushes (docs/validation.md)."""
    from .validation import LOADED_FORCE

    out = []
    for bl in blocks:
        rec = bl.recording
        if bl.kind != "forward" or not bl.use_tip_force or rec.tracker_quat is None:
            out.append(bl)
            continue
        loaded = ~free_mask(robot, rec, remounts.get(rec.name), LOADED_FORCE)
        idx = np.union1d(bl.index, np.flatnonzero(loaded & _allowed(bl)))
        out.append(replace(bl, index=idx, tip_force_mask=loaded[idx]))
    return out


def _allowed(bl: Block) -> np.ndarray:
    """Samples (N,) bool a block may use: its recording's index as given to :func:`blocks_for`."""
    m = np.zeros(len(bl.recording), bool)
    m[bl.allowed if bl.allowed is not None else np.arange(len(bl.recording))] = True
    return m


def free_mask(robot: RobotConfig, rec: Recording, registration: str | None = None,
              free_force: float = 0.05) -> np.ndarray:
    """Samples (N,) bool where the tip is free: the tip sensor's reading, with its cap's weight
    removed (tip frames from the tracker), below ``free_force`` [N]; all True without a tip sensor."""
    if rec.tip is None:
        return np.ones(len(rec), bool)
    frame = None
    if robot.mount.tip_mass_beyond > 0:
        if rec.tracker_quat is None:
            raise CalibrationError(f"{rec.path}: removing the tip sensor's cap weight (mount.tip_mass_beyond) needs "
                                   "the tracker orientation (em_tip_qw … em_tip_qz) to tell free from pushed")
        _, frame = tracked_tip(registration_of(robot, registration), rec.tracker_tip, rec.tracker_quat)
    return np.linalg.norm(tip_reading(robot, rec.tip, frame)[:, :3], axis=1) < free_force


def input_noise(rec: Recording, index: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, tuple]:
    """White noise (σ) of a recording's channels from the differences of consecutive quiet
    samples (tip free, tracked tip still): ``1.4826 MAD(Δx) / √2``, robust to the pressure
    steps and pushes between them.

    Returns base F/T (6,) [N, N·m], pressures (3,) [Pa] and the measurements' (tip force [N],
    tracked position [m], tracked angle [deg]; the mean over axes, NaN without the columns).
    """
    idx = np.arange(len(rec)) if index is None else np.asarray(index)
    quiet = idx
    if rec.tip is not None:
        quiet = quiet[np.linalg.norm(rec.tip[quiet, :3], axis=1) < 0.05]
    if rec.tracker_tip is not None:
        quiet = quiet[_steady(rec, quiet)]
    pairs = quiet[:-1][np.diff(quiet) == 1]
    if len(pairs) < 10:
        raise CalibrationError(f"{rec.path}: only {len(pairs)} pairs of consecutive quiet samples; the input "
                               "noise needs a stretch at rest or held still")

    def sigma(x):
        d = x[pairs + 1] - x[pairs]
        return 1.4826 * np.median(np.abs(d - np.median(d, axis=0)), axis=0) / np.sqrt(2.0)

    meas = [np.nan, np.nan, np.nan]
    if rec.tip is not None:
        meas[0] = float(np.mean(sigma(rec.tip[:, :3])))
    if rec.tracker_tip is not None:
        meas[1] = float(np.mean(sigma(rec.tracker_tip)))
    if rec.tracker_quat is not None:
        Q = quaternion_to_matrix(rec.tracker_quat)
        turn = np.array([vector_from_rotation(Q[k].T @ Q[k + 1]) for k in pairs])
        d = np.degrees(turn)
        meas[2] = float(np.mean(1.4826 * np.median(np.abs(d - np.median(d, axis=0)), axis=0) / np.sqrt(2.0)))
    return sigma(rec.base), sigma(rec.pressures), tuple(meas)


def cap_in_tip_body(robot: RobotConfig, tip_fit) -> RobotConfig:
    """``robot`` with the cap beyond the tip sensor (``tip_fit``: its mass [kg] and centre
    (3,) [m, tip-frame axes, from the sensor's origin]) added to the tip body: ``tip.mass``
    the sum, ``tip.com_offset`` the combined centre along d3 from the module tip (the cap's at
    ``l_s + com_z``; kept within ``tip.length``). The cap's weight removal from the tip sensor's
    reading (``mount.tip_mass_beyond``) is unchanged: the model's tip sensor sees the contact only."""
    t = robot.tip
    m = t.mass + float(tip_fit.mass)
    l_cap = t.sensor_offset + float(tip_fit.com[2])
    com = min((t.mass * t.l_com + float(tip_fit.mass) * l_cap) / m, t.length)
    return robot.model_copy(update={"tip": t.model_copy(update={"mass": m, "com_offset": com})})


def calibrate_setup(robot: RobotConfig, recordings: Sequence[Recording], *, extra: Sequence[str] = (),
                    index: dict[str, np.ndarray] | None = None, weights: Weights | None = None,
                    search_pairs: bool = True, progress: Callable[[str, int, float], None] | None = None,
                    max_evaluations: int = 60, remounts: dict[str, str] | None = None,
                    shooting_samples: int = 30, forward_samples: int = 240,
                    errors_in_variables: bool = False, cap_in_body: bool = False) -> CalibrationOutcome:
    """Calibrate a set-up from recordings (module docstring).

    ``extra``: more parameters to fit (e.g. ``moment_scale``, the nine ``base_gain_*``);
    ``index``: samples per recording name (cross-validation); ``remounts``: recording name →
    remount name, for a recording whose tip tracker sensor was mounted differently (its own
    ``[tracker.recordings.NAME]``); every other recording shares the rig's ``[tracker]``.
    ``errors_in_variables``: weigh the forward residuals by the base and pressure noise
    measured on the first recording with base F/T (:func:`input_noise`, :class:`Weights`).
    ``cap_in_body``: the cap the tip sensor shows in free air (its mass beyond the sensor) is
    added to the model's tip body before the joint fit (:func:`cap_in_tip_body`), so that its
    weight bends the model as it bends the appendage.
    """
    if not recordings:
        raise CalibrationError("no recordings given")
    names = [r.name for r in recordings]
    if len(set(names)) != len(names):
        raise CalibrationError(f"recordings need distinct file names (--remount names them); "
                               f"got {', '.join(map(str, names))}")
    remounts = dict(remounts or {})
    unknown = [k for k in remounts if k not in names]
    if unknown:
        raise CalibrationError(f"--remount {', '.join(unknown)}: no such recording (given: {', '.join(names)})")
    notes = []
    if errors_in_variables:
        rec = next((r for r in recordings if r.base is not None), None)
        if rec is None:
            raise CalibrationError("errors in variables: no recording has base F/T columns (base_fx … base_mz)")
        sb, sp, sm = input_noise(rec, None if index is None else index.get(rec.name))
        w0 = weights or Weights()
        kinds = ("tip force", "tracker position", "tracker angle")
        lost = [k for k, a in zip(kinds, sm, strict=True) if np.isfinite(a) and not a > 0]
        if lost:  # e.g. a tracker whose samples repeat (held between updates): its weight stands in
            notes.append(f"errors in variables: no noise measurable in the {', '.join(lost)} of {rec.name} "
                         "(consecutive quiet samples equal); the fit's weight is used instead")
        sm = tuple(float(a) if np.isfinite(a) and a > 0 else float(b)
                   for a, b in zip(sm, (w0.force, w0.position, w0.angle), strict=True))
        weights = replace(w0, base_input=tuple(map(float, sb)), pressure_input=tuple(map(float, sp)), measurement=sm)
        notes.append(f"errors in variables: noise of {rec.name} (consecutive quiet samples): base "
                     f"{np.round(sb[:3] * 1e3, 1).tolist()} mN, {np.round(sb[3:] * 1e6, 0).tolist()} µN·m; "
                     f"pressures {np.round(sp, 0).tolist()} Pa; tip force {sm[0] * 1e3:.1f} mN, tracker "
                     f"{sm[1] * 1e3:.3f} mm, {sm[2]:.3f}°")
    kw = dict(index=index, registrations=remounts, shooting_samples=shooting_samples,
              forward_samples=forward_samples)
    blocks = blocks_for(recordings, **kw)
    seen: set = set()
    for rec in recordings:
        reg = remounts.get(rec.name)
        if rec.tracker_tip is not None and reg not in seen:
            seen.add(reg)
            robot = _initial_registration(robot, rec, reg)
    if any(r.base is not None for r in recordings):
        # the model must solve every forward sample: switch the stiffening law on where it does not
        fw = [b for b in blocks if b.kind == "forward"]
        if fw:
            rec = fw[0].recording
            i = fw[0].index
            e = estimate(robot, base_reading(robot, rec.base[i]), pair_pressures(robot, rec.pressures[i]))
            if not e.ok.all() and robot.module.stiffening == 0:
                notes.append(f"{rec.name}: the model has no stretch root on {np.count_nonzero(~e.ok)} of {len(i)} "
                             "samples with module.stiffening = 0; fitting the strain-stiffening law")
                robot = apply_values(robot, ["stiffening"], [1.0])
                extra = ["stiffening", *[x for x in extra if x != "stiffening"]]
    if "stiffening" in extra and robot.module.stiffening == 0:
        # a fit started on its lower bound (beta = 0) does not move off it: start where the
        # automatic switch above does
        robot = apply_values(robot, ["stiffening"], [1.0])
    pairs_cost: dict = {}
    if search_pairs:
        robot, pairs_cost, best = _pairs_and_layout(robot, blocks)
        if best is not None:
            ranked = ", ".join(f"{list(p)} {c:.3f}" for p, c in sorted(pairs_cost.items(), key=lambda kv: kv[1]))
            notes.append(f"channel map p1..p3 -> pairs {list(best[0])}, turn {best[1]:.1f} deg, moment/position "
                         f"scale {best[2]:.3f}; relative residual of each map: {ranked}")
    robot = _initial_yaw(robot, blocks)
    a, b = default_parameters(recordings, robot, remounts)
    a = a + [x for x in extra if x not in a and not x.startswith("base_gain_")]  # free air cannot tell a gain
    b = b + [x for x in extra if x not in b]
    stages = []

    def prog(stage):
        return None if progress is None else (lambda k, c: progress(stage, k, c))

    sh = [bl for bl in blocks if bl.kind == "shooting"]
    gain = any(x.startswith("base_gain_") for x in extra)
    if sh:
        fa = calibrate(robot, recordings, [n for n in a if not n.startswith("tip_")], blocks=sh, weights=weights,
                       progress=prog("A: free samples, shooting"), max_evaluations=max_evaluations)
        stages.append(("A: free samples, shooting", fa))
        robot = fa.robot
    tip_fit = None
    with_tip = [r for r in recordings if r.tip is not None and r.tracker_quat is not None]
    if with_tip:
        # the tip sensor's own model from free air (steady, raw force below 0.05 N), then the
        # free/loaded split by the corrected force
        rec = with_tip[0]
        reg = remounts.get(rec.name)
        idx = np.arange(len(rec)) if index is None or rec.name not in index else np.asarray(index[rec.name])
        raw_free = idx[np.linalg.norm(rec.tip[idx, :3], axis=1) < 0.05]
        raw_free = raw_free[_steady(rec, raw_free)]
        fitted, tip_fit = fit_tip_sensor(robot, rec, raw_free, registration=reg)
        if not (tip_fit.mass > 3 * tip_fit.mass_se and tip_fit.mass > MIN_CAP_MASS):
            # nothing beyond the sensor that free air shows: its rotation only from the pushes
            notes.append(f"tip sensor: no weight beyond it shows in {tip_fit.samples} free-air samples of "
                         f"{rec.name} ({tip_fit.mass * 1e3:.3f} ± {tip_fit.mass_se * 1e3:.3f} g); its rotation is "
                         "fitted on the pushes instead")
            tip_fit = None
            robot = _kabsch_tip(robot, blocks)
            b += ["tip_rx", "tip_ry", "tip_rz"]
            with_tip = []
        else:
            robot = fitted
            if cap_in_body:
                robot = cap_in_tip_body(robot, tip_fit)
                notes.append(f"cap in the model's tip body: tip.mass {robot.tip.mass * 1e3:.2f} g, "
                             f"tip.com_offset {robot.tip.l_com * 1e3:.2f} mm")
    if with_tip and tip_fit is not None:
        notes.append(f"tip sensor from {tip_fit.samples} free-air samples of {rec.name}: cap beyond it "
                     f"{tip_fit.mass * 1e3:.2f} ± {tip_fit.mass_se * 1e3:.2f} g at "
                     f"{np.round(tip_fit.com * 1e3, 1).tolist()} mm, mount {tip_fit.angle_deg:.1f}° from the tip "
                     f"frame; free-air residual {tip_fit.rms_force_N:.4f} N (constant alone "
                     f"{tip_fit.rms_force_const_N:.4f} N)")
        free = {r.name: free_mask(robot, r, remounts.get(r.name)) for r in recordings
                if r.tip is not None and r.tracker_quat is not None}
        blocks = blocks_for(recordings, free=free, **kw)
        if gain:
            blocks = _force_on_pushes(robot, blocks, remounts)
            sh_b = [bl for bl in blocks if bl.kind == "shooting"]
            blocks = [bl for bl in blocks if bl.kind != "shooting"] + [replace(bl, use_base_force=False)
                                                                      for bl in sh_b]
            b += [x for x in ("base_bias_fx", "base_bias_fy", "base_bias_fz") if x not in b]
    elif "tip_rx" not in b and any(r.tip is not None and r.base is not None for r in recordings):
        robot = _kabsch_tip(robot, blocks)  # no tracker orientation: the rotation from the pushes
        b += ["tip_rx", "tip_ry", "tip_rz"]
    fixed = (FORCE_PARAMS, tip_fit.cov_force) if tip_fit is not None else None
    fb = calibrate(robot, recordings, b, blocks=blocks, weights=weights, progress=prog("B: all samples"),
                   max_evaluations=max_evaluations, fixed=fixed)
    stages.append(("B: all samples", fb))
    return CalibrationOutcome(fb.robot, fb, stages, tuple(fb.robot.pressure.pairs), pairs_cost, notes,
                              tip_fit, remounts)
