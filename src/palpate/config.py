"""Robot configuration: the appendage geometry, materials, rigid parts and gravity.

A robot file is TOML with the tables ``[module]``, ``[chambers]`` (optional),
``[base]`` and ``[tip]`` (optional) and ``[environment]`` (required). SI units,
angles in degrees; see ``docs/conventions.md`` and docs/model.md §10 for the defaults
of the STIFF-FLOP set-up. Everything is validated when it is built, and every
error names the file (when there is one) and the key.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

__all__ = [
    "ConfigError",
    "ModuleConfig",
    "ChambersConfig",
    "BaseConfig",
    "TipConfig",
    "EnvironmentConfig",
    "NoiseConfig",
    "UncalibratedTrackerError",
    "RobotConfig",
    "MountConfig",
    "PressureConfig",
    "BiasConfig",
    "TrackerConfig",
    "TrackerRegistration",
    "is_rotation",
    "StrictModel",
    "format_validation",
    "load_robot",
    "builtin_robot_path",
]

_CONFIG_DIR = Path(__file__).parent / "configs"


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the file and key."""


class _KeyProblem(ValueError):
    """A cross-field check that failed; ``key`` names the offending key.

    ``key`` is relative to the table whose validator raised it (``"braid_angle"`` in
    ``[chambers]``) or dotted from the top level (``"chambers.offset"``), so the
    message can point at the key rather than at the table.
    """

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


class StrictModel(BaseModel):
    """The one base of every config model (robot, phantom, imaging settings).

    Unknown keys are errors (a misspelt key must not fall back to a default), models
    are frozen, and ``inf`` / ``nan`` are refused: for a length or a modulus they are a
    typo, not a value. Report its :class:`~pydantic.ValidationError` with
    :func:`format_validation`.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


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
# ---- set-up tables of a real rig (docs/file-formats.md); the defaults change nothing
_IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


def is_rotation(m, tol: float = 1e-6) -> bool:
    """True when ``m`` (3, 3) is a proper rotation to ``tol``."""
    a = np.asarray(m, dtype=float)
    return a.shape == (3, 3) and np.allclose(a.T @ a, np.eye(3), atol=tol) and abs(np.linalg.det(a) - 1) < tol


def _check_rotation(key: str, m: Mat3) -> None:
    if not is_rotation(m):
        a = np.asarray(m, dtype=float)
        raise _KeyProblem(key, f"{key} must be a rotation matrix (orthonormal, det +1, to 1e-6); got "
                               f"|R^T R - I| = {np.abs(a.T @ a - np.eye(3)).max():.3g}, det = {np.linalg.det(a):.6g}")


class MountConfig(_Strict):
    """``[mount]``: the base F/T sensor on the rig, and the tip F/T sensor's frame and cap.

    A base reading ``(f_s, tau_s)`` in the sensor's own frame becomes the model's base reading
    ``F_b = s_f R K f_s``, ``M_b = s_m R tau_s + offset × F_b`` (base frame, about the backbone's
    base point). ``rotation`` R: sensor frame → base frame, row-major. ``force_gain`` K (3, 3):
    a full gain and cross-talk matrix of the force channels, identity by default.
    ``tip_rotation``: the tip F/T sensor's frame → the tip frame (axes of R(l_m)), row-major.

    ``tip_mass_beyond`` [kg] and ``tip_com`` (3,) [m, tip-frame axes, from the tip sensor's
    origin]: what hangs beyond the tip sensor (its own cap), whose weight the sensor reads in
    free air; the reference force has that weight removed (docs/validation.md).
    """

    rotation: Mat3 = _IDENTITY
    offset: Vec3 = (0.0, 0.0, 0.0)
    force_scale: float = Field(1.0, gt=0)
    moment_scale: float = Field(1.0, gt=0)
    force_gain: Mat3 = _IDENTITY
    tip_rotation: Mat3 = _IDENTITY
    tip_mass_beyond: float = Field(0.0, ge=0)
    tip_com: Vec3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _check(self) -> MountConfig:
        _check_rotation("rotation", self.rotation)
        _check_rotation("tip_rotation", self.tip_rotation)
        k = np.asarray(self.force_gain, dtype=float)
        if not np.all(np.isfinite(k)) or abs(np.linalg.det(k)) < 1e-6:
            raise _KeyProblem("force_gain", "force_gain must be an invertible 3x3 matrix; got det "
                                            f"{np.linalg.det(k):.3g}")
        return self


class PressureConfig(_Strict):
    """``[pressure]``: recorded channels → chamber pairs.

    ``pairs[k]`` is the chamber pair (1–3) that channel ``p{k+1}`` drives; ``offsets`` [Pa]
    are subtracted from the channels before the map.
    """

    pairs: tuple[int, int, int] = (1, 2, 3)
    offsets: Vec3 = (0.0, 0.0, 0.0)

    @field_validator("pairs")
    @classmethod
    def _perm(cls, v):
        if sorted(v) != [1, 2, 3]:
            raise ValueError(f"must be a permutation of [1, 2, 3]; got {list(v)}")
        return v


class BiasConfig(_Strict):
    """``[bias]``: readings at rest that a biased sensor subtracted, added back to its channels.

    ``base``: [fx, fy, fz, mx, my, mz] in the base sensor's frame [N, N·m]; ``tip``: likewise
    in the tip sensor's frame.
    """

    base: tuple[float, float, float, float, float, float] = (0.0,) * 6
    tip: tuple[float, float, float, float, float, float] = (0.0,) * 6


class TrackerRegistration(_Strict):
    """One registration of a tracker: ``x_base = rotation @ x_tracker + offset``; the tracked
    tip sensor sits at ``tip_sensor_offset`` in the tip frame (axes of R(l_m)) from the module tip.
    ``tip_sensor_rotation``: tip tracker sensor frame → tip frame."""

    rotation: Mat3 = _IDENTITY
    offset: Vec3 = (0.0, 0.0, 0.0)
    tip_sensor_offset: Vec3 = (0.0, 0.0, 0.0)
    tip_sensor_rotation: Mat3 = _IDENTITY

    @model_validator(mode="after")
    def _check(self) -> TrackerRegistration:
        _check_rotation("rotation", self.rotation)
        _check_rotation("tip_sensor_rotation", self.tip_sensor_rotation)
        return self


class TrackerConfig(TrackerRegistration):
    """``[tracker]``: the rig's registration, used for every recording of the rig whatever its
    file name. ``[tracker.recordings.NAME]``: the registration of a remount (the tip tracker
    sensor moved between recordings); it is used only when asked for by name
    (``palpate validate --registration NAME``), never because a file is called NAME.

    ``calibrated = false`` marks a table that no calibration or measurement has filled in
    (identity): :meth:`registration` refuses it instead of scoring against it.
    """

    calibrated: bool = True
    recordings: dict[str, TrackerRegistration] = {}

    def registration(self, name: str | None = None) -> TrackerRegistration:
        """The rig's registration (``name`` None) or the remount ``name``.

        Raises
        ------
        KeyError
            ``name`` is not a ``[tracker.recordings.NAME]`` table (the message lists them).
        UncalibratedTrackerError
            The rig's table has ``calibrated = false``.
        """
        if name is not None:
            if name not in self.recordings:
                known = ", ".join(sorted(self.recordings)) or "none"
                raise KeyError(f"no tracker registration [tracker.recordings.{name}]; the config has: {known}")
            return self.recordings[name]
        if not self.calibrated:
            raise UncalibratedTrackerError(
                "the tracker of this config was never calibrated ([tracker] calibrated = false): run palpate "
                "calibrate on a recording with tracker columns, or give --registration NAME of a remount")
        return TrackerRegistration(rotation=self.rotation, offset=self.offset,
                                   tip_sensor_offset=self.tip_sensor_offset,
                                   tip_sensor_rotation=self.tip_sensor_rotation)


class UncalibratedTrackerError(ConfigError):
    """A tracker registration was asked for from a config that has none."""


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


#: the table that marks a shipped config as one of its kind (for the list in an error)
_KIND_TABLE = {"robot": "module", "phantom": "scenarios", "study": "area"}


def builtin_names(kind: str = "robot", pattern: str = "*.toml") -> list[str]:
    """Names of the configs of this kind shipped with the package (sorted)."""
    table = _KIND_TABLE.get(kind)
    names = []
    for q in sorted(_CONFIG_DIR.glob(pattern)):
        if table is not None:
            try:
                if table not in tomllib.loads(q.read_text(encoding="utf-8")):
                    continue
            except (OSError, tomllib.TOMLDecodeError):
                continue
        names.append(q.stem)
    return names


def builtin_config_path(name: str, kind: str = "robot", pattern: str = "*.toml") -> Path:
    """Path of a config shipped with the package; ``kind`` and ``pattern`` name the family."""
    p = _CONFIG_DIR / f"{name}.toml"
    if not p.exists():
        avail = ", ".join(builtin_names(kind, pattern))
        raise ConfigError(f"no built-in {kind} named {name!r}; available: {avail}")
    return p


def builtin_robot_path(name: str = "stiff-flop") -> Path:
    """Path of a robot config shipped with the package (``stiff-flop``)."""
    return builtin_config_path(name, "robot")


def read_config_toml(path: str | Path, kind: str) -> tuple[dict[str, Any], Path]:
    """Parse a config TOML file, or a built-in one given by name; errors name the file.

    Returns the parsed mapping and the path it came from.
    """
    p = Path(path)
    if not p.exists() and p.suffix == "" and (_CONFIG_DIR / f"{p.name}.toml").exists():
        p = _CONFIG_DIR / f"{p.name}.toml"
    if not p.exists():
        hint = ""
        if p.suffix == "" and p.parent == Path("."):  # a name, not a path: perhaps a mistyped built-in
            names = builtin_names(kind)
            close = difflib.get_close_matches(p.name, names, n=1)
            hint = (f" and no built-in {kind} of that name" + (f" (did you mean {close[0]!r}?)" if close else "")
                    + f"; built-in {kind}s: {', '.join(names)}")
        raise ConfigError(f"{path}: {kind} config file not found{hint}")
    if p.is_dir():
        raise ConfigError(f"{p}: is a directory, expected a {kind} config (.toml) file")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8")), p
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{p}: not valid TOML: {err}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file, expected a {kind} config (.toml)") from None
    except OSError as err:
        raise ConfigError(f"{p}: cannot read {kind} config: {err.strerror}") from None


_KEY_PREFIX = re.compile(r"^([A-Za-z_][A-Za-z0-9_.]*): (.*)$", re.DOTALL)


def format_validation(err: ValidationError, source: str) -> str:
    """One line per problem, ``SOURCE: [table.key] message``, for every config model.

    A validator names the key it is about by raising :class:`_KeyProblem`, or by
    starting its message with ``key: ``.
    """
    lines = []
    for e in err.errors():
        loc = [str(x) for x in e["loc"]]
        msg = e["msg"].removeprefix("Value error, ")
        problem = (e.get("ctx") or {}).get("error")
        prefixed = _KEY_PREFIX.match(msg) if e["type"] == "value_error" else None
        if isinstance(problem, _KeyProblem):
            loc.append(problem.key)
        elif prefixed:
            loc.append(prefixed.group(1))
            msg = prefixed.group(2)
        elif e["type"] not in ("missing", "extra_forbidden") and not isinstance(
            e.get("input"), (dict, list, tuple)
        ):
            msg += f" (got {e['input']!r})"  # show the offending value itself
        key = ".".join(loc) or "(top level)"
        lines.append(f"{source}: [{key}] {msg}")
    return "\n".join(lines)


def robot_from_dict(data: dict[str, Any], source: str = "<dict>") -> RobotConfig:
    """Validate a parsed TOML mapping; raise :class:`ConfigError` naming ``source`` and key."""
    try:
        return RobotConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation(err, source)) from None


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
    return robot_from_dict(data, str(p))
