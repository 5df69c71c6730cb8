"""A rig's raw channels → the model's inputs and measurements, by a config's set-up tables.

Pure numpy (no numba, no files). Used by ``estimate``/``validate`` before the rod core and
by the calibration residuals, so that a fitted set-up means the same thing everywhere.
"""

from __future__ import annotations

import numpy as np

from ..config import RobotConfig, TrackerRegistration

__all__ = ["raw_to_model", "setup_tables", "pair_pressures",
           "base_reading", "tip_reading", "tracked_tip", "model_tracker_point",
           "rotation_from_vector", "vector_from_rotation", "rotation_angle_deg", "registration_of",
           "tip_cap_weight"]


def raw_to_model(robot: RobotConfig, base_raw: np.ndarray, pressures_raw: np.ndarray):
    """A run's raw channels → (base reading, pair pressures) the rod core takes, by the config's
    set-up tables ``[bias]``, ``[mount]``, ``[pressure]`` (docs/file-formats.md); a config
    without them passes the channels through untouched. ``mount.line_force`` makes the base
    reading depend on the raw pressures (N, 3) [Pa] too: the lines' pull is taken off first."""
    base, pressure = setup_tables(robot)
    if base:
        line = np.asarray(robot.mount.line_force, dtype=float)
        if line.any():  # the lines' pull on the raw force channels, by the raw pressures (mount.line_force)
            base_raw = np.array(base_raw, dtype=float)
            base_raw[..., :3] -= np.sum(np.asarray(pressures_raw, dtype=float), axis=-1)[..., None] * line
        base_raw = base_reading(robot, base_raw)
    if pressure:
        pressures_raw = pair_pressures(robot, pressures_raw)
    return base_raw, pressures_raw


def setup_tables(robot: RobotConfig) -> tuple[bool, bool]:
    """Whether :func:`raw_to_model` maps (the base channels, the pressure channels) of
    ``robot``: False for a config without set-up tables (the twin's, the paper's)."""
    from ..config import BiasConfig, MountConfig, PressureConfig

    return (robot.mount != MountConfig() or robot.bias.base != BiasConfig().base,
            robot.pressure != PressureConfig())


def pair_pressures(robot: RobotConfig, raw) -> np.ndarray:
    """Chamber-pair gauge pressures (N, 3) [Pa] from raw channels p1..p3 (N, 3)
    (``[pressure]``: offsets subtracted, then channel k → pair ``pairs[k]``)."""
    q = np.asarray(raw, dtype=float) - np.asarray(robot.pressure.offsets)
    out = np.empty_like(q)
    for k, pair in enumerate(robot.pressure.pairs):
        out[..., pair - 1] = q[..., k]
    return out


def base_reading(robot: RobotConfig, raw) -> np.ndarray:
    """Base reading (N, 6) [N, N·m] in the base frame about the backbone's base point from the
    raw base F/T channels (N, 6) in the sensor frame (``[bias]`` then ``[mount]``)."""
    m = robot.mount
    w = np.asarray(raw, dtype=float) + np.asarray(robot.bias.base)
    RK = np.asarray(m.rotation) @ np.asarray(m.force_gain)
    R = np.asarray(m.rotation)
    F = m.force_scale * w[..., :3] @ RK.T
    M = m.moment_scale * w[..., 3:] @ R.T + np.cross(np.asarray(m.offset), F)
    return np.concatenate([F, M], axis=-1)


def tip_reading(robot: RobotConfig, raw, tip_frame=None) -> np.ndarray:
    """Tip-sensor reading (N, 6) in the model's tip-sensor frame (axes of R(l_m), about its
    origin, docs/model.md §7) from the raw tip F/T channels (N, 6) (``[bias]``, ``mount.tip_rotation``),
    with the weight of the cap beyond the sensor (``mount.tip_mass_beyond`` at ``mount.tip_com``)
    removed: what the contact alone puts on the sensor.

    ``tip_frame`` (N, 3, 3) R(l_m) in the base frame orients gravity; it is needed when the
    config has a cap mass (ValueError otherwise).
    """
    w = np.asarray(raw, dtype=float) + np.asarray(robot.bias.tip)
    R = np.asarray(robot.mount.tip_rotation)
    out = np.concatenate([w[..., :3] @ R.T, w[..., 3:] @ R.T], axis=-1)
    if robot.mount.tip_mass_beyond > 0:
        if tip_frame is None:
            raise ValueError("tip_reading: the config has a cap beyond the tip sensor (mount.tip_mass_beyond); "
                             "its weight needs the tip frame")
        out = out - tip_cap_weight(robot, tip_frame)
    return out


def tip_cap_weight(robot: RobotConfig, tip_frame) -> np.ndarray:
    """What the cap beyond the tip sensor puts on it by its weight (N, 6): force and moment about
    the sensor origin in tip-frame axes [N, N·m], for tip frames R(l_m) (N, 3, 3) in the base frame."""
    m = robot.mount
    g = np.asarray(robot.environment.gravity, dtype=float)
    f = m.tip_mass_beyond * np.einsum("...ji,j->...i", np.asarray(tip_frame, dtype=float), g)  # R^T m g
    tau = np.cross(np.asarray(m.tip_com), f)
    return np.concatenate([f, tau], axis=-1)


def registration_of(robot: RobotConfig, name: str | None = None) -> TrackerRegistration:
    """The tracker registration of the rig (``name`` None) or of the remount ``name``.

    Raises :class:`palpate.config.UncalibratedTrackerError` when the config has no
    ``[tracker]`` table or one marked ``calibrated = false``, KeyError for an unknown remount.
    """
    from ..config import UncalibratedTrackerError

    if robot.tracker is None:
        raise UncalibratedTrackerError(
            "the robot config has no [tracker] table: its tracker was never calibrated, so tracked positions "
            "cannot be compared (run palpate calibrate on a recording with tracker columns)")
    return robot.tracker.registration(name)


def tracked_tip(reg: TrackerRegistration, position, quaternion=None):
    """Tracked tip sensor in the base frame: position (N, 3) [m] and, given quaternions
    (N, 4, scalar first), the tip frame (N, 3, 3) it implies (``tip_sensor_rotation`` removed)."""
    from ..io.recording import quaternion_to_matrix

    R = np.asarray(reg.rotation)
    x = np.asarray(position, dtype=float) @ R.T + np.asarray(reg.offset)
    if quaternion is None:
        return x, None
    Q = quaternion_to_matrix(quaternion)
    frame = R @ Q @ np.asarray(reg.tip_sensor_rotation).T
    return x, frame


def model_tracker_point(robot: RobotConfig, reg: TrackerRegistration, contact, tip_frame) -> np.ndarray:
    """Where the model puts the tip tracker sensor (N, 3) [m], base frame:
    ``rho(l_m) + R(l_m) @ tip_sensor_offset`` with ``rho(l_m) = c - l_t d3`` (docs/model.md §7)."""
    c = np.asarray(contact, dtype=float)
    R = np.asarray(tip_frame, dtype=float)
    rho = c - robot.tip.length * R[..., :, 2]
    return rho + np.einsum("...ij,j->...i", R, np.asarray(reg.tip_sensor_offset))


def rotation_from_vector(v) -> np.ndarray:
    """Rotation matrix (3, 3) of a rotation vector ``v`` (3,) [rad] (Rodrigues)."""
    v = np.asarray(v, dtype=float)
    th = float(np.linalg.norm(v))
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    if th < 1e-12:
        return np.eye(3) + K
    K = K / th
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def vector_from_rotation(R) -> np.ndarray:
    """Rotation vector (3,) [rad] of a rotation matrix (inverse of :func:`rotation_from_vector`)."""
    R = np.asarray(R, dtype=float)
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    th = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-9:
        return w / 2
    if th > np.pi - 1e-2:
        # near a half turn the skew part vanishes: take the axis from the symmetric part
        B = ((R + R.T) / 2 - c * np.eye(3)) / (1 - c)  # = a a^T
        k = int(np.argmax(np.diag(B)))
        axis = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
        if axis @ w < 0:
            axis = -axis
        axis /= np.linalg.norm(axis)
        return axis * th
    return w * th / (2 * np.sin(th))


def rotation_angle_deg(Ra, Rb) -> np.ndarray:
    """Angle (N,) [deg] of the rotation between frames Ra and Rb (N, 3, 3)."""
    D = np.einsum("...ji,...jk->...ik", np.asarray(Ra), np.asarray(Rb))
    c = np.clip((np.trace(D, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    return np.degrees(np.arccos(c))
