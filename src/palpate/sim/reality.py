"""How the twin's true appendage and sensors differ from the robot config (``[reality]``).

On the ideal twin the estimator is given the very appendage the simulator used. A real
rig is not like that (docs/validation.md). The ``[reality]`` table of the phantom config
(or ``--reality NAME|FILE.toml``) sets how the twin's *true* appendage and sensors differ
from the robot config that the estimator is later given (docs/simulator.md §7):

* the appendage: Young's modulus and stretch law (β), a tip mass beyond the tip sensor;
* the base F/T sensor: a force gain matrix and a moment gain acting on the load change
  since its tare (the appendage hanging free at zero pressure), a mount misalignment,
  extra bias, drift and white noise;
* the pressures: per-channel gains and offsets, extra white noise, a sync lag against
  the F/T stream, and a pressure-dependent pull of the lines on the base.

Draws are seeded: the rig's constants once per phantom (the experiment seed), the
run-to-run parts once per run (the run's seed key), from their own streams, so the other
draws of the twin do not move. ``none`` (the default, every effect off) leaves every run
file bit for bit as it was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, ValidationError, model_validator

from ..config import ConfigError, RobotConfig, StrictModel, builtin_config_path, format_validation, read_config_toml

__all__ = ["RealityConfig", "RealityDraw", "RunReality", "load_reality", "reality_from_dict",
           "builtin_reality_names", "draw_reality", "draw_run_reality", "true_robot",
           "distal_mass_load", "base_sensor_reality", "run_noise_rng", "apply_run_reality",
           "pressure_reality", "invert_reality", "REALITY_NONE"]

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
_I3: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
# salt of the reality streams: independent of the twin's variation and sensor streams
_SALT = 0x5EA1


class RealityConfig(StrictModel):
    """``[reality]``: the twin's truth against the robot config (docs/simulator.md §7).

    Per phantom (one draw per experiment, from its seed): ``youngs_modulus_*``,
    ``stiffening*``, ``tip_mass*``, ``base_force_gain``, ``pressure_gain_rel_std``,
    ``line_force*``, ``mount_*``. Per run: ``base_force_gain_run_std``,
    ``base_moment_gain_rel_std``, ``base_bias_std``, ``base_drift_std``,
    ``pressure_offset_std``, ``sync_lag_max``. Per sample: ``base_noise_std``,
    ``pressure_noise_std``. Base-sensor vectors are [fx, fy, fz (N), mx, my, mz (N·m)]
    in the sensor frame.
    """

    name: str = Field("none", description="preset name, for the record")
    youngs_modulus_scale: float = Field(1.0, gt=0, description="true E / the config's E")
    youngs_modulus_rel_std: float = Field(0.0, ge=0, description="log-normal spread per phantom")
    stiffening: float | None = Field(None, ge=0, description="true beta (None: the config's)")
    stiffening_std: float = Field(0.0, ge=0, description="spread of beta per phantom")
    tip_mass: float = Field(0.0, ge=0, description="[kg] beyond the tip sensor, unknown to the config")
    tip_mass_std: float = Field(0.0, ge=0, description="[kg] per phantom")
    tip_mass_offset: float | None = Field(
        None, ge=0, description="[m] module tip to that mass (None: midway from sensor to contact)")
    base_force_gain: Mat3 = Field(_I3, description="reading = G (F - F_rest) + F_rest, row-major")
    base_force_gain_run_std: float = Field(0.0, ge=0, description="per element, per run")
    base_moment_gain: float = Field(1.0, gt=0, description="moment reading / true, after the tare")
    base_moment_gain_rel_std: float = Field(0.0, ge=0, description="log-normal spread per run")
    base_bias_std: Vec6 = Field((0.0,) * 6, description="extra offset per run [N, N·m]")
    base_drift_std: Vec6 = Field((0.0,) * 6, description="extra drift rate per run [N/s, N·m/s]")
    base_noise_std: Vec6 = Field((0.0,) * 6, description="extra white noise [N, N·m]")
    pressure_gain_rel_std: float = Field(0.0, ge=0, description="reading gain per channel, per phantom")
    pressure_offset_std: float = Field(0.0, ge=0, description="[Pa] reading offset per channel, per run")
    pressure_noise_std: Vec3 = Field((0.0,) * 3, description="[Pa] extra white noise per channel")
    line_force: Vec3 = Field((0.0,) * 3, description="[N/Pa] pull of line k on the base, along +z")
    line_force_std: float = Field(0.0, ge=0, description="[N/Pa] per channel, per phantom")
    mount_tilt_std: float = Field(0.0, ge=0, description="[deg] about x and y, per phantom")
    mount_yaw_std: float = Field(0.0, ge=0, description="[deg] about z, per phantom")
    sync_lag_max: float = Field(0.0, ge=0, description="[s] pressures lag U(-max, max), per run")

    @model_validator(mode="after")
    def _check(self) -> RealityConfig:
        det = float(np.linalg.det(np.asarray(self.base_force_gain, dtype=float)))
        if not det > 0.1:
            raise ValueError(f"base_force_gain: a sensor's gain matrix must be well invertible with a "
                             f"positive determinant (got det = {det:.3g}; the identity is 1)")
        return self

    @property
    def is_none(self) -> bool:
        """Every effect off: the twin is the robot config exactly."""
        return self.model_dump(exclude={"name"}) == REALITY_NONE.model_dump(exclude={"name"})


REALITY_NONE = RealityConfig()


@dataclass(frozen=True)
class RealityDraw:
    """The rig's constants of one phantom (SI; matrices (3, 3), base frame ← sensor frame).

    ``rest`` (6,) is the true free-hanging base wrench at zero pressure (the tare point)
    in the base frame; filled by :func:`draw_reality` when given the robot.
    """

    config: RealityConfig
    youngs_modulus_scale: float
    stiffening: float | None
    tip_mass: float
    base_force_gain: np.ndarray
    pressure_gain: np.ndarray
    line_force: np.ndarray
    mount_rotation: np.ndarray
    rest: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-shaped record of the draw (the manifest's ``reality.drawn``)."""
        return {"youngs_modulus_scale": self.youngs_modulus_scale, "stiffening": self.stiffening,
                "tip_mass": self.tip_mass, "base_force_gain": self.base_force_gain.tolist(),
                "pressure_gain": self.pressure_gain.tolist(),
                "line_force": self.line_force.tolist(),
                "mount_rotation": self.mount_rotation.tolist(), "rest_wrench": self.rest.tolist()}


@dataclass(frozen=True)
class RunReality:
    """The run-to-run part of one run: base force gain (3, 3), moment gain, bias (6,),
    drift rate (6,), pressure offsets (3,) [Pa], sync lag [s] (pressures read late by it)."""

    base_force_gain: np.ndarray
    base_moment_gain: float
    base_bias: np.ndarray
    base_drift: np.ndarray
    pressure_offset: np.ndarray
    sync_lag: float

    def to_dict(self) -> dict[str, Any]:
        return {"base_force_gain": self.base_force_gain.tolist(),
                "base_moment_gain": self.base_moment_gain, "base_bias": self.base_bias.tolist(),
                "base_drift": self.base_drift.tolist(),
                "pressure_offset": self.pressure_offset.tolist(), "sync_lag": self.sync_lag}


def _rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """Rotation matrix of a rotation vector [rad] (Rodrigues)."""
    v = np.array([rx, ry, rz], dtype=float)
    a = float(np.linalg.norm(v))
    if a == 0.0:
        return np.eye(3)
    k = v / a
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(a) * K + (1.0 - math.cos(a)) * (K @ K)


def true_robot(robot: RobotConfig, draw: RealityDraw) -> RobotConfig:
    """The twin's true appendage: the config with the drawn modulus, stretch law and the
    extra tip mass (its centre of mass moved to the combined one)."""
    mod = robot.module
    upd = {"youngs_modulus": mod.youngs_modulus * draw.youngs_modulus_scale}
    if mod.shear_modulus is not None:
        upd["shear_modulus"] = mod.shear_modulus * draw.youngs_modulus_scale
    if draw.stiffening is not None:
        upd["stiffening"] = draw.stiffening
    out = robot.model_copy(update={"module": mod.model_copy(update=upd)})
    if draw.tip_mass > 0.0:
        tip = robot.tip
        lx = _distal_offset(robot, draw.config)
        m = tip.mass + draw.tip_mass
        com = (tip.mass * tip.l_com + draw.tip_mass * lx) / m
        out = out.model_copy(update={"tip": tip.model_copy(update={"mass": m, "com_offset": com})})
    return out


def _distal_offset(robot: RobotConfig, cfg: RealityConfig) -> float:
    t = robot.tip
    return cfg.tip_mass_offset if cfg.tip_mass_offset is not None else 0.5 * (t.sensor_offset + t.length)


def distal_mass_load(robot: RobotConfig, draw: RealityDraw, tip_frame: np.ndarray) -> np.ndarray:
    """(N, 6) load of the extra tip mass on the part beyond the tip sensor, as a tip load
    (base frame, moment about the contact point): what the tip sensor reads of it."""
    R = np.asarray(tip_frame, dtype=float)
    n = R.shape[0]
    out = np.zeros((n, 6))
    if draw.tip_mass <= 0.0:
        return out
    g = np.asarray(robot.environment.gravity, dtype=float)
    w = draw.tip_mass * g
    lever = _distal_offset(robot, draw.config) - robot.tip.length  # along d3, from c
    r = lever * R[:, :, 2]
    out[:, :3] = w
    out[:, 3:] = np.cross(r, w)
    return out


def draw_reality(cfg: RealityConfig, seed: int, robot: RobotConfig | None = None) -> RealityDraw:
    """The rig's constants of the phantom of experiment ``seed``.

    With ``robot`` the true free-hanging wrench at zero pressure (the tare point) is
    solved; without it ``rest`` is zero.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, _SALT]))
    e_scale = cfg.youngs_modulus_scale * math.exp(cfg.youngs_modulus_rel_std * rng.standard_normal())
    beta_n = rng.standard_normal()
    beta = None if cfg.stiffening is None else max(0.0, cfg.stiffening + cfg.stiffening_std * beta_n)
    m = max(0.0, cfg.tip_mass + cfg.tip_mass_std * rng.standard_normal())
    pg = 1.0 + cfg.pressure_gain_rel_std * rng.standard_normal(3)
    lf = np.asarray(cfg.line_force, dtype=float) + cfg.line_force_std * rng.standard_normal(3)
    tilt = np.radians(cfg.mount_tilt_std) * rng.standard_normal(2)
    yaw = math.radians(cfg.mount_yaw_std) * rng.standard_normal()
    d = RealityDraw(cfg, float(e_scale), beta, float(m), np.asarray(cfg.base_force_gain, dtype=float),
                    pg, lf, _rotation(tilt[0], tilt[1], yaw), np.zeros(6))
    if robot is None or cfg.is_none:
        return d
    from ..rod import solve

    r = solve(true_robot(robot, d), np.zeros(3), tip_wrench=np.zeros(6))
    return replace(d, rest=np.asarray(r.base_wrench, dtype=float))


def draw_run_reality(cfg: RealityConfig, draw: RealityDraw, seed: int,
                     key: tuple[int, ...]) -> RunReality:
    """The run-to-run part of the run with ``key`` (its :class:`RunSpec` seed key)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, *key, _SALT]))
    G = draw.base_force_gain + cfg.base_force_gain_run_std * rng.standard_normal((3, 3))
    gm = cfg.base_moment_gain * math.exp(cfg.base_moment_gain_rel_std * rng.standard_normal())
    bias = rng.standard_normal(6) * np.asarray(cfg.base_bias_std)
    drift = rng.standard_normal(6) * np.asarray(cfg.base_drift_std)
    po = rng.standard_normal(3) * cfg.pressure_offset_std
    lag = cfg.sync_lag_max * (2.0 * rng.uniform() - 1.0)
    return RunReality(G, float(gm), bias, drift, po, float(lag))


def run_noise_rng(seed: int, key: tuple[int, ...]) -> np.random.Generator:
    """Generator of a run's extra white noise (its own stream)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, *key, _SALT, 1]))


def base_sensor_reality(wrench: np.ndarray, pressures: np.ndarray, t: np.ndarray,
                        draw: RealityDraw, run: RunReality,
                        rng: np.random.Generator | None) -> np.ndarray:
    """What the true base sensor puts out (before its datasheet model) for the true wrench.

    Parameters
    ----------
    wrench : (N, 6) true base wrench [F_b, M_b], base frame (docs/model.md §1)
    pressures : (N, 3) true channel pressures [Pa] (the lines pull with them)
    t : (N,) sample times [s]
    draw, run : the phantom's and the run's reality
    rng : generator of the extra white noise (None: none)

    Returns
    -------
    (N, 6) reading in the sensor frame: ``R_mᵀ`` of the wrench plus the lines' pull,
    then the gains on the change since the tare, ``S_rest + G (S - S_rest)`` for the
    force and ``× g_m`` for the moment, plus bias, drift and noise.
    """
    W = np.asarray(wrench, dtype=float).copy()
    W[:, 2] += np.asarray(pressures, dtype=float) @ draw.line_force
    Rt = draw.mount_rotation.T
    S = np.concatenate([W[:, :3] @ Rt.T, W[:, 3:] @ Rt.T], axis=1)
    rest = np.concatenate([Rt @ draw.rest[:3], Rt @ draw.rest[3:]])
    out = np.empty_like(S)
    out[:, :3] = rest[:3] + (S[:, :3] - rest[:3]) @ run.base_force_gain.T
    out[:, 3:] = rest[3:] + run.base_moment_gain * (S[:, 3:] - rest[3:])
    tt = np.asarray(t, dtype=float) - float(t[0])
    out += run.base_bias + tt[:, None] * run.base_drift
    std = np.asarray(draw.config.base_noise_std)
    if rng is not None and std.any():
        out += rng.standard_normal(out.shape) * std
    return out


def invert_reality(reading: np.ndarray, pressure_reading: np.ndarray, t: np.ndarray,
                   draw: RealityDraw, run: RunReality) -> tuple[np.ndarray, np.ndarray]:
    """What an oracle calibration recovers: the inverse of :func:`base_sensor_reality`
    and :func:`pressure_reality` without their noise and sync lag (it cannot undo those).

    Parameters
    ----------
    reading : (N, 6) base reading, sensor frame; pressure_reading : (N, 3) [Pa]
    t : (N,) [s]; draw, run : the phantom's and the run's reality

    Returns
    -------
    base wrench (N, 6), base frame, and pressures (N, 3) [Pa], as the true sensors saw them
    """
    p = (np.asarray(pressure_reading, dtype=float) - run.pressure_offset) / draw.pressure_gain
    tt = np.asarray(t, dtype=float) - float(t[0])
    out = np.asarray(reading, dtype=float) - run.base_bias - tt[:, None] * run.base_drift
    Rt = draw.mount_rotation.T
    rest = np.concatenate([Rt @ draw.rest[:3], Rt @ draw.rest[3:]])
    S = np.empty_like(out)
    S[:, :3] = rest[:3] + np.linalg.solve(run.base_force_gain, (out[:, :3] - rest[:3]).T).T
    S[:, 3:] = rest[3:] + (out[:, 3:] - rest[3:]) / run.base_moment_gain
    R = draw.mount_rotation
    W = np.concatenate([S[:, :3] @ R.T, S[:, 3:] @ R.T], axis=1)
    W[:, 2] -= p @ draw.line_force
    return W, p


def pressure_reality(pressures: np.ndarray, t: np.ndarray, draw: RealityDraw, run: RunReality,
                     rng: np.random.Generator | None) -> np.ndarray:
    """(N, 3) what the transmitters put out (before their datasheet model): the true
    pressures ``sync_lag`` earlier (held at the ends), times the channel gains, plus the
    run's offsets and the extra white noise."""
    p = np.asarray(pressures, dtype=float)
    tt = np.asarray(t, dtype=float)
    if run.sync_lag != 0.0:
        p = np.stack([np.interp(tt - run.sync_lag, tt, p[:, j]) for j in range(3)], axis=1)
    out = p * draw.pressure_gain + run.pressure_offset
    std = np.asarray(draw.config.pressure_noise_std)
    if rng is not None and std.any():
        out = out + rng.standard_normal(out.shape) * std
    return out


def apply_run_reality(robot: RobotConfig, draw: RealityDraw, seed: int, key: tuple[int, ...],
                      t: np.ndarray, base: np.ndarray, pressures: np.ndarray,
                      tip_frame: np.ndarray, tip_wrench: np.ndarray, noise: bool = True):
    """One run's sensor inputs under reality (the hook of :mod:`palpate.sim.runs`).

    Parameters
    ----------
    robot : the config the estimator is given (its tip geometry and gravity)
    draw : the phantom's reality; seed, key : the experiment seed and the run's seed key
    t : (N,) [s]; base : (N, 6) true base wrench; pressures : (N, 3) true pressures [Pa];
    tip_frame : (N, 3, 3) R(l_m); tip_wrench : (N, 6) true tip load (base frame)
    noise : False (ideal sensors): no extra bias, drift or noise

    Returns
    -------
    base_in (N, 6), tip_in (N, 6) the load the tip sensor sees (the contact load plus the
    weight beyond it), pressures_in (N, 3), and the run's draw as a dict (the manifest's)
    """
    run = draw_run_reality(draw.config, draw, seed, key)
    if not noise:
        run = replace(run, base_bias=np.zeros(6), base_drift=np.zeros(6))
    rng = run_noise_rng(seed, key) if noise else None
    base_in = base_sensor_reality(base, pressures, t, draw, run, rng)
    pres_in = pressure_reality(pressures, t, draw, run, rng)
    frame = np.where(np.isfinite(tip_frame), tip_frame, 0.0)
    tip_in = tip_wrench + distal_mass_load(robot, draw, frame)
    return base_in, tip_in, pres_in, run.to_dict()


def builtin_reality_names() -> tuple[str, ...]:
    """Names of the shipped presets: ``none`` and the ``reality-*.toml`` configs."""
    folder = builtin_config_path("stiff-flop").parent
    return ("none",) + tuple(sorted(p.stem.removeprefix("reality-") for p in folder.glob("reality-*.toml")))


def reality_from_dict(data: dict[str, Any], source: str = "<dict>") -> RealityConfig:
    """Validate a ``[reality]`` mapping; :class:`ConfigError` names ``source`` and the key."""
    try:
        return RealityConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation(err, source)) from None


def load_reality(name_or_path: str | Path | RealityConfig | None) -> RealityConfig:
    """A ``[reality]`` table: ``none``, a built-in preset (``tmtdyn``) or a TOML file whose
    ``[reality]`` table it reads.

    Raises
    ------
    ConfigError
        An unknown name, a missing file, a file without a ``[reality]`` table, or a bad
        key (named with the file).
    """
    if isinstance(name_or_path, RealityConfig):
        return name_or_path
    if name_or_path is None or str(name_or_path) == "none":
        return REALITY_NONE
    s = str(name_or_path)
    if not s.endswith(".toml") and "/" not in s:
        names = builtin_reality_names()
        if s not in names:
            raise ConfigError(f"--reality: unknown preset {s!r}; the presets are "
                              f"{', '.join(names)}, or give a TOML file with a [reality] table")
        path: str | Path = builtin_config_path(f"reality-{s}", "reality", "reality-*.toml")
    else:
        path = s
    data, p = read_config_toml(path, "reality")
    if "reality" not in data or not isinstance(data["reality"], dict):
        raise ConfigError(f"{p}: no [reality] table (docs/simulator.md §7)")
    extra = sorted(set(data) - {"reality"})
    if extra:
        raise ConfigError(f"{p}: unknown table(s) {', '.join(extra)}; a reality file holds only [reality]")
    return reality_from_dict(data["reality"], f"{p} [reality]")
