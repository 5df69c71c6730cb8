"""Robot configuration: the appendage geometry, materials, rigid parts and gravity.

A robot file is TOML with the tables ``[module]``, ``[chambers]`` (optional),
``[base]`` and ``[tip]`` (optional) and ``[environment]`` (required). SI units,
angles in degrees; see ``docs/conventions.md`` and docs/model.md §10 for the defaults
of the STIFF-FLOP set-up. Everything is validated when it is built, and every
error names the file (when there is one) and the key.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, field_validator, model_validator

from .base import ConfigError, StrictModel, _KeyProblem, read_config_toml, validate_config
from .pump import PumpConfig
from .rig import BiasConfig, MountConfig, PressureConfig, TrackerConfig

__all__ = ["ModuleConfig", "ChambersConfig", "BaseConfig", "TipConfig", "EnvironmentConfig",
           "NoiseConfig", "RobotConfig", "chamber_angles", "robot_from_dict", "load_robot",
           "check_modulus", "MAX_WEIGHT_STRAIN"]

_Strict = StrictModel


class ModuleConfig(_Strict):
    """``[module]``: the silicone body (docs/model.md §3–§6)."""

    length: float = Field(gt=0, description="l_m [m]")
    outer_radius: float = Field(gt=0, description="r_m2 [m]")
    inner_radius: float = Field(0.0, ge=0, description="r_m1 [m]")
    cap_length: float = Field(0.0, ge=0, description="l_c [m]")
    youngs_modulus: float = Field(gt=0, description="E [Pa]")
    shear_modulus: float | None = Field(None, gt=0, description="G [Pa], default E/3")
    density: float = Field(0.0, ge=0, description="sigma_m [kg/m^3]")
    hyperelastic: bool = True
    stiffening: float = Field(0.0, ge=0, description="beta: E*, G* times 1 + beta (lambda-1)^2; 0 = docs/model.md §4")

    @model_validator(mode="after")
    def _check(self) -> ModuleConfig:
        if self.inner_radius >= self.outer_radius:
            raise _KeyProblem(
                "inner_radius",
                f"inner_radius ({self.inner_radius} m) must be smaller than "
                f"outer_radius ({self.outer_radius} m)",
            )
        if 2 * self.cap_length >= self.length:
            raise _KeyProblem(
                "cap_length",
                f"cap_length ({self.cap_length} m): two caps must be shorter than "
                f"length ({self.length} m)",
            )
        return self

    @property
    def G(self) -> float:
        return self.shear_modulus if self.shear_modulus is not None else self.youngs_modulus / 3.0


class ChambersConfig(_Strict):
    """``[chambers]``: three pairs of hydraulic chambers (docs/model.md §3, paper Eq. 4)."""

    radius: float = Field(gt=0, description="r_p [m]")
    offset: float = Field(gt=0, description="r_o [m]")
    pair_half_angle: float = Field(ge=0, lt=60, description="phi_o [deg]")
    braid_angle: float | None = Field(None, description="gamma [deg] from the backbone axis")
    fluid_density: float = Field(1000.0, ge=0, description="sigma_p [kg/m^3]")
    layout_angle: float = Field(0.0, ge=-180, le=180, description="turn of the chamber layout about d3 [deg]")

    @model_validator(mode="after")
    def _check(self) -> ChambersConfig:
        if self.braid_angle is not None and not (0.0 < self.braid_angle <= 90.0):
            raise _KeyProblem(
                "braid_angle",
                f"braid_angle ({self.braid_angle} deg) must be in (0, 90]: at 0 deg the "
                "braid is locked at rest (lambda = 1/cos(gamma) = 1)",
            )
        return self


class BaseConfig(_Strict):
    """``[base]``: rigid connector from the base sensor origin to the module (docs/model.md §7)."""

    length: float = Field(0.0, ge=0, description="l_b [m]")
    mass: float = Field(0.0, ge=0, description="m_b [kg]")


class TipConfig(_Strict):
    """``[tip]``: rigid tip body from the module tip to the contact point (docs/model.md §7)."""

    length: float = Field(0.0, ge=0, description="l_t [m]")
    mass: float = Field(0.0, ge=0, description="m_t [kg]")
    com_offset: float | None = Field(None, ge=0, description="l_com [m], default length/2")
    sensor_offset: float = Field(0.0, ge=0, description="l_s [m]")
    sphere_radius: float = Field(0.0, ge=0, description="[m]")

    @property
    def l_com(self) -> float:
        return self.com_offset if self.com_offset is not None else self.length / 2.0


class EnvironmentConfig(_Strict):
    """``[environment]``: gravity as a vector in the base frame [m/s^2]. Required."""

    gravity: tuple[float, float, float]


_NOISE_LENGTHS = {"base_std": 6, "base_bias_std": 6, "pressure_std": 3, "pressure_bias_std": 3}


class NoiseConfig(_Strict):
    """``[noise]`` (optional): standard deviations of the estimator's input errors
    (:mod:`palpate.noise`, docs/uncertainty.md).

    Attributes
    ----------
    base_std : (6,) white noise of [F_bx, F_by, F_bz (N), M_bx, M_by, M_bz (N·m)]
    pressure_std : (3,) white noise of p1, p2, p3 [Pa]
    base_bias_std : (6,) per-recording offset of the base reading, default 0
    pressure_bias_std : (3,) per-recording offset of the pressures [Pa], default 0
    base_cov : (6, 6) full white-noise covariance of the base reading [N², N²·m, N²·m²],
        optional; its diagonal must equal ``base_std``²
    model_position_cov : (3, 3) model error of the contact point [m²], base frame, optional
    model_tip_force_cov : (3, 3) model error of the tip force [N²], base frame, optional.
        Both are what the input noise does not explain: the covariance of a calibration's
        cross-validated residuals (docs/validation.md), added to the propagated covariance
    """

    base_std: tuple[float, float, float, float, float, float]
    pressure_std: tuple[float, float, float]
    base_bias_std: tuple[float, float, float, float, float, float] = (0.0,) * 6
    pressure_bias_std: tuple[float, float, float] = (0.0,) * 3
    base_cov: tuple[tuple[float, float, float, float, float, float], ...] | None = None
    model_position_cov: tuple[tuple[float, float, float], ...] | None = None
    model_tip_force_cov: tuple[tuple[float, float, float], ...] | None = None

    @field_validator(*_NOISE_LENGTHS, mode="before")
    @classmethod
    def _length(cls, v, info):
        want = _NOISE_LENGTHS[info.field_name]
        if isinstance(v, (list, tuple)) and len(v) != want:
            raise ValueError(f"expected {want} values, got {len(v)}")
        return v

    @model_validator(mode="after")
    def _check(self) -> NoiseConfig:
        for key in ("base_std", "pressure_std", "base_bias_std", "pressure_bias_std"):
            v = getattr(self, key)
            if any(x < 0 for x in v):
                raise ValueError(f"{key}: standard deviations cannot be negative (got {list(v)})")
        if self.base_cov is not None:
            c = np.asarray(self.base_cov, dtype=float)
            if c.shape != (6, 6):
                raise ValueError(f"base_cov: expected 6 rows of 6 values, got shape {c.shape}")
            if not np.allclose(c, c.T, rtol=1e-9, atol=0.0):
                raise ValueError("base_cov: the covariance must be symmetric")
            s2 = np.square(self.base_std)
            if not np.allclose(np.diag(c), s2, rtol=1e-6, atol=0.0):
                raise ValueError(f"base_cov: its diagonal {np.diag(c).tolist()} must equal "
                                 f"base_std squared {s2.tolist()}")
            if np.linalg.eigvalsh(c).min() < -1e-12 * max(float(s2.max()), 1e-300):
                raise ValueError("base_cov: the covariance must be positive semi-definite")
        for key in ("model_position_cov", "model_tip_force_cov"):
            v = getattr(self, key)
            if v is None:
                continue
            c = np.asarray(v, dtype=float)
            if c.shape != (3, 3):
                raise ValueError(f"{key}: expected 3 rows of 3 values, got shape {c.shape}")
            if not np.allclose(c, c.T, rtol=1e-9, atol=1e-300) or np.linalg.eigvalsh(c).min() < -1e-12 * max(
                    float(np.abs(c).max()), 1e-300):
                raise ValueError(f"{key}: must be a symmetric positive semi-definite covariance")
        return self

    def model_covariance(self) -> np.ndarray:
        """(9, 9) model-error covariance of the outputs [c, F_t, M_t] (zero where not given)."""
        S = np.zeros((9, 9))
        if self.model_position_cov is not None:
            S[:3, :3] = np.asarray(self.model_position_cov, dtype=float)
        if self.model_tip_force_cov is not None:
            S[3:6, 3:6] = np.asarray(self.model_tip_force_cov, dtype=float)
        return S

    def white_covariance(self) -> np.ndarray:
        """(9, 9) covariance of the per-sample (white) input noise."""
        S = np.zeros((9, 9))
        if self.base_cov is not None:
            S[:6, :6] = np.asarray(self.base_cov, dtype=float)
        else:
            S[:6, :6] = np.diag(np.square(self.base_std))
        S[6:, 6:] = np.diag(np.square(self.pressure_std))
        return S

    def bias_covariance(self) -> np.ndarray:
        """(9, 9) covariance of the per-recording offsets (diagonal)."""
        return np.diag(np.square(np.concatenate([self.base_bias_std, self.pressure_bias_std])))

    def covariance(self, include_bias: bool = True) -> np.ndarray:
        """(9, 9) input covariance: white noise plus, by default, the offsets."""
        S = self.white_covariance()
        return S + self.bias_covariance() if include_bias else S
class RobotConfig(_Strict):
    """A whole appendage. Build it with :func:`load_robot` or from a dict.

    Physical consistency (chambers inside the section and not overlapping, positive
    material area, braid not locked at rest) is checked here, naming the key.
    """

    module: ModuleConfig
    chambers: ChambersConfig | None = None
    base: BaseConfig = BaseConfig()
    tip: TipConfig = TipConfig()
    environment: EnvironmentConfig
    noise: NoiseConfig | None = None
    # set-up of a real rig (docs/file-formats.md); the defaults change nothing
    mount: MountConfig = MountConfig()
    pressure: PressureConfig = PressureConfig()
    bias: BiasConfig = BiasConfig()
    tracker: TrackerConfig | None = None
    # the pressure supply (config/pump.py); None: PumpConfig()'s defaults where one is needed
    pump: PumpConfig | None = None

    @model_validator(mode="after")
    def _check(self) -> RobotConfig:
        ch, mod = self.chambers, self.module
        if ch is not None:
            if ch.offset + ch.radius > mod.outer_radius:
                raise _KeyProblem(
                    "chambers.offset",
                    f"chambers.offset + chambers.radius ({ch.offset + ch.radius:.6g} m) "
                    f"exceeds module.outer_radius ({mod.outer_radius} m): chambers do not "
                    "fit in the section",
                )
            if ch.offset - ch.radius < mod.inner_radius:
                raise _KeyProblem(
                    "chambers.offset",
                    f"chambers.offset - chambers.radius ({ch.offset - ch.radius:.6g} m) is "
                    f"inside module.inner_radius ({mod.inner_radius} m): chambers cut the lumen",
                )
            psi = chamber_angles(ch.pair_half_angle, ch.layout_angle)
            pts = np.stack([np.cos(psi), np.sin(psi)], axis=1) * ch.offset
            d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
            d[np.diag_indices(6)] = np.inf
            if d.min() < 2 * ch.radius:
                raise _KeyProblem(
                    "chambers.pair_half_angle",
                    f"chambers.pair_half_angle ({ch.pair_half_angle} deg): neighbouring "
                    f"chambers overlap (centre distance {d.min():.6g} m < 2*radius)",
                )
            a_m = math.pi * (mod.outer_radius**2 - mod.inner_radius**2) - 6 * math.pi * ch.radius**2
            if a_m <= 0:
                raise _KeyProblem("chambers.radius", "chambers.radius: the chambers leave no material area")
        if self.tip.l_com > self.tip.length and self.tip.length > 0:
            raise _KeyProblem(
                "tip.com_offset",
                f"tip.com_offset ({self.tip.l_com} m) lies beyond tip.length ({self.tip.length} m)",
            )
        return self

    @property
    def straight_length(self) -> float:
        """Sensor origin to contact point with the backbone straight [m]."""
        return self.base.length + self.module.length + self.tip.length

    @property
    def total_mass(self) -> float:
        """Connector + silicone + chamber liquid + tip body [kg] (docs/model.md §6–§7)."""
        mod, ch = self.module, self.chambers
        a_full = math.pi * (mod.outer_radius**2 - mod.inner_radius**2)
        if ch is None:
            body = mod.density * a_full * mod.length
        else:
            a_p0 = math.pi * ch.radius**2
            l_ch = mod.length - 2 * mod.cap_length
            body = (mod.density * (a_full - 6 * a_p0) + ch.fluid_density * 6 * a_p0) * l_ch
            body += mod.density * a_full * 2 * mod.cap_length
        return self.base.mass + body + self.tip.mass


def chamber_angles(pair_half_angle_deg: float, layout_angle_deg: float = 0.0) -> np.ndarray:
    """Directions psi_i (6,) [rad] of the chambers in the section (docs/model.md §3, paper Eq. 4),
    the whole layout turned by ``layout_angle_deg`` about d3 (0: pair 1 straddles +y)."""
    phi = math.radians(pair_half_angle_deg)
    j = np.repeat(np.arange(3), 2)
    sign = np.tile([-1.0, 1.0], 3)
    psi = math.pi / 2 - 2 * j * math.pi / 3 + sign * phi
    if layout_angle_deg != 0.0:
        psi = psi + math.radians(layout_angle_deg)
    return psi


def robot_from_dict(data: dict[str, Any], source: str = "<dict>") -> RobotConfig:
    """Validate a parsed TOML mapping; raise :class:`ConfigError` naming ``source`` and key."""
    return validate_config(RobotConfig, data, source)


def load_robot(path: str | Path = "stiff-flop") -> RobotConfig:
    """Load and validate a robot TOML file.

    Parameters
    ----------
    path
        A file path, or the name of a built-in config (``"stiff-flop"``).

    Raises
    ------
    ConfigError
        Missing file, TOML syntax error, or a key that is missing or out of range;
        the message names the file and the key.
    """
    data, p = read_config_toml(path, "robot")
    robot = robot_from_dict(data, str(p))
    check_modulus(robot, str(p))
    return robot


#: a module that its own weight would stretch by more than this is not a probe (a modulus
#: in kPa written as Pa stretches it by some 1000 %)
MAX_WEIGHT_STRAIN = 0.5


def check_modulus(robot: RobotConfig, source: str = "<config>") -> None:
    """Refuse a Young's modulus the module could not stand up with (plausibility).

    The axial strain of the hanging module under its own weight and the tip's,
    m g / (E A_m) (docs/model.md §4, §6), must stay below :data:`MAX_WEIGHT_STRAIN`.

    Raises
    ------
    ConfigError
        Naming ``source`` and ``[module.youngs_modulus]``.
    """
    mod, ch = robot.module, robot.chambers
    area = math.pi * (mod.outer_radius**2 - mod.inner_radius**2)
    if ch is not None:
        area -= 6 * math.pi * ch.radius**2
    weight = robot.total_mass * float(np.linalg.norm(robot.environment.gravity))
    strain = weight / (mod.youngs_modulus * area)
    if strain > MAX_WEIGHT_STRAIN:
        raise ConfigError(
            f"{source}: [module.youngs_modulus] {mod.youngs_modulus:g} Pa is implausibly soft: the "
            f"module's own weight and the tip's ({weight:.3g} N) would stretch it by {100 * strain:.0f} %, "
            f"beyond what the model holds. A modulus in kPa written as Pa? ({mod.youngs_modulus:g} kPa "
            f"is youngs_modulus = {mod.youngs_modulus:g}e3)")
