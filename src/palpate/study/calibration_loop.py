"""Calibration closes the loop on the twin (issue 18, item 4; docs/simulator.md §7.6).

A twin rig under a drawn ``[reality]`` is recorded like TMTDyn's Load1
(:func:`palpate.sim.rig_recording.rig_recording`), calibrated by the library function behind
``palpate calibrate`` (:func:`palpate.calibration.pipeline.calibrate_setup`, the full 3×3
base-force gain), and each fitted value is compared with the drawn truth in units of its
reported standard error. The reality and the fit parameterise the rig differently; the map
is :func:`fit_truth`:

* ``base_gain`` K (the config's ``F_b = R K f_s``) is the inverse of the reality's gain G
  (``reading = rest + G (S − rest)``): ``K = G⁻¹`` of the recording's own run;
* ``moment_scale`` is ``1 / g_m`` of that run;
* the sensor's yaw about the backbone is a gauge (docs/validation.md): the fit's base frame
  is the true one turned by ψ about z such that its mount rotation ``Rz(ψ) R_m`` has no z
  component; in that frame the layout angle is the config's + ψ, the tilt is
  ``Rz(ψ) R_m``'s x, y components, and the tracker registration is ``Rz(ψ) R_trk, Rz(ψ) o``;
* ``base_bias_f*`` (beyond the model's own free-hanging reading) is what the tare leaves:
  the tare window's noise mean (the mass beyond the tip sensor, which the reality adds to
  the body and the config does not, is tared away with the rest reading);
* the tip sensor's cap: mass, centre (on the axis, midway from sensor to contact) and mount.

Pure functions; the benchmark ``benchmarks/calibration_loop.py`` prints.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..calibration.params import GAIN_NAMES
from ..calibration.pipeline import CalibrationOutcome, calibrate_setup
from ..calibration.setup import raw_to_model, vector_from_rotation
from ..config import RobotConfig
from ..rod import estimate
from ..sim.phantom import SensorsConfig
from ..sim.reality import RealityConfig
from ..sim.rig_recording import RigTruth, rig_recording

__all__ = ["CALIBRATION_EXTRA", "DrawCheck", "fit_truth", "check_draw", "coverage", "config_for_runs",
           "gauge_yaw"]

#: what the loop fits beyond the defaults: ``palpate calibrate --fit-also stiffening moment_scale
#: base_gain`` (make calibrate-real's, with the stretch law named since the twin's draws it)
CALIBRATION_EXTRA = ("stiffening", "moment_scale", *GAIN_NAMES)


@dataclass(frozen=True)
class DrawCheck:
    """One draw: fitted values, their standard errors and the truth, in the fit's units.

    ``names`` (k,) the fit's parameters then ``tip_cap_mass``, ``tip_com_{x,y,z}``,
    ``tip_rot_{x,y,z}`` (the tip sensor's own free-air fit); ``z`` (k,) = (value − truth) / se;
    ``pairs_ok``: the channel map found is the true one; ``seconds``: the calibration's wall time.
    """

    seed: int
    names: tuple[str, ...]
    values: np.ndarray
    stderr: np.ndarray
    truth: np.ndarray
    z: np.ndarray
    pairs_ok: bool
    seconds: float

    def within(self, k: float = 2.0) -> np.ndarray:
        """(k,) bool: |z| ≤ k."""
        return np.abs(self.z) <= k


def _rz(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def gauge_yaw(mount_rotation: np.ndarray) -> float:
    """ψ [rad]: the turn about z that takes the true base frame to the fit's, the one in which
    the base sensor's mount ``Rz(ψ) R_m`` has a rotation vector without z component."""
    R = np.asarray(mount_rotation, dtype=float)
    psi = -float(vector_from_rotation(R)[2])
    for _ in range(20):  # Newton on the z component (≈ −1 per radian for small tilts)
        f = vector_from_rotation(_rz(psi) @ R)[2]
        h = 1e-7
        d = (vector_from_rotation(_rz(psi + h) @ R)[2] - f) / h
        psi -= f / d
        if abs(f) < 1e-14:
            break
    return psi


def fit_truth(truth: RigTruth, outcome: CalibrationOutcome, nominal: RobotConfig) -> dict[str, float]:
    """The drawn truth of each fitted parameter, in the fit's parameterisation (module docstring).

    Parameters
    ----------
    truth : the twin recording's truth; outcome : the calibration of that recording
    nominal : the config the calibration started from

    Returns
    -------
    name → value in the fit's units (deg for angles, m, Pa, -), for every name of
    ``outcome.fit.names`` that has a truth, plus the tip sensor's ``tip_cap_mass`` [kg],
    ``tip_com_{x,y,z}`` [m] and ``tip_rot_{x,y,z}`` [deg].
    """
    draw, run = truth.draw, truth.run
    psi = gauge_yaw(draw.mount_rotation)
    Q = _rz(psi)
    mount = Q @ draw.mount_rotation
    reg = Q @ truth.tracker_rotation
    out: dict[str, float] = {
        "youngs_modulus": nominal.module.youngs_modulus * draw.youngs_modulus_scale,
        "layout_angle": nominal.chambers.layout_angle + math.degrees(psi),
        "moment_scale": 1.0 / run.base_moment_gain,
    }
    out["stiffening"] = draw.stiffening if draw.stiffening is not None else nominal.module.stiffening
    for k, a in enumerate("xyz"):
        out[f"mount_r{a}"] = math.degrees(vector_from_rotation(mount)[k])
        out[f"tracker_r{a}"] = math.degrees(vector_from_rotation(reg)[k])
        out[f"tracker_o{a}"] = float((Q @ truth.tracker_offset)[k])
        out[f"tracker_s{a}"] = float(truth.tip_sensor_offset[k])
        out[f"tracker_q{a}"] = math.degrees(vector_from_rotation(truth.tip_sensor_rotation)[k])
        # the Nano17's mount, where the fit takes it from the pushes (no cap shows in free air)
        out[f"tip_r{a}"] = math.degrees(vector_from_rotation(truth.tip_rotation)[k])
    K = np.linalg.inv(run.base_force_gain)
    for i, a in enumerate("xyz"):
        for j, b in enumerate("xyz"):
            out[f"base_gain_{a}{b}"] = float(K[i, j])
    # the bias beyond the model's own free-hanging reading: the tare window's noise mean. (The
    # weight beyond the tip sensor, which the model's body lacks, is tared away: the model
    # then reads its own weight plus the true change since rest, as it should.)
    delta = truth.base_tare_noise[:3]
    for k, a in enumerate("xyz"):
        out[f"base_bias_f{a}"] = float(delta[k])
    out["tip_cap_mass"] = draw.tip_mass
    for k, a in enumerate("xyz"):
        out[f"tip_com_{a}"] = float(truth.cap_com[k])
    out.update({f"tip_rot_{a}": 0.0 for a in "xyz"})  # compared as the rotation between them
    return out


def check_draw(robot: RobotConfig, reality: RealityConfig, sensors: SensorsConfig, seed: int, *,
               extra: tuple[str, ...] = CALIBRATION_EXTRA, max_evaluations: int = 60,
               errors_in_variables: bool = False) -> tuple[DrawCheck, CalibrationOutcome, RigTruth]:
    """Record the twin rig of ``seed``, calibrate it from ``robot`` and score every parameter.

    Parameters
    ----------
    robot : the nominal config (the calibration's start and the twin's nominal appendage)
    reality : the ``[reality]`` table drawn; sensors : the twin's datasheet sensors
    seed : the draw (the experiment seed of :func:`palpate.sim.reality.draw_reality`)
    extra : parameters fitted beyond the defaults; max_evaluations : per stage
    errors_in_variables : weigh the forward residuals by the measured input noise
        (``calibrate_setup(errors_in_variables=True)``, ``palpate calibrate --input-noise``)

    Returns
    -------
    the check, the calibration outcome and the recording's truth
    """
    rec, truth = rig_recording(robot, reality, sensors, seed)
    t0 = time.perf_counter()
    out = calibrate_setup(robot, [rec], extra=list(extra), max_evaluations=max_evaluations,
                          errors_in_variables=errors_in_variables)
    secs = time.perf_counter() - t0
    tr = fit_truth(truth, out, robot)
    fit = out.fit
    names, vals, ses, tvals = [], [], [], []
    for n, v, s in zip(fit.names, fit.values, fit.stderr, strict=True):
        if n in tr:
            names.append(n)
            vals.append(float(v))
            ses.append(float(s))
            tvals.append(tr[n])
    tip = out.tip_sensor
    if tip is not None:
        names += ["tip_cap_mass", "tip_com_x", "tip_com_y", "tip_com_z"]
        vals += [tip.mass, *tip.com]
        ses += [tip.mass_se, *tip.com_se]
        tvals += [tr["tip_cap_mass"], tr["tip_com_x"], tr["tip_com_y"], tr["tip_com_z"]]
        err = np.degrees(vector_from_rotation(truth.tip_rotation.T @ tip.rotation))
        names += ["tip_rot_x", "tip_rot_y", "tip_rot_z"]
        vals += list(err)
        ses += list(tip.rotation_se_deg)
        tvals += [0.0, 0.0, 0.0]
    v, s, t = np.array(vals), np.array(ses), np.array(tvals)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (v - t) / s
    pairs_ok = tuple(out.pairs) == tuple(robot.pressure.pairs)
    return DrawCheck(int(seed), tuple(names), v, s, t, z, pairs_ok, secs), out, truth


#: parameter groups of the coverage table
GROUPS = {
    "module (E, beta)": ("youngs_modulus", "stiffening"),
    "layout, base tilt": ("layout_angle", "mount_rx", "mount_ry"),
    "moment scale": ("moment_scale",),
    "base force gain (9)": tuple(GAIN_NAMES),
    "base force bias (3)": ("base_bias_fx", "base_bias_fy", "base_bias_fz"),
    "tracker registration (12)": tuple(f"tracker_{k}{a}" for k in "rosq" for a in "xyz"),
    "tip cap mass": ("tip_cap_mass",),
    "tip cap centre, mount (6)": ("tip_com_x", "tip_com_y", "tip_com_z", "tip_rot_x", "tip_rot_y", "tip_rot_z",
                                  "tip_rx", "tip_ry", "tip_rz"),
}


def coverage(checks: list[DrawCheck], k: float = 2.0) -> dict[str, tuple[int, int]]:
    """(within k se, total) per group of :data:`GROUPS` and ``"all"`` over the draws."""
    out: dict[str, tuple[int, int]] = {}
    tot = [0, 0]
    for g, names in GROUPS.items():
        inside = n = 0
        for c in checks:
            w = c.within(k)
            for j, name in enumerate(c.names):
                if name in names:
                    inside += int(w[j])
                    n += 1
        out[g] = (inside, n)
        tot[0] += inside
        tot[1] += n
    out["all"] = (tot[0], tot[1])
    return out


def config_for_runs(calibrated: RobotConfig, truth: RigTruth) -> RobotConfig:
    """The calibrated config moved to the twin's untared run files.

    The calibration recording was tared at rest (as real ones are); the twin's palpation runs
    are not (they start at their scenario pressures). Taring a run at rest subtracts the base
    sensor's reading there, ``R_mᵀ`` of the true free-hanging wrench (the same for every run
    of the rig) plus the run's own sensor bias, which stays an error as for the ideal twin.
    The config's ``[bias]`` takes that reading off instead.
    """
    b = np.asarray(calibrated.bias.base, dtype=float) - truth.rest_sensor
    return calibrated.model_copy(update={"bias": replace_bias(calibrated, b)})


def replace_bias(robot: RobotConfig, base: np.ndarray):
    """``robot.bias`` with the base bias (6,) [N, N·m, sensor frame] replaced."""
    return robot.bias.model_copy(update={"base": tuple(float(x) for x in base)})


def contact_errors(robot: RobotConfig, runs) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per scenario, the estimate against the twin's truth on contact samples (valid, true
    indentation > 0) of the continuum runs: (|tip position error| (n,) [m], |tip force error|
    (n,) [N], |true tip force| (n,) [N]). The run's raw channels go through the config's set-up
    tables (:func:`palpate.calibration.setup.raw_to_model`; the nominal config has none)."""
    out: dict[str, list] = {}
    for r in runs:
        if r.spec.probe != "continuum":
            continue
        c = r.columns
        ok = (c["sim_status"] == 0) & (c["true_indentation"] > 0)
        if not ok.any():
            continue
        W = np.stack([c[f"base_{k}"] for k in ("fx", "fy", "fz", "mx", "my", "mz")], 1)[ok]
        P = np.stack([c[f"p{j}"] for j in (1, 2, 3)], 1)[ok]
        e = estimate(robot, *raw_to_model(robot, W, P))
        good = e.status == 0
        cp = np.stack([c[f"true_p{k}"] for k in "xyz"], 1)[ok][good]
        F = np.stack([c[f"true_f{k}"] for k in "xyz"], 1)[ok][good]
        acc = out.setdefault(r.spec.scenario, [[], [], []])
        acc[0].append(np.linalg.norm(e.contact[good] - cp, axis=1))
        acc[1].append(np.linalg.norm(e.tip_wrench[good, :3] - F, axis=1))
        acc[2].append(np.linalg.norm(F, axis=1))
    return {s: tuple(np.concatenate(v) for v in a) for s, a in out.items()}


def error_summary(errs: dict) -> dict[str, float]:
    """Pooled over scenarios: contact samples, mean tip position error [mm], mean tip force
    error [N], mean |force| [N] and their ratio [%] (mean |error| over mean |force|)."""
    pe = np.concatenate([v[0] for v in errs.values()])
    fe = np.concatenate([v[1] for v in errs.values()])
    fm = np.concatenate([v[2] for v in errs.values()])
    return {"samples": int(pe.size), "position_mm": 1e3 * float(pe.mean()), "force_N": float(fe.mean()),
            "mean_force_N": float(fm.mean()), "force_pct": 100.0 * float(fe.mean() / fm.mean())}


__all__ += ["GROUPS", "replace_bias", "contact_errors", "error_summary"]
