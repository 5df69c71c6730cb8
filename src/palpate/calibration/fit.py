"""Fitting a set-up to recordings: residual blocks, robust least squares, what the data cannot tell.

Two kinds of residual, each used where a recording has the columns for it:

- ``forward``: base readings + pressures → the estimator (docs/model.md §8) → tip-sensor
  reading (vs the tip F/T sensor) and tracker point (vs the tracker);
- ``shooting``: pressures with zero tip load → the boundary-value solve → tracker point
  (vs the tracker) and base reading (vs the base F/T sensor), on samples where the tip is
  free (tip sensor below ``free_force`` when there is one).

Residuals are divided by the noise sizes in :class:`Weights`, so that the fit is in units
of expected error. ``scipy.optimize.least_squares`` with a robust loss; standard errors
and near-singular directions from the SVD of the Jacobian at the solution.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from ..config import RobotConfig
from ..io.recording import Recording
from ..rod import estimate, solve, tip_sensor_reading
from .params import apply_values, param, values_of
from .setup import base_reading, model_tracker_point, pair_pressures, registration_of, tip_reading, tracked_tip

__all__ = ["CalibrationError", "Weights", "Block", "FitResult", "calibrate", "blocks_for", "model_outputs"]

#: residual (in noise units) of a sample whose model fails (no stretch root, no convergence)
FAIL_RESIDUAL = 30.0


class CalibrationError(ValueError):
    """A calibration that cannot be done as asked; the message names what is missing."""


@dataclass(frozen=True)
class Weights:
    """Noise sizes that residuals are divided by.

    ``base_input`` (6,) [N, N·m, raw sensor frame] and ``pressure_input`` (3,) [Pa]: the white
    noise of the forward estimator's *inputs*. Given, each forward sample's residual is
    whitened by its covariance ``I + A Aᵀ``, ``A`` the residual's change for a one-σ change of
    each input channel at the current parameters (errors in variables: without it a gain on
    a noisy input is pulled towards zero, because shrinking it shrinks the noise it passes on;
    docs/simulator.md §7.6).
    """

    position: float = 1e-3  # m
    force: float = 0.02  # N
    moment: float = 5e-4  # N·m
    angle: float = 2.0  # deg
    base_input: tuple[float, ...] | None = None
    pressure_input: tuple[float, ...] | None = None
    #: with input noise: the measurements' own white noise (tip force [N], tracked position [m],
    #: tracked angle [deg]) that the covariance adds, ``diag(σ/weight)² + A Aᵀ``; None: the weights
    measurement: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Block:
    """One residual block: a recording, its samples, and what to compare."""

    kind: str  # "forward" or "shooting"
    recording: Recording
    index: np.ndarray
    use_tip_force: bool = False
    use_tracker: bool = False
    use_orientation: bool = False
    use_base: bool = False
    registration: str | None = None  # the rig's tracker registration, or a remount's name
    use_base_force: bool = True  # shooting: compare the base force too, not only the moments
    #: forward: compare the tip force only on these samples (bool over ``index``; None = all)
    tip_force_mask: np.ndarray | None = None
    #: the samples of the recording this block may draw on (cross-validation), None = all
    allowed: np.ndarray | None = None

    @property
    def name(self) -> str:
        return f"{self.kind}:{self.recording.name}"


def blocks_for(recordings: Sequence[Recording], *, shooting_samples: int = 40, forward_samples: int = 400,
               free_force: float = 0.05, index: dict[str, np.ndarray] | None = None,
               registrations: dict[str, str] | None = None, free: dict[str, np.ndarray] | None = None) -> list[Block]:
    """The residual blocks that the recordings' columns allow.

    ``index`` (by recording name) restricts a recording to those samples (cross-validation).
    ``registrations`` (recording name → remount name): recordings scored against a remount's
    tracker registration; every other recording uses the rig's. ``free`` (recording name →
    boolean mask over all its samples): where the tip is free, e.g. by the corrected tip force
    (default: the raw tip force below ``free_force`` [N]).
    Raises :class:`CalibrationError` when no recording has a usable column set.
    """
    out = []
    registrations = registrations or {}
    for rec in recordings:
        idx = np.arange(len(rec)) if index is None or rec.name not in index else np.asarray(index[rec.name])
        has_trk = rec.tracker_tip is not None
        reg = registrations.get(rec.name)
        if rec.base is not None and (rec.tip is not None or has_trk):
            sel = idx[np.linspace(0, len(idx) - 1, min(forward_samples, len(idx))).astype(int)]
            out.append(Block("forward", rec, np.unique(sel), use_tip_force=rec.tip is not None, use_tracker=has_trk,
                             use_orientation=has_trk and rec.tracker_quat is not None, registration=reg,
                             allowed=idx))
        if has_trk:
            ok = idx
            if free is not None and rec.name in free:
                ok = idx[np.asarray(free[rec.name])[idx]]
            elif rec.tip is not None:
                ok = idx[np.linalg.norm(rec.tip[idx, :3], axis=1) < free_force]
            steady = ok[_steady(rec, ok)]
            if len(steady) == 0:
                continue
            sel = steady[np.linspace(0, len(steady) - 1, min(shooting_samples, len(steady))).astype(int)]
            out.append(Block("shooting", rec, np.unique(sel), use_tracker=True,
                             use_orientation=rec.tracker_quat is not None, use_base=rec.base is not None,
                             registration=reg))
    if not out:
        have = "; ".join(f"{r.name}: {', '.join(r.columns()) or 'pressures only'}" for r in recordings)
        raise CalibrationError(
            "no usable column set: calibration needs base F/T + pressures with a tip F/T sensor or a "
            f"tracker (em_tip_x, em_tip_y, em_tip_z), or pressures + a tracker; got {have}")
    return out


def _steady(rec: Recording, idx: np.ndarray, speed: float = 2e-3) -> np.ndarray:
    """Mask over ``idx`` of quasi-static samples: tracked tip speed below ``speed`` [m/s]."""
    x = rec.tracker_tip
    v = np.gradient(x, rec.t, axis=0)
    v = np.linalg.norm(v, axis=1)
    # a 0.5 s window either side must be slow too: the rig settles after a pressure step
    k = max(1, int(round(0.5 / max(np.median(np.diff(rec.t)), 1e-6))))
    vmax = np.array([v[max(0, i - k): i + k + 1].max() for i in range(len(v))])
    return vmax[idx] < speed


def _forward(robot: RobotConfig, w: np.ndarray, p: np.ndarray) -> dict:
    e = estimate(robot, w, p)
    tip = tip_sensor_reading(robot, e.contact, e.tip_frame, e.tip_wrench)
    return dict(ok=e.ok, contact=e.contact, frame=e.tip_frame, tip_wrench=e.tip_wrench, tip_reading=tip)


def model_outputs(robot: RobotConfig, block: Block, weights: Weights | None = None) -> dict:
    """Model predictions on a block's samples (base frame, SI).

    With input noise in ``weights`` (forward blocks), ``perturbed`` holds the predictions for
    each input channel moved by its one-σ noise (:class:`Weights`).
    """
    rec, i = block.recording, block.index
    p = pair_pressures(robot, rec.pressures[i])
    if block.kind == "forward":
        raw = rec.base[i]
        w = base_reading(robot, raw)
        out = _forward(robot, w, p)
        if weights is not None and (weights.base_input is not None or weights.pressure_input is not None):
            pert = []
            for j, sd in enumerate(weights.base_input or ()):
                if sd > 0:
                    d = np.zeros(6)
                    d[j] = sd
                    pert.append(_forward(robot, base_reading(robot, raw + d), p))
            for j, sd in enumerate(weights.pressure_input or ()):
                if sd > 0:
                    d = np.zeros(3)
                    d[j] = sd
                    pert.append(_forward(robot, w, pair_pressures(robot, rec.pressures[i] + d)))
            out["perturbed"] = pert
        return out
    s = solve(robot, p, np.zeros((len(i), 6)))
    return dict(ok=s.converged, contact=s.contact, frame=s.tip_frame, base=s.base_wrench)


def rest_reading(robot: RobotConfig) -> np.ndarray:
    """The model's free-hanging base reading (6,) at zero pressure and no tip load."""
    s = solve(robot, np.zeros((1, 3)), np.zeros((1, 6)))
    if not s.converged[0]:
        raise CalibrationError("the model has no free-hanging solution at zero pressure: check the robot config")
    return s.base_wrench[0]


def block_residuals(robot: RobotConfig, block: Block, out: dict, w: Weights) -> np.ndarray:
    """Residuals (n, k) of one block in noise units; failed samples get FAIL_RESIDUAL.

    With ``out["perturbed"]`` (:func:`model_outputs` given input noise) each sample's residual
    is whitened by ``I + A Aᵀ`` (:class:`Weights`)."""
    r = _residuals(robot, block, out, w)
    if out.get("perturbed"):
        A = np.stack([_residuals(robot, block, o, w) - r for o in out["perturbed"]], axis=-1)  # (n, k, m)
        ok = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(r), axis=1)
        S = np.diag(_measurement_var(block, w)) + np.einsum("nkm,nlm->nkl", np.where(ok[:, None, None], A, 0.0),
                                           np.where(ok[:, None, None], A, 0.0))
        L = np.linalg.cholesky(S)
        r = np.where(ok[:, None], np.linalg.solve(L, np.where(ok[:, None], r, 0.0)[..., None])[..., 0], r)
    bad = ~out["ok"] | ~np.all(np.isfinite(r), axis=1)
    r[bad] = FAIL_RESIDUAL
    return r


def _measurement_var(block: Block, w: Weights) -> np.ndarray:
    """(k,) variance of a forward block's residual columns from the measurements alone, in weight units."""
    m = w.measurement if w.measurement is not None else (w.force, w.position, w.angle)
    v = []
    if block.use_tip_force:
        v += [(m[0] / w.force) ** 2] * 3
    if block.use_tracker:
        v += [(m[1] / w.position) ** 2] * 3
        if block.use_orientation:
            v += [(m[2] / w.angle) ** 2] * 3
    return np.array(v)


def _residuals(robot: RobotConfig, block: Block, out: dict, w: Weights) -> np.ndarray:
    rec, i = block.recording, block.index
    cols = []
    reg = registration_of(robot, block.registration) if block.use_tracker else None
    if block.use_tip_force and block.kind == "forward":
        meas = tip_reading(robot, rec.tip[i], reference_frame(robot, block, out))
        r_f = (out["tip_reading"][:, :3] - meas[:, :3]) / w.force
        if block.tip_force_mask is not None:
            r_f = np.where(block.tip_force_mask[:, None], r_f, 0.0)
        cols.append(r_f)
    if block.use_tracker:
        x, frame = tracked_tip(reg, rec.tracker_tip[i], rec.tracker_quat[i] if block.use_orientation else None)
        cols.append((model_tracker_point(robot, reg, out["contact"], out["frame"]) - x) / w.position)
        if frame is not None:
            D = np.einsum("nji,njk->nik", frame, out["frame"])  # measured^T model
            cols.append(np.degrees(log_rotation(D)) / w.angle)
    if block.use_base and block.kind == "shooting":
        meas = base_reading(robot, rec.base[i])
        if block.use_base_force:
            cols.append((out["base"][:, :3] - meas[:, :3]) / w.force)
        cols.append((out["base"][:, 3:] - meas[:, 3:]) / w.moment)
    return np.concatenate(cols, axis=1)


def log_rotation(D) -> np.ndarray:
    """Rotation vectors (N, 3) [rad] of rotation matrices D (N, 3, 3), valid up to pi."""
    c = np.clip((np.trace(D, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    th = np.arccos(c)
    w = np.stack([D[:, 2, 1] - D[:, 1, 2], D[:, 0, 2] - D[:, 2, 0], D[:, 1, 0] - D[:, 0, 1]], 1)
    s = np.sin(th)
    f = np.where(s > 1e-6, th / np.where(s > 1e-6, 2 * s, 1.0), 0.5)
    return w * f[:, None]


def reference_frame(robot: RobotConfig, block: Block, out: dict | None = None) -> np.ndarray | None:
    """Tip frames (n, 3, 3) that orient the tip cap's weight on a block's samples: the tracked
    frame where the recording has a tracker orientation (a measurement, independent of the
    estimate), else the model's (``out["frame"]``); None when neither exists."""
    rec, i = block.recording, block.index
    if robot.mount.tip_mass_beyond == 0:
        return None
    if rec.tracker_quat is not None and robot.tracker is not None:
        _, frame = tracked_tip(registration_of(robot, block.registration), rec.tracker_tip[i], rec.tracker_quat[i])
        return frame
    return None if out is None else out["frame"]


@dataclass
class FitResult:
    """Outcome of :func:`calibrate`."""

    robot: RobotConfig
    names: list[str]
    values: np.ndarray
    stderr: np.ndarray
    cost: float
    n_residuals: int
    rms: dict[str, float]
    singular: list[str]
    singular_values: np.ndarray
    success: bool
    message: str
    n_evaluations: int
    block_rms: dict[str, dict[str, float]] = field(default_factory=dict)


def calibrate(robot: RobotConfig, recordings: Sequence[Recording], names: Sequence[str], *,
              blocks: Sequence[Block] | None = None, weights: Weights | None = None, loss: str = "soft_l1",
              max_evaluations: int = 60, progress: Callable[[int, float], None] | None = None,
              singular_ratio: float = 1e-4, ftol: float = 1e-3,
              fixed: tuple[Sequence[str], np.ndarray] | None = None) -> FitResult:
    """Fit the parameters ``names`` (see :mod:`palpate.calibration.params`) to recordings.

    Parameters
    ----------
    robot : the starting config (its values are the starting point)
    recordings : the data; blocks : residual blocks (default :func:`blocks_for`)
    names : parameters to fit; loss : ``least_squares`` loss (``soft_l1``, ``huber``, ``linear``)
    progress : called as ``progress(evaluation, cost)`` after each model evaluation
    fixed : (names, covariance) of parameters fitted before and held at their values here
        (the tip sensor's model): their uncertainty is propagated into the standard errors,
        ``cov += G cov_fixed G^T`` with ``G = -(J^T J)^-1 J^T J_fixed`` (a two-step estimator)

    Raises
    ------
    CalibrationError
        No usable columns, an unknown parameter, or a parameter that no residual depends on
        (the message names it and the columns that would determine it).
    """
    weights = weights if weights is not None else Weights()
    blocks = list(blocks) if blocks is not None else blocks_for(recordings)
    names = list(names)
    try:
        specs = [param(n) for n in names]
    except KeyError as err:
        raise CalibrationError(str(err.args[0])) from None
    x0 = values_of(robot, names)
    scale = np.array([p.scale for p in specs])
    model_idx = [k for k, p in enumerate(specs) if p.kind == "model"]
    input_idx = [k for k, p in enumerate(specs) if p.kind in ("model", "input")]
    cache: dict = {}
    count = [0]

    def build(x):
        key = tuple(np.round(x[model_idx], 15))
        if key not in cache.setdefault("rest", {}):
            r0 = apply_values(robot, [names[k] for k in model_idx], x[model_idx])
            cache["rest"] = {key: rest_reading(r0)}
        return apply_values(robot, names, x, base_rest=cache["rest"][key])

    def outputs(rob, x, b):
        sel = model_idx if b.kind == "shooting" else input_idx
        key = (b.name, tuple(np.round(x[sel], 15)))
        hit = cache.setdefault("out", {})
        if key not in hit:
            if len(hit) > 64:
                hit.clear()
            hit[key] = model_outputs(rob, b, weights)
        return hit[key]

    def fun(z):
        x = x0 + z * scale
        rob = build(x)
        res = [block_residuals(rob, b, outputs(rob, x, b), weights).ravel() for b in blocks]
        r = np.concatenate(res)
        count[0] += 1
        if progress is not None:
            progress(count[0], 0.5 * float(r @ r))
        return r

    lo = np.array([(p.lower - x) / s for p, x, s in zip(specs, x0, scale, strict=True)])
    hi = np.array([(p.upper - x) / s for p, x, s in zip(specs, x0, scale, strict=True)])
    r0 = fun(np.zeros(len(names)))
    if not np.any(r0 != FAIL_RESIDUAL):
        raise CalibrationError("the model fails on every sample at the starting point: check the robot config "
                               "(a stiffening law may be needed where the stretch equation has no root)")
    dead = []
    for k in range(len(names)):
        z = np.zeros(len(names))
        z[k] = 1e-2 if hi[k] > 1e-2 else -1e-2
        if not np.any(np.abs(fun(z) - r0) > 1e-9):
            dead.append(names[k])
    if dead:
        raise CalibrationError(
            "singular fit: no residual depends on " + ", ".join(dead) + " — "
            + "; ".join(_needs(n) for n in dead))
    sol = least_squares(fun, np.zeros(len(names)), jac="2-point", diff_step=1e-3, loss=loss, f_scale=1.0,
                        bounds=(lo, hi), max_nfev=max_evaluations, x_scale=1.0, ftol=ftol)
    J = sol.jac
    x = x0 + sol.x * scale
    rob = build(x)
    r = sol.fun
    dof = max(1, len(r) - len(names))
    s2 = float(r @ r) / dof
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    with np.errstate(divide="ignore"):
        cov = (Vt.T / np.where(sv > sv[0] * 1e-12, sv**2, np.inf)) @ Vt * s2
    if fixed is not None and len(fixed[0]):
        cov = cov + _propagated(fun, sol, names, x0, scale, robot, fixed, loss, Vt, sv, build_fixed=(
            lambda xx, fn, fv: apply_values(build(xx), list(fn), fv)), blocks=blocks, weights=weights)
    stderr = np.sqrt(np.clip(np.diag(cov), 0, None)) * scale
    singular = []
    for k, s in enumerate(sv):
        # near-singular: small against the largest, and not determined to one typical size
        # (``Param.scale``) along that direction; or numerically zero
        spread = np.sqrt(s2) / s if s > 0 else np.inf
        if s < 1e-7 * sv[0] or (s < singular_ratio * sv[0] and spread > 1.0):
            v = Vt[k]
            top = np.argsort(-np.abs(v))[:3]
            singular.append(" + ".join(f"{v[j]:+.2f}·{names[j]}" for j in top if abs(v[j]) > 0.05)
                            + f" (singular value {s / sv[0]:.1e} of the largest, ± {spread:.2g} typical sizes)")

    return FitResult(rob, names, x, stderr, float(sol.cost), len(r), summary_rms(rob, blocks, weights, cache=None),
                     singular, sv / sv[0], bool(sol.success), str(sol.message), count[0])


def _propagated(fun, sol, names, x0, scale, robot, fixed, loss, Vt, sv, *, build_fixed, blocks, weights):
    """Covariance (k, k) [scaled units] that the fixed parameters' uncertainty adds to the fit's."""
    fnames, fcov = list(fixed[0]), np.asarray(fixed[1], dtype=float)
    x = x0 + sol.x * scale
    fvals = values_of(robot, fnames)
    specs = [param(n) for n in fnames]
    if any(p.kind != "cheap" for p in specs):
        raise CalibrationError("fixed parameters must change only how a measurement is compared (kind 'cheap')")

    rob0 = build_fixed(x, fnames, fvals)
    outs = [model_outputs(rob0, b, weights) for b in blocks]  # the fixed parameters are measurement-side only

    def raw(fv):
        rob = build_fixed(x, fnames, fv)
        return np.concatenate([block_residuals(rob, b, o, weights).ravel() for b, o in zip(blocks, outs, strict=True)])

    r0 = raw(fvals)
    Jf = np.empty((len(r0), len(fnames)))
    for k, p in enumerate(specs):
        h = 1e-3 * p.scale
        fv = fvals.copy()
        fv[k] += h
        Jf[:, k] = (raw(fv) - r0) / h
    if loss != "linear":  # the rows of least_squares' Jacobian carry the robust loss's weights
        z = r0**2
        if loss == "soft_l1":
            w = (1 + z) ** -0.5 + 2 * (-0.5 * (1 + z) ** -1.5) * z
        elif loss == "huber":
            w = np.where(z <= 1, 1.0, 0.0)
        else:
            w = np.ones_like(z)
        Jf = Jf * np.sqrt(np.clip(w, 1e-15, None))[:, None]
    inv = (Vt.T / np.where(sv > sv[0] * 1e-12, sv**2, np.inf)) @ Vt  # (J^T J)^-1
    G = -inv @ (sol.jac.T @ Jf)
    return G @ fcov @ G.T


def _needs(name: str) -> str:
    p = param(name)
    if name.startswith(("tip_r", "tip_bias")):
        return f"{name} needs the tip F/T columns (tip_fx … tip_mz) with base readings"
    if name.startswith("tracker_"):
        return f"{name} needs the tracker columns (em_tip_x … em_tip_qz) of its recording"
    if p.kind == "input":
        return f"{name} needs base F/T columns (base_fx … base_mz) with a tip sensor or tracker"
    return f"{name} ({p.doc}) is not determined by these samples"


def summary_rms(robot: RobotConfig, blocks: Sequence[Block], weights: Weights, cache=None) -> dict[str, float]:
    """RMS of each residual kind [SI units] over all blocks, failed samples counted as failed."""
    acc: dict[str, list] = {}
    for b in blocks:
        out = model_outputs(robot, b)
        r = block_residuals(robot, b, out, weights)
        ok = out["ok"]
        col = 0
        parts = []
        if b.use_tip_force and b.kind == "forward":
            parts.append(("tip_force_N", 3, weights.force))
        if b.use_tracker:
            parts.append(("tracker_position_m", 3, weights.position))
            if b.use_orientation:
                parts.append(("tracker_angle_deg", 3, weights.angle))
        if b.use_base and b.kind == "shooting":
            if b.use_base_force:
                parts.append(("base_force_N", 3, weights.force))
            parts.append(("base_moment_Nm", 3, weights.moment))
        for name, k, s in parts:
            use = ok if name != "tip_force_N" or b.tip_force_mask is None else ok & b.tip_force_mask
            acc.setdefault(f"{b.kind}.{name}", []).append(r[use, col:col + k] * s)
            col += k
        acc.setdefault(f"{b.kind}.failed", []).append(np.array([[np.count_nonzero(~ok)]], float))
    out = {}
    for k, v in acc.items():
        if k.endswith("failed"):
            out[k] = float(sum(a.sum() for a in v))
        else:
            a = np.concatenate([x.reshape(-1, x.shape[-1]) for x in v], axis=0)
            out[k] = float(np.sqrt(np.mean(np.sum(a**2, axis=1)))) if len(a) else float("nan")
    return out
