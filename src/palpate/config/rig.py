"""The set-up tables of a real rig: ``[mount]``, ``[pressure]``, ``[bias]``, ``[tracker]``
(docs/file-formats.md). Their defaults change nothing: a robot file without them is the
ideal appendage of the twin."""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator, model_validator

from .base import ConfigError, StrictModel, _KeyProblem

__all__ = ["MountConfig", "PressureConfig", "BiasConfig", "TrackerRegistration", "TrackerConfig",
           "UncalibratedTrackerError", "FittedOn", "is_rotation", "Vec3", "Mat3"]

_Strict = StrictModel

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

    ``line_force`` (3,) [N/Pa]: what the pressure lines pull on the base sensor's force
    channels (sensor frame, raw) per pascal of the summed raw channel pressures ``p1 + p2 + p3``;
    subtracted from the raw force before the map above (``palpate calibrate --gain-fit deming``
    measures it in free air, docs/control.md §7.3). Zero by default.
    """

    rotation: Mat3 = _IDENTITY
    offset: Vec3 = (0.0, 0.0, 0.0)
    force_scale: float = Field(1.0, gt=0)
    moment_scale: float = Field(1.0, gt=0)
    force_gain: Mat3 = _IDENTITY
    tip_rotation: Mat3 = _IDENTITY
    tip_mass_beyond: float = Field(0.0, ge=0)
    tip_com: Vec3 = (0.0, 0.0, 0.0)
    line_force: Vec3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _check(self) -> MountConfig:
        if not np.all(np.isfinite(np.asarray(self.line_force, dtype=float))):
            raise _KeyProblem("line_force", f"line_force must be finite [N/Pa]; got {list(self.line_force)}")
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


class FittedOn(_Strict):
    """``[fitted_on]``: the recordings a calibrated config was fitted on (``palpate
    calibrate`` writes it), so that a validation on one of them is known to be in-sample.

    ``files`` are the recordings' file names, ``sha256`` their contents' SHA-256 (hex), in
    the same order; a recording is one of them when its digest matches (its name alone
    when the digests are absent).
    """

    files: tuple[str, ...]
    sha256: tuple[str, ...] = ()

    @model_validator(mode="after")
    def _check(self) -> FittedOn:
        if self.sha256 and len(self.sha256) != len(self.files):
            raise _KeyProblem("sha256", f"sha256: one digest per file; got {len(self.sha256)} for "
                                        f"{len(self.files)} files")
        for d in self.sha256:
            if len(d) != 64 or any(c not in "0123456789abcdef" for c in d):
                raise _KeyProblem("sha256", f"sha256: {d!r} is not a SHA-256 digest (64 lower-case hex digits)")
        return self

    def holds(self, name: str, sha256: str | None) -> bool:
        """True when the recording (file name, content digest or None) is one of these."""
        if self.sha256 and sha256 is not None:
            return sha256 in self.sha256
        return name in self.files
