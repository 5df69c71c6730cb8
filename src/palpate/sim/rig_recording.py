"""A twin calibration recording: the rig of :mod:`palpate.sim.reality` recorded like TMTDyn's Load1.

The real calibration recordings (``../shared/data/tmtdyn``, docs/validation.md) carry the
base F/T sensor, a tip F/T sensor (Nano17, its own frame) and an electromagnetic tracker on
the tip (position and orientation, tracker frame): a rest segment at zero pressure,
pressure steps of one or two chamber pairs held for seconds (free air) and four pushes on
the tip while bent. This module makes the same recording on the twin under a drawn
``[reality]`` (docs/simulator.md §7.6), so that ``palpate calibrate`` can be checked against
a known truth: quasi-static samples of the *true* appendage (the shooting solve,
docs/model.md §5) under a schedule of pressures and tip pushes; the base sensor through
:func:`~palpate.sim.reality.base_sensor_reality` and the Mini40 model; the tip sensor
reading the contact load plus the weight beyond it, turned by its mount; the tracker
through a drawn registration. Every channel is tared over the first second at rest, as the
real recordings were (their README). Pure: returns a :class:`~palpate.io.recording.Recording`
and the :class:`RigTruth`; the app writes it (``palpate simulate-rig``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import RobotConfig
from ..io.recording import Recording
from ..rod import solve, tip_sensor_reading
from .phantom import SensorsConfig
from .reality import (
    RealityConfig,
    RealityDraw,
    RunReality,
    _rotation,
    base_sensor_reality,
    distal_mass_load,
    draw_reality,
    draw_run_reality,
    pressure_reality,
    run_noise_rng,
    true_robot,
)
from .sensors import ft_sensor, pressure_transmitter

__all__ = ["RigSchedule", "RigTruth", "LOAD1_SCHEDULE", "CALIBRATION_KEY", "TRACKER_NOISE",
           "rig_recording", "schedule_inputs"]

#: the run key of the calibration recording's run-to-run reality (RunSpec keys have 4 entries)
CALIBRATION_KEY = (0xCA11B,)
#: tracker white noise: position [m], orientation [deg] per axis. Position: Load1's tip sensor at
#: rest, t < 5.5 s (0.02-0.05 mm; measured), taken as 0.05 mm; orientation: 0.05 deg (measured
#: the same way, 0.02-0.06 deg)
TRACKER_NOISE = (5e-5, 0.05)


@dataclass(frozen=True)
class RigSchedule:
    """The recording's script, segment by segment (Load1's, docs/validation.md).

    ``segments``: (duration [s], pair pressures (3,) [Pa], push (3,) [N] or None): each
    segment holds its pressures (reached by a 0.5 s smoothstep from the last), and a push,
    base frame on the contact point, rises and falls as a half sine of ``push_time`` centred
    in its segment. ``sample_rate`` [Hz].
    """

    segments: tuple[tuple[float, tuple[float, float, float], tuple[float, float, float] | None], ...]
    sample_rate: float = 20.0
    ramp_time: float = 0.5
    push_time: float = 2.4


_K = 1e3
#: Load1's script: its timing read off the recording, one push per bent pose; its pressure
#: levels (75, 107, 72 kPa) times 0.65 to stay within the paper's scenario pressures (up to
#: 0.7 atm, 71 kPa) on the paper's module. The pushes (0.3-0.4 N, mostly up, 0.05-0.08 N
#: across) are the palpation contacts' size (0.17-0.43 N mean, docs/simulator.md §7.1), not
#: Load1's 0.5-0.85 N: on the paper's softer 50 mm module 0.5 N folds the bent tip 30-55 mm
LOAD1_SCHEDULE = RigSchedule((
    (6.5, (0.0, 0.0, 0.0), None),
    (4.0, (49 * _K, 0.0, 0.0), None),
    (3.0, (0.0, 0.0, 0.0), None),
    (9.5, (0.0, 70 * _K, 0.0), (0.06, -0.04, -0.30)),
    (8.5, (0.0, 70 * _K, 47 * _K), (0.03, -0.06, -0.40)),
    (10.0, (0.0, 0.0, 47 * _K), (-0.06, -0.03, -0.35)),
    (9.0, (70 * _K, 0.0, 47 * _K), (-0.04, 0.06, -0.30)),
    (3.5, (0.0, 0.0, 47 * _K), None),
    (1.5, (0.0, 0.0, 0.0), None),
))


@dataclass(frozen=True)
class RigTruth:
    """What the twin recording was made with (SI; rotations (3, 3)).

    ``draw``/``run``: the phantom's and the recording's reality; ``robot``: the true appendage;
    ``tracker_rotation``, ``tracker_offset``: base frame ← tracker frame (``x = R x_trk + o``);
    ``tip_sensor_offset`` (3,) tip-frame axes and ``tip_sensor_rotation``: the tracked tip
    sensor on the tip body; ``tip_rotation``: the Nano17's frame → the tip frame;
    ``cap_com`` (3,): the mass beyond the Nano17, tip-frame axes from its origin;
    ``base_tare`` (6,), ``tip_tare`` (6,), ``pressure_tare`` (3,): what the taring removed
    (the readings' mean over the first second); ``rest_sensor`` (6,): the true free-hanging
    wrench in the base sensor's frame (the tare without sensor bias and noise);
    ``base_tare_noise`` (6,): the part of the base tare that is noise (its window's mean
    noise and rounding), which stays in the tared recording as an offset.
    """

    seed: int
    draw: RealityDraw
    run: RunReality
    robot: RobotConfig
    tracker_rotation: np.ndarray
    tracker_offset: np.ndarray
    tip_sensor_offset: np.ndarray
    tip_sensor_rotation: np.ndarray
    tip_rotation: np.ndarray
    cap_com: np.ndarray
    base_tare: np.ndarray
    tip_tare: np.ndarray
    pressure_tare: np.ndarray
    rest_sensor: np.ndarray
    base_tare_noise: np.ndarray

    def to_dict(self) -> dict:
        """JSON-shaped record (the truth file ``palpate simulate-rig`` writes beside the recording)."""
        def arr(a):
            return np.asarray(a).tolist()
        return {"seed": self.seed, "reality": self.draw.config.model_dump(), "drawn": self.draw.to_dict(),
                "run": self.run.to_dict(), "true_robot": self.robot.model_dump(mode="json"),
                "tracker_rotation": arr(self.tracker_rotation), "tracker_offset": arr(self.tracker_offset),
                "tip_sensor_offset": arr(self.tip_sensor_offset),
                "tip_sensor_rotation": arr(self.tip_sensor_rotation), "tip_rotation": arr(self.tip_rotation),
                "cap_com": arr(self.cap_com), "base_tare": arr(self.base_tare), "tip_tare": arr(self.tip_tare),
                "pressure_tare": arr(self.pressure_tare), "rest_sensor": arr(self.rest_sensor),
                "base_tare_noise": arr(self.base_tare_noise)}


def schedule_inputs(schedule: RigSchedule) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample times (N,) [s], pair pressures (N, 3) [Pa] and tip pushes (N, 6) (base frame,
    force on the contact point, no moment) of a schedule."""
    dt = 1.0 / schedule.sample_rate
    total = sum(s[0] for s in schedule.segments)
    t = np.arange(int(round(total * schedule.sample_rate))) * dt
    P = np.zeros((len(t), 3))
    W = np.zeros((len(t), 6))
    start, prev = 0.0, np.zeros(3)
    for dur, p, push in schedule.segments:
        p = np.asarray(p, dtype=float)
        k = (t >= start) & (t < start + dur)
        u = np.clip((t[k] - start) / schedule.ramp_time, 0.0, 1.0)
        s = u * u * (3.0 - 2.0 * u)  # smoothstep: quasi-static, the tip settles within a second
        P[k] = prev + s[:, None] * (p - prev)
        if push is not None:
            mid = start + 0.5 * dur
            v = np.clip((t[k] - mid) / schedule.push_time + 0.5, 0.0, 1.0)
            W[k, :3] = np.sin(np.pi * v)[:, None] ** 2 * np.asarray(push, dtype=float)
        start, prev = start + dur, p
    return t, P, W


def _rig_rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, *CALIBRATION_KEY, 2]))


def _quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4), scalar first, of rotation matrices (N, 3, 3)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_quat()[:, [3, 0, 1, 2]]


def _tare(x: np.ndarray, t: np.ndarray, seconds: float = 1.0) -> np.ndarray:
    return x[t <= t[0] + seconds].mean(0)


def rig_recording(robot: RobotConfig, reality: RealityConfig, sensors: SensorsConfig, seed: int, *,
                  schedule: RigSchedule = LOAD1_SCHEDULE, noise: bool = True,
                  name: str = "rig") -> tuple[Recording, RigTruth]:
    """A Load1-like calibration recording of the twin rig of experiment ``seed``.

    Parameters
    ----------
    robot : the config the estimator is given (the nominal appendage)
    reality : the ``[reality]`` table; the rig's constants are drawn as for the phantom of
        experiment ``seed`` (:func:`~palpate.sim.reality.draw_reality`), its run-to-run part
        with :data:`CALIBRATION_KEY`, so a palpation experiment of the same seed shares the rig
    sensors : the twin's datasheet sensor models (``[sensors]`` of the phantom config)
    seed : experiment seed; schedule : the script; noise : False gives ideal sensors and tracker
    name : the recording's file stem (``Recording.path``)

    Returns
    -------
    recording : raw channels as a real rig writes them (docs/file-formats.md, "Recordings"):
        pressures p1..p3 [Pa] and base F/T [N, N·m] (sensor frame), tip F/T (Nano17 frame), all
        tared at rest; tracked tip position [m] and orientation (tracker frame)
    truth : :class:`RigTruth`

    Raises
    ------
    ValueError
        The true appendage has no equilibrium on some sample of the schedule.
    """
    draw = draw_reality(reality, seed, robot)
    run = draw_run_reality(reality, draw, seed, CALIBRATION_KEY)
    true = true_robot(robot, draw)
    t, P, push = schedule_inputs(schedule)
    s = solve(true, P, push)
    if not s.converged.all():
        bad = np.flatnonzero(~s.converged)
        raise ValueError(f"rig recording: the true appendage has no equilibrium at t = {t[bad[0]]:.2f} s "
                         f"({len(bad)} samples): lower the schedule's pressures")
    rng = _rig_rng(seed)
    # the rig's own constants (not in [reality]): the tracker's registration, z along gravity
    # (TMTDyn: g along +z of the tracker) turned by a yaw and a small tilt; the tracked sensor
    # on the tip body; the Nano17's mount (Load1's 4.8 deg: 5 deg about a random axis)
    tilt = np.radians(2.0) * rng.standard_normal(2)
    R_trk = _rotation(tilt[0], tilt[1], np.radians(rng.uniform(-150.0, 150.0)))
    o_trk = np.array([0.0, 0.0, 0.15]) + 0.02 * rng.standard_normal(3)
    s_off = np.array([0.012, 0.0, robot.tip.length - robot.tip.sensor_offset]) + 0.002 * rng.standard_normal(3)
    R_s = _rotation(*(np.radians(60.0) * rng.standard_normal(3)))
    axis = rng.standard_normal(3)
    T = _rotation(*(np.radians(5.0) * axis / np.linalg.norm(axis)))

    ideal = not noise
    rng_sens = None if ideal else rng
    noise_rng = run_noise_rng(seed, CALIBRATION_KEY) if noise else None
    base_in = base_sensor_reality(s.base_wrench, P, t, draw, run, noise_rng)
    # the Mini40's own bias and drift of this recording: ft_sensor draws them first (a fixed order)
    ahead = copy.deepcopy(rng)
    ds = np.zeros((2, 6)) if ideal else np.stack([ahead.standard_normal(6) * np.asarray(sensors.base.bias_std),
                                                  ahead.standard_normal(6) * np.asarray(sensors.base.drift_std)])
    base_m, _ = ft_sensor(base_in, sensors.base, rng_sens, t, ideal)
    clean = base_sensor_reality(s.base_wrench, P, t, draw, run, None) + ds[0] + (t - t[0])[:, None] * ds[1]
    tip_in = push + distal_mass_load(robot, draw, s.tip_frame)
    reading = tip_sensor_reading(true, s.contact, s.tip_frame, tip_in)
    raw_tip = np.concatenate([reading[:, :3] @ T, reading[:, 3:] @ T], axis=1)  # T^T reading
    tip_m, _ = ft_sensor(raw_tip, sensors.tip, rng_sens, t, ideal)
    pres_m, _ = pressure_transmitter(pressure_reality(P, t, draw, run, noise_rng), sensors.pressure, rng_sens,
                                     ideal)
    frame = s.tip_frame
    rho = s.contact - true.tip.length * frame[:, :, 2]
    x_trk = (rho + frame @ s_off - o_trk) @ R_trk  # R^T (x - o)
    Q = np.einsum("ji,njk,kl->nil", R_trk, frame, R_s)
    if noise:
        x_trk = x_trk + TRACKER_NOISE[0] * rng.standard_normal(x_trk.shape)
        turn = np.radians(TRACKER_NOISE[1]) * rng.standard_normal((len(t), 3))
        Q = np.einsum("nij,njk->nik", Q, np.stack([_rotation(*v) for v in turn]))
    taring = [_tare(base_m, t), _tare(tip_m, t), _tare(pres_m, t)]
    rest_s = np.concatenate([draw.mount_rotation.T @ draw.rest[:3], draw.mount_rotation.T @ draw.rest[3:]])
    lever = (draw.config.tip_mass_offset if draw.config.tip_mass_offset is not None
             else 0.5 * (robot.tip.sensor_offset + robot.tip.length)) - robot.tip.sensor_offset
    rec = Recording(Path(f"{name}.csv"), t, pres_m - taring[2], base_m - taring[0], tip_m - taring[1], x_trk,
                    _quaternion(Q), None)
    truth = RigTruth(int(seed), draw, run, true, R_trk, o_trk, s_off, R_s, T, np.array([0.0, 0.0, lever]),
                     *taring, rest_s, taring[0] - _tare(clean, t))
    return rec, truth
