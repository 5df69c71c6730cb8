"""The tip F/T sensor's own model, from free air only: bias, the cap beyond it, its rotation.

In free air the tip sensor reads the weight of what hangs beyond it (its cap, ~4 g on the
TMTDyn rig), turned with the tip: in the sensor frame ``raw_f = T^T (m R^T g) - b_f`` and
``raw_tau = T^T (c × m R^T g) - b_tau``, with R the tip frame (from the tracker, a
measurement), T the sensor → tip-frame rotation (``mount.tip_rotation``), m the cap mass
(``mount.tip_mass_beyond``), c its centre in tip-frame axes from the sensor origin
(``mount.tip_com``) and b the bias (``bias.tip``). The force part is a 7-parameter least
squares (m, T, b_f), the moment part linear in (c, b_tau) once T is known. No push enters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..config import RobotConfig
from ..io.recording import Recording
from .setup import registration_of, rotation_from_vector, tracked_tip, vector_from_rotation

__all__ = ["TipSensorFit", "fit_tip_sensor", "FORCE_PARAMS"]


@dataclass(frozen=True)
class TipSensorFit:
    """Outcome of :func:`fit_tip_sensor`.

    mass, mass_se : cap mass beyond the sensor [kg]; com, com_se (3,) [m, tip-frame axes];
    rotation (3, 3) sensor → tip frame, rotation_se_deg (3,) of its rotation vector;
    bias (6,) [N, N·m] added to the raw channels; samples : free samples used;
    rms_force_N : residual RMS of |f| after the fit; rms_force_const_N : of a constant alone;
    angle_deg : angle of ``rotation`` from the identity; cov_force (7, 7): covariance of the
    force part, in the units of :data:`FORCE_PARAMS` (kg, deg, deg, deg, N, N, N), which a later
    fit that holds them fixed propagates into its own standard errors.
    """

    mass: float
    mass_se: float
    com: np.ndarray
    com_se: np.ndarray
    rotation: np.ndarray
    rotation_se_deg: np.ndarray
    bias: np.ndarray
    samples: int
    rms_force_N: float
    rms_force_const_N: float
    angle_deg: float
    cov_force: np.ndarray


#: calibration parameter names of the tip model's force part, in the order of ``cov_force``
FORCE_PARAMS = ["tip_cap_mass", "tip_rx", "tip_ry", "tip_rz", "tip_bias_fx", "tip_bias_fy", "tip_bias_fz"]


def _cov(jac: np.ndarray, resid: np.ndarray) -> np.ndarray:
    dof = max(1, jac.shape[0] - jac.shape[1])
    s2 = float(resid @ resid) / dof
    return np.linalg.pinv(jac.T @ jac) * s2


def fit_tip_sensor(robot: RobotConfig, rec: Recording, free: np.ndarray, *,
                   registration: str | None = None) -> tuple[RobotConfig, TipSensorFit]:
    """Fit the tip sensor's model (module docstring) on the free samples ``free`` (index array)
    of a recording with tip F/T and tracker orientation columns; the tip frames come from
    the tracker through ``registration`` (the rig's, or a remount's name).

    Returns the config with ``mount.tip_rotation``, ``mount.tip_mass_beyond``, ``mount.tip_com``
    and ``bias.tip`` set, and the fit with standard errors.
    """
    from .fit import CalibrationError

    if rec.tip is None or rec.tracker_quat is None:
        raise CalibrationError(f"{rec.path}: the tip-sensor model needs tip F/T columns and the tracker "
                               "orientation (em_tip_qw … em_tip_qz)")
    free = np.asarray(free, dtype=int)
    if len(free) < 12:
        raise CalibrationError(f"{rec.path}: only {len(free)} free samples for the tip-sensor model (need 12)")
    _, R = tracked_tip(registration_of(robot, registration), rec.tracker_tip[free], rec.tracker_quat[free])
    g = np.asarray(robot.environment.gravity, dtype=float)
    u = np.einsum("nji,j->ni", R, g)  # gravity in tip-frame axes (n, 3) [m/s^2]
    f = rec.tip[free, :3]
    tau = rec.tip[free, 3:]
    # linear start: f = M u + c, M ~ m T^T
    A = np.c_[u, np.ones(len(u))]
    sol = np.linalg.lstsq(A, f, rcond=None)[0]
    M = sol[:3].T
    U, S, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    Tt = U @ np.diag([1.0, 1.0, d]) @ Vt
    m0 = max(float(S.mean()), 1e-4)

    def fres(z):
        m, v, b = z[0] * 1e-3, z[1:4], z[4:7]
        TT = rotation_from_vector(v).T
        return ((m * u @ TT.T) - b - f).ravel() / 0.01

    z0 = np.r_[m0 * 1e3, vector_from_rotation(Tt.T), -sol[3]]
    r = least_squares(fres, z0, method="lm")
    cov = _cov(r.jac, r.fun)  # z units: residuals are scaled, not the parameters
    m = float(r.x[0]) * 1e-3
    T = rotation_from_vector(r.x[1:4])
    bf = r.x[4:7]
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    # moments: raw_tau = T^T (c x m u) - b_tau = -T^T [m u]_x c - b_tau, linear in (c, b_tau)
    rows, rhs = [], []
    for k in range(len(u)):
        w = m * u[k]
        Wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        rows.append(np.c_[-T.T @ Wx, -np.eye(3)])
        rhs.append(tau[k])
    Am, bm = np.vstack(rows), np.concatenate(rhs)
    xm, *_ = np.linalg.lstsq(Am, bm, rcond=None)
    cov_m = _cov(Am, Am @ xm - bm)
    resid = (r.fun * 0.01).reshape(-1, 3)
    out = TipSensorFit(
        mass=m, mass_se=float(se[0]) * 1e-3, com=xm[:3], com_se=np.sqrt(np.clip(np.diag(cov_m), 0, None))[:3],
        rotation=T,
        rotation_se_deg=np.degrees(se[1:4]), bias=np.r_[bf, xm[3:]], samples=len(free),
        rms_force_N=float(np.sqrt(np.mean(np.sum(resid**2, axis=1)))),
        rms_force_const_N=float(np.sqrt(np.mean(np.sum((f - f.mean(0)) ** 2, axis=1)))),
        angle_deg=float(np.degrees(np.linalg.norm(r.x[1:4]))),
        cov_force=np.diag(np.r_[1e-3, [np.degrees(1.0)] * 3, [1.0] * 3]) @ cov
        @ np.diag(np.r_[1e-3, [np.degrees(1.0)] * 3, [1.0] * 3]))
    mount = robot.mount.model_copy(update={"tip_rotation": tuple(map(tuple, T.tolist())), "tip_mass_beyond": m,
                                           "tip_com": tuple(float(x) for x in xm[:3])})
    bias = robot.bias.model_copy(update={"tip": tuple(float(x) for x in out.bias)})
    return robot.model_copy(update={"mount": mount, "bias": bias}), out
