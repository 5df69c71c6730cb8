"""The base force gain without the errors-in-variables pull towards zero, and the lines' pull.

The joint fit (:mod:`.fit`) explains the tip sensor's force by the base reading through the
gain ``K``: the base reading is its *regressor*, and it is noisy (under the ``tmtdyn``
reality 14, 13, 28 mN, beside pushes whose base fz spreads by about 0.12 N). Least squares
with a noisy regressor is attenuated, ``K_ols → K var(x) / (var(x) + σ_x²)`` (Fuller,
*Measurement Error Models*, 1987, §1.1); ``--input-noise`` weighs the residuals by the
input noise but still left the twin's z row 8–15 % low (docs/control.md §7.2).

Two linear, model-free steps replace it here (``palpate calibrate --gain-fit deming``):

1. **The lines' pull** from free air (:func:`line_pull`): with nothing on the tip, the
   true base force is the appendage's weight whatever its shape (docs/conventions.md,
   overall balance), so any change of the raw force channels with the pressures is the
   lines' pull: a straight line of the raw force on the summed raw pressures, one slope
   (3,) [N/Pa] (the three lines taken alike; the ``tmtdyn`` preset's differ by 7 %).
2. **The gain by Deming regression** (:func:`deming_gain`, multivariate: Gleser 1981, Ann.
   Stat. 9, 24; Van Huffel & Vandewalle 1991, *The Total Least Squares Problem*, §3) on the
   pushed samples: ``y = K x + k0`` with ``x`` the raw base force (line pull taken off) and
   ``y`` the tip sensor's force turned into the sensor's axes, both noisy with known
   per-channel σ (measured on the recording's quiet samples, :func:`.pipeline.input_noise`).
   After whitening by those σ every column carries unit noise and the total least squares
   solution (the SVD of the whitened, centred data) is consistent.

Pure numpy: no files, no printing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import RobotConfig
from ..io.recording import Recording
from .fit import CalibrationError, rest_reading
from .setup import registration_of, tip_reading, tracked_tip

__all__ = ["deming_gain", "ols_gain", "line_pull", "GainRefit", "refit_base_gain"]

#: pushed samples: the tip sensor's corrected force above this [N] (validation.LOADED_FORCE)
PUSHED_FORCE = 0.1
#: free samples for the lines' pull: the raw tip force below this [N] (the input noise's rule)
FREE_FORCE = 0.05
BOOTSTRAP = 200


def ols_gain(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ordinary least squares ``y ≈ K x + k0`` (x (n, p), y (n, q)): K (q, p), k0 (q,).
    Attenuated when ``x`` is noisy; here for comparison (and the tests)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    xm, ym = x.mean(0), y.mean(0)
    K = np.linalg.lstsq(x - xm, y - ym, rcond=None)[0].T
    return K, ym - K @ xm


def deming_gain(x: np.ndarray, y: np.ndarray, sx, sy) -> tuple[np.ndarray, np.ndarray]:
    """Multivariate Deming regression ``y ≈ K x + k0`` with noise in both.

    Parameters
    ----------
    x : (n, p) regressor samples (noisy, white noise σ ``sx`` per column)
    y : (n, q) response samples (noisy, σ ``sy`` per column); any units
    sx, sy : (p,), (q,) noise standard deviations (> 0), in the units of x and y

    Returns
    -------
    K (q, p), k0 (q,). The whitened, centred data ``[x/sx, y/sy]`` lie near a p-dimensional
    subspace; its orthogonal complement (the q smallest right singular vectors ``[V12; V22]``)
    gives ``y_w = −V22⁻ᵀ V12ᵀ x_w`` (total least squares, Van Huffel & Vandewalle 1991 §3.2).

    Raises
    ------
    ValueError : fewer samples than p + q + 1, a σ not positive, or a degenerate solution
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    sx = np.broadcast_to(np.asarray(sx, dtype=float), (x.shape[1],))
    sy = np.broadcast_to(np.asarray(sy, dtype=float), (y.shape[1],))
    p, q = x.shape[1], y.shape[1]
    if len(x) != len(y) or len(x) < p + q + 1:
        raise ValueError(f"deming_gain: need matching x, y with at least {p + q + 1} samples; got {len(x)}, {len(y)}")
    if not (np.all(sx > 0) and np.all(sy > 0)):
        raise ValueError(f"deming_gain: noise σ must be > 0; got sx {sx.tolist()}, sy {sy.tolist()}")
    xm, ym = x.mean(0), y.mean(0)
    Z = np.concatenate([(x - xm) / sx, (y - ym) / sy], axis=1)
    _, _, Vt = np.linalg.svd(Z, full_matrices=False)
    V = Vt.T[:, p:]  # (p+q, q): the noise-only directions
    V12, V22 = V[:p], V[p:]
    if abs(np.linalg.det(V22)) < 1e-12:
        raise ValueError("deming_gain: no total least squares solution (the response's block is singular)")
    Kw = -np.linalg.solve(V22.T, V12.T)  # (q, p): y_w = Kw x_w
    K = (sy[:, None] * Kw) / sx[None, :]
    return K, ym - K @ xm


def line_pull(force_raw: np.ndarray, pressures_raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Slope (3,) [N/Pa] of the raw base force (n, 3) on the summed raw pressures (n, 3) [Pa]
    over free-air samples (a straight line with an intercept), and its standard error (3,)
    (white residuals assumed)."""
    s = np.sum(np.asarray(pressures_raw, dtype=float), axis=1)
    if len(s) < 10 or np.ptp(s) <= 0:
        raise CalibrationError(f"line pull: {len(s)} free-air samples over a pressure range of "
                               f"{np.ptp(s) if len(s) else 0:.0f} Pa; it needs free air at several pressures")
    A = np.column_stack([np.ones_like(s), s])
    f = np.asarray(force_raw, dtype=float)
    coef = np.linalg.lstsq(A, f, rcond=None)[0]
    r = f - A @ coef
    var = np.sum(r**2, axis=0) / max(1, len(s) - 2)
    return coef[1], np.sqrt(var * np.linalg.inv(A.T @ A)[1, 1])


@dataclass(frozen=True)
class GainRefit:
    """The refitted set-up: ``robot`` (``mount.force_gain``, ``mount.line_force``,
    ``bias.base`` forces replaced), the gain K (3, 3) and its bootstrap standard errors
    (3, 3), the joint fit's K before, the lines' slope (3,) [N/Pa, sensor frame] and its
    standard error, the
    sample counts, and the noise used (σ_x (3,) [N] base, σ_y [N] tip)."""

    robot: RobotConfig
    gain: np.ndarray
    gain_se: np.ndarray
    gain_before: np.ndarray
    line_force: np.ndarray
    line_force_se: np.ndarray
    free_samples: int
    pushed_samples: int
    sigma_base: np.ndarray
    sigma_tip: float


def refit_base_gain(robot: RobotConfig, rec: Recording, registration: str | None = None,
                    seed: int = 0) -> GainRefit:
    """The base force gain and the lines' pull of a calibrated ``robot`` from one recording
    with base F/T, tip F/T and tracker columns (module docstring).

    ``robot`` is the joint fit's config (its mount rotation, tip sensor model and tracker
    registration are kept; ``force_scale`` must be 1). The bias of the force channels is set
    so that the model's base force equals the weight plus the tip sensor's force on the
    pushes' mean. ``seed`` fixes the bootstrap of the standard errors.

    Raises
    ------
    CalibrationError : a column missing, too few free or pushed samples
    """
    from .pipeline import input_noise

    if rec.base is None or rec.tip is None or rec.tracker_quat is None:
        raise CalibrationError(f"{rec.path}: --gain-fit deming needs base F/T, tip F/T and tracker orientation "
                               "columns (the tip force in the base frame is its reference)")
    if robot.mount.force_scale != 1.0:
        raise CalibrationError("--gain-fit deming: mount.force_scale must be 1 (the gain matrix carries the scale)")
    free = np.linalg.norm(rec.tip[:, :3], axis=1) < FREE_FORCE
    line, line_se = line_pull(rec.base[free, :3], rec.pressures[free])
    x_all = rec.base[:, :3] - np.sum(rec.pressures, axis=1)[:, None] * line
    _, frame = tracked_tip(registration_of(robot, registration), rec.tracker_tip, rec.tracker_quat)
    tr = tip_reading(robot, rec.tip, frame)[:, :3]
    pushed = np.linalg.norm(tr, axis=1) > PUSHED_FORCE
    if pushed.sum() < 20:
        raise CalibrationError(f"{rec.path}: {int(pushed.sum())} pushed samples (tip force > {PUSHED_FORCE} N); "
                               "the gain needs at least 20")
    R = np.asarray(robot.mount.rotation)
    y_all = np.einsum("nij,nj->ni", frame, tr) @ R  # Rᵀ (tip force, base frame): the sensor's axes
    sb, _, sm = input_noise(rec)
    sx, sy = np.asarray(sb[:3], dtype=float), float(sm[0])
    if not (np.isfinite(sy) and sy > 0):
        raise CalibrationError(f"{rec.path}: no tip-sensor noise measurable on its quiet samples")
    x, y = x_all[pushed], y_all[pushed]
    K, k0 = deming_gain(x, y, sx, sy)
    rng = np.random.default_rng(seed)
    boot = []
    for _ in range(BOOTSTRAP):
        i = rng.integers(0, len(x), len(x))
        try:
            boot.append(deming_gain(x[i], y[i], sx, sy)[0])
        except ValueError:
            continue
    se = np.std(np.asarray(boot), axis=0, ddof=1) if len(boot) > 2 else np.full((3, 3), np.nan)
    # bias: R K (x + b) = W + R y on the pushes' mean, i.e. K b = k0 + Rᵀ W
    W = rest_reading(robot.model_copy(update={"mount": robot.mount.model_copy(update={"line_force": (0.0,) * 3})}))[:3]
    b_f = np.linalg.solve(K, k0 + R.T @ W)
    bias = robot.bias.model_copy(update={"base": tuple(map(float, b_f)) + tuple(robot.bias.base[3:])})
    mount = robot.mount.model_copy(update={"force_gain": tuple(tuple(map(float, r)) for r in K),
                                           "line_force": tuple(map(float, line))})
    out = robot.model_copy(update={"mount": mount, "bias": bias})
    return GainRefit(out, K, se, np.asarray(robot.mount.force_gain, dtype=float), line, line_se, int(free.sum()),
                     int(pushed.sum()), sx, sy)
