"""Hybrid force/position control of the appendage by its pressures (docs/control.md §4).

One :meth:`HybridController.update` per base reading: the estimate and the Jacobian
``G = ∂(c, F_n)/∂p`` from one compiled call (:mod:`.jacobian`), then a phase's targets:

* free air (move, approach, lift-off): the contact point ``(c_x, c_y, c_z)``;
* in contact (settle, track): ``(c_x, c_y)`` on the path and the normal force ``F_n``.

The pressure reference integrates ``G_rows⁻¹ (ẏ* dt + ω dt (y* - ŷ))``: the target's
rate is the feedforward, the error times the bandwidth ``ω`` the (integral) feedback.
The command leads the reference by the pump's time constant (its first-order lag
inverted, on the feedforward part). Safety: the estimated force above ``max_force``, a
measured pressure above ``max_pressure``, too many failed estimates, or sensor silence
longer than ``watchdog`` (:meth:`tick`) vents: every pair is sent the pump's vent
pressure from then on. Only the base reading and the measured pressures are used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum, IntFlag

import numpy as np

from ..config import PumpConfig, RobotConfig
from ..estimation.inputs import RigInputs
from ..estimation.tare import free_reading
from ..io.columns import TRACK_PHASE
from .jacobian import ContactModel, dls_step_kernel
from .settings import ControlSettings, SweepPlan

__all__ = ["Phase", "ControlFlag", "ControlOutput", "HybridController"]

_NU = np.array([0.0, 0.0, 1.0])  # into a level tissue below the appendage
_FREE_ROWS = (0, 1, 2)           # c_x, c_y, c_z
_CONTACT_ROWS = (0, 1, 3)        # c_x, c_y, F_n
#: row scales of the least-squares step: m → mm, and N → 10 mN (kind 3)
_ROW_SCALE = {2: np.array([1e-3, 1e-3, 1e-3]), 3: np.array([1e-3, 1e-3, 1e-2])}
_KPA = 1e3
#: Tikhonov damping, relative to the largest singular value of the scaled Jacobian
_DAMPING = 0.003


class Phase(IntEnum):
    """What the controller is doing."""

    TARE = 0      #: free air at the vent pressure: the base sensor's bias
    MOVE = 1      #: free air, to above the next lane's start
    APPROACH = 2  #: down until contact
    SETTLE = 3    #: force ramps to the set-point at the lane start
    TRACK = TRACK_PHASE  #: 4: force held, contact point along the lane (the imaging's samples)
    LIFT = 5      #: up off the surface
    DONE = 6      #: every lane swept; vented
    VENTED = 7    #: a safety stop


class ControlFlag(IntFlag):
    """Per-step flags (bits; several at once)."""

    NONE = 0
    CONTACT = 1           #: contact detected (estimated force above contact_force)
    COMMAND_CLIPPED = 2   #: a command hit the pump's limits
    ESTIMATE_FAILED = 4   #: this sample's estimate failed (held)
    OVER_FORCE = 8        #: vented: estimated force above max_force
    OVER_PRESSURE = 16    #: vented: a measured pressure above max_pressure
    WATCHDOG = 32         #: vented: the sensor was silent for longer than the watchdog
    NO_CONTACT = 64       #: a lane's approach found no surface; the lane was skipped
    ESTIMATES_LOST = 128  #: vented: too many failed estimates in a row


@dataclass(frozen=True)
class ControlOutput:
    """One step: the command (3,) [Pa] to send, the phase, flags, the targets
    ``(x*, y*, z* or F*)`` [m, m, m or N] (``target_kind``: 2 = z, 3 = F_n), the estimate
    (contact (3,) [m], normal force [N]) and the lane index."""

    t: float
    command: np.ndarray
    phase: Phase
    flags: ControlFlag
    target: np.ndarray
    target_kind: int
    contact: np.ndarray
    force: float
    lane: int


class HybridController:
    """The palpation controller for one sweep plan.

    Parameters
    ----------
    robot : the robot config the estimator uses (its ``pump`` table, or the default pump).
        A calibrated config (``palpate calibrate``'s TOML) is applied as the estimation
        stage applies it to a slider run: its ``[bias]``, ``[mount]`` (the base sensor's
        rotation, force gain, moment scale) and ``[pressure]`` offsets map each raw sample
        (:class:`palpate.estimation.inputs.RigInputs`), its modulus, stretch law and
        layout are the model's
    plan : lanes and the expected surface height
    settings : :class:`ControlSettings`

    Raises
    ------
    ValueError : the config's ``[pressure]`` pairs are not the identity (the commands
        are sent per pair, in channel order)
    """

    def __init__(self, robot: RobotConfig, plan: SweepPlan, settings: ControlSettings | None = None):
        self.robot = robot
        self.plan = plan
        self.s = settings or ControlSettings()
        self.pump = robot.pump if robot.pump is not None else PumpConfig()
        self.p_max = self.s.max_pressure if self.s.max_pressure is not None else self.pump.max_pressure
        if tuple(robot.pressure.pairs) != (1, 2, 3):
            raise ValueError(f"robot [pressure] pairs = {list(robot.pressure.pairs)}: the controller sends its "
                             "commands per pair in channel order and needs pairs = [1, 2, 3]")
        self.model = ContactModel(robot)
        self.inputs = RigInputs(robot)
        #: the transmitters' offsets [Pa] read at the vent by the tare (``pressure_tare``), else 0
        self.pressure_offsets = np.zeros(3)
        self.phase = Phase.TARE
        self.lane = 0
        self.p_ref = np.full(3, self.pump.vent_pressure)
        self.command = self.p_ref.copy()
        self.bias = np.zeros(6)
        self.last_sample_t: float | None = None
        self.flags_latched = ControlFlag.NONE
        self.missed_lanes: list[int] = []
        self._r_s = robot.tip.sphere_radius
        self._tare_b: list[np.ndarray] = []
        self._tare_p: list[np.ndarray] = []
        self._t0 = math.nan           # start of the current phase [s]
        self._started = False         # the phase's start point is set
        self._start = np.zeros(3)     # where the phase started: (x, y, z or F)
        self._goal = np.zeros(3)
        self._contact_since = math.nan
        self._contact_z = math.nan
        self._fails = 0
        self._t_prev = math.nan
        self._fric = np.zeros(3)
        self._lever = np.array([0.0, 0.0, -self._r_s])
        self._b = np.empty(6)
        self._dp_ff = np.empty(3)
        self._dp_fb = np.empty(3)

    # ---- the watchdog ----
    def tick(self, now: float) -> ControlOutput | None:
        """Call at any time, sample or not: vents (and returns the vent output) when the
        sensor has been silent for longer than ``settings.watchdog`` [s]; else None."""
        if self.phase in (Phase.VENTED, Phase.DONE):
            return None
        ref = self.last_sample_t
        if ref is not None and now - ref > self.s.watchdog:
            return self._vent(now, ControlFlag.WATCHDOG)
        return None

    def start(self, now: float) -> None:
        """Arm the watchdog before the first sample (silence from ``now`` on vents)."""
        self.last_sample_t = float(now)

    def _vent(self, t: float, why: ControlFlag) -> ControlOutput:
        self.phase = Phase.VENTED
        self.flags_latched |= why
        self.command = np.full(3, self.pump.vent_pressure)
        self.p_ref = self.command.copy()
        return self._out(t, why, np.full(3, math.nan), 0, np.full(3, math.nan), math.nan)

    def _out(self, t, flags, target, kind, c, f) -> ControlOutput:
        return ControlOutput(float(t), self.command.copy(), self.phase, ControlFlag(flags), target,
                             kind, c, float(f), self.lane)

    # ---- one sample ----
    def update(self, t: float, base_wrench, pressures) -> ControlOutput:
        """One control step on the base reading (6,) [N, N·m] and the measured pressures
        (3,) [Pa] at time ``t`` [s]. Returns the command to send (the vent pressure once
        vented or done)."""
        self.last_sample_t = float(t)
        # the raw channels through the config's set-up tables (the estimation stage's map)
        p_raw = np.asarray(pressures, dtype=float)
        p = self.inputs.pressures(p_raw) - self.pressure_offsets
        b = self.inputs.base(np.asarray(base_wrench, dtype=float), pressures_raw=p_raw)
        if self.phase in (Phase.VENTED, Phase.DONE):
            return self._out(t, ControlFlag.NONE, np.full(3, math.nan), 0, np.full(3, math.nan), math.nan)
        if np.any(p > self.p_max):
            return self._vent(t, ControlFlag.OVER_PRESSURE)
        if self.phase == Phase.TARE:
            return self._tare(t, b, p)
        dt = t - self._t_prev if np.isfinite(self._t_prev) else 0.0
        self._t_prev = t
        np.subtract(b, self.bias, out=self._b)
        in_contact_model = self.phase in (Phase.SETTLE, Phase.TRACK) or (
            self.phase == Phase.LIFT and np.isfinite(self._contact_since))
        k = self.s.tissue_stiffness if in_contact_model else 0.0
        fric = self._fric if self.phase == Phase.TRACK else np.zeros(3)
        st = self.model.update(p, self._b, k, _NU, fric, self._lever)
        if st != 0:
            self._fails += 1
            if self._fails >= self.s.max_failed_estimates:
                return self._vent(t, ControlFlag.ESTIMATES_LOST)
            return self._out(t, ControlFlag.ESTIMATE_FAILED, np.full(3, math.nan), 0,
                             np.full(3, math.nan), math.nan)
        self._fails = 0
        c = self.model.contact.copy()
        fn = -float(self.model.tip_wrench[:3] @ _NU)
        R = self.model.tip_frame
        self._lever[:] = -self._r_s * R[:, 2]
        if fn > self.s.max_force:
            return self._vent(t, ControlFlag.OVER_FORCE)
        flags = ControlFlag.NONE
        if fn > self.s.contact_force:
            flags |= ControlFlag.CONTACT
            if not np.isfinite(self._contact_since):
                self._contact_since = t
        else:
            self._contact_since = math.nan
        touching = np.isfinite(self._contact_since) and t - self._contact_since >= self.s.contact_persist
        target, rate, kind = self._phase_targets(t, c, fn, touching)
        if self.phase == Phase.DONE:
            self.command = np.full(3, self.pump.vent_pressure)
            return self._out(t, flags, target, kind, c, fn)
        rows = _CONTACT_ROWS if kind == 3 else _FREE_ROWS
        G = self.model.G[list(rows)]
        y = np.array([c[0], c[1], fn if kind == 3 else c[2]])
        bw = np.array([self.s.position_bandwidth, self.s.position_bandwidth,
                       self.s.force_bandwidth if kind == 3 else self.s.position_bandwidth])
        # damped least squares on the scaled rows (mm, mm, 10 mN or mm; kPa): near a singular
        # model (a tilted tip rolling on the surface) the step stays bounded
        dls_step_kernel(G, _ROW_SCALE[kind], _KPA, _DAMPING, rate * dt,
                        2 * math.pi * bw * dt * (target - y), self._dp_ff, self._dp_fb)
        dp_ff, dp_fb = self._dp_ff, self._dp_fb
        # the reference stays near what the pump can reach (anti-windup)
        span = self.pump.max_rate * max(self.pump.time_constant, dt) * 2.0
        lo = np.maximum(self.pump.min_pressure, p - span)
        hi = np.minimum(min(self.pump.max_pressure, self.p_max), p + span)
        self.p_ref = np.clip(self.p_ref + dp_ff + dp_fb, lo, hi)
        cmd = self.p_ref.copy()
        if self.s.lag_compensation and dt > 0:
            cmd += self.pump.time_constant * dp_ff / dt
        clipped = np.clip(cmd, self.pump.min_pressure, min(self.pump.max_pressure, self.p_max))
        if np.any(clipped != cmd):
            flags |= ControlFlag.COMMAND_CLIPPED
        self.command = clipped
        return self._out(t, flags, target, kind, c, fn)

    def _tare(self, t, b, p) -> ControlOutput:
        """Hold the vent pressure in free air; then bias = mean reading - free-hanging model
        (and, with ``pressure_tare``, the transmitters' offsets = mean pressure - vent)."""
        if not np.isfinite(self._t0):
            self._t0 = t
        self._tare_b.append(b.copy())
        self._tare_p.append(p.copy())
        self.command = np.full(3, self.pump.vent_pressure)
        if t - self._t0 >= self.s.tare_time:
            pm = np.mean(self._tare_p, axis=0)
            if self.s.pressure_tare:  # vented, every pair holds the vent pressure: the rest is offset
                self.pressure_offsets = pm - self.pump.vent_pressure
                pm = np.full(3, self.pump.vent_pressure)
            pred, _ = free_reading(self.robot, "full", "controller")(pm)  # (reading, its notices)
            meas = np.mean(self._tare_b, axis=0)
            self.bias = np.where(np.isfinite(pred), meas - pred, 0.0)
            self.p_ref = pm.copy()
            self._t_prev = t
            self._begin(Phase.MOVE, t, None)
        return self._out(t, ControlFlag.NONE, np.full(3, math.nan), 0, np.full(3, math.nan), math.nan)

    def _begin(self, phase: Phase, t: float, start) -> None:
        self.phase = phase
        self._t0 = t
        if start is not None:
            self._start = np.asarray(start, dtype=float).copy()
        self._started = start is not None

    def _z_start(self) -> float:
        return self.plan.surface_z - self.s.start_clearance

    def _phase_targets(self, t, c, fn, touching):
        """(target (3,), its rate (3,), kind 2 = z / 3 = F_n) and the phase transitions."""
        s, lane = self.s, self.plan.lanes[self.lane]
        zero = np.zeros(3)
        if self.phase == Phase.MOVE:
            if not self._started:
                self._start = c.copy()
                self._started = True
            goal = np.array([lane.start[0], lane.start[1], self._z_start()])
            d = goal - self._start
            dist = float(np.linalg.norm(d))
            T = dist / s.free_speed
            u = min((t - self._t0) / T, 1.0) if T > 0 else 1.0
            if u >= 1.0 and np.linalg.norm(goal - c) < 3e-4 or t - self._t0 > T + 1.0:
                self._begin(Phase.APPROACH, t, goal)
                return goal, np.array([0.0, 0.0, s.approach_speed]), 2
            return self._start + u * d, (d / T if u < 1.0 else zero), 2
        if self.phase == Phase.APPROACH:
            if touching:
                self._contact_z = c[2]
                self._begin(Phase.SETTLE, t, np.array([lane.start[0], lane.start[1], fn]))
                return self._phase_targets(t, c, fn, touching)
            z = self._start[2] + s.approach_speed * (t - self._t0)
            if z > self.plan.surface_z + s.max_approach_depth:
                self.missed_lanes.append(self.lane)
                self.flags_latched |= ControlFlag.NO_CONTACT
                self._begin(Phase.LIFT, t, c)
                return self._phase_targets(t, c, fn, touching)
            return np.array([lane.start[0], lane.start[1], z]), np.array([0.0, 0.0, s.approach_speed]), 2
        if self.phase == Phase.SETTLE:
            u = min((t - self._t0) / s.force_ramp_time, 1.0)
            f0 = self._start[2]
            f = f0 + u * (lane.force - f0)
            rate = np.array([0.0, 0.0, (lane.force - f0) / s.force_ramp_time if u < 1 else 0.0])
            if t - self._t0 >= s.force_ramp_time + s.settle_time:
                d = np.subtract(lane.end, lane.start) / lane.length
                self._fric = s.friction * np.array([d[0], d[1], 0.0])
                self._begin(Phase.TRACK, t, None)
            return np.array([lane.start[0], lane.start[1], f]), rate, 3
        if self.phase == Phase.TRACK:
            d = np.subtract(lane.end, lane.start)
            T = lane.length / s.sweep_speed
            u = min((t - self._t0) / T, 1.0)
            if u >= 1.0:
                self._begin(Phase.LIFT, t, c)
                return self._phase_targets(t, c, fn, touching)
            xy = np.asarray(lane.start) + u * d
            v = d / T
            return np.array([xy[0], xy[1], lane.force]), np.array([v[0], v[1], 0.0]), 3
        if self.phase == Phase.LIFT:
            z_top = (self._contact_z if np.isfinite(self._contact_z) else self._z_start()) - s.lift_height
            z = max(self._start[2] - s.approach_speed * (t - self._t0), z_top)
            # lifted: at the height, or off the surface and no higher reachable (the pump's
            # minimum pressure bounds how far up a bent appendage can go)
            late = t - self._t0 > (self._start[2] - z_top) / s.approach_speed + 0.5
            if fn < s.contact_force and (c[2] < z_top + 3e-4 or late):
                self._contact_z = math.nan
                self.lane += 1
                if self.lane >= len(self.plan.lanes):
                    self.lane = len(self.plan.lanes) - 1
                    self.phase = Phase.DONE
                    return np.array([c[0], c[1], z]), zero, 2
                self._begin(Phase.MOVE, t, c)
                return self._phase_targets(t, c, fn, touching)
            rate = np.array([0.0, 0.0, -s.approach_speed if z > z_top else 0.0])
            return np.array([self._start[0], self._start[1], z]), rate, 2
        return c.copy(), zero, 2
