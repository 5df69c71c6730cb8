"""The twin without the slider: a fixed phantom, the chamber pressures as inputs.

A plant for a pressure-commanding controller (docs/control.md §1). Each
:meth:`FixedPhantomPlant.step` applies a pressure command through the pump model
(``robot.pump``: first-order lag, rate limit, pressure limits), solves the quasi-static
equilibrium with the phantom's contact law and friction by shooting, warm-started from
the previous step, and reads the base F/T sensor, the tip sensor and the pressure
transmitters with the phantom's sensor models. The phantom does not move: its point
under the base axis is ``setup.origin`` (phantom coordinates), so ``x_t = c_x +
origin_x`` and ``y_t = c_y + origin_y`` (the run file's ``slider_y`` is the constant
``origin_y``). The tissue does not move, so friction is that of a still contact: a
tangential spring at the contact spot, anchored where the spot first touched, of
Mindlin's stiffness ``k_t = 8 G a / (2 - ν)`` (``a = √(r_s δ)``, Johnson 1985 §7.2) and
smoothly saturated at Coulomb's ``μ F_n``; after each step the anchor slides (a return
map) so that the spring never stretches past ``2 μ F_n / k_t``: stick, then slip. The
force is implicit in the contact point (the shooting sees it), so the quasi-static
step is well posed at any rate (docs/control.md §1; a velocity-regularised law at
1 kHz is a 10⁵ N/m damper and the shooting fails at contact).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydantic import Field

from ..config import PumpConfig, RobotConfig, StrictModel
from ..io.columns import WRENCH_KEYS
from ..rod import Status, solve, tip_sensor_reading
from ..rod.params import pack_params
from ..rod.tip_law import CLaw
from .contact import ContactLaw, surface_height_map
from .phantom import FTSensorConfig, PhantomConfig, PressureSensorConfig
from .reality import (
    RealityConfig,
    base_sensor_reality,
    distal_mass_load,
    draw_reality,
    draw_run_reality,
    load_reality,
    pressure_reality,
    run_noise_rng,
    true_robot,
)
from .sensors import Quantiser
from .still_friction import NOUT, mindlin_stiffness, still_friction_kernel, still_params
from .truth import secant_stiffness

__all__ = ["PlantSetup", "FixedPhantomPlant", "SWEEP_RUN_KEY"]

#: the run key of a sweep's run-to-run reality (one draw per sweep; RunSpec keys have 4)
SWEEP_RUN_KEY = (21, 0, 0, 0)


class PlantSetup(StrictModel):
    """Where the fixed phantom sits under the appendage (docs/control.md §1).

    The default surface lies 2.7 mm below the vented (straight, 0 Pa) tip, so venting
    always lifts the probe off; the pressures must extend the module to reach it.
    """

    surface_height: float = Field(0.094, gt=0, description="[m] base-frame z of the nominal surface")
    origin: tuple[float, float] = Field((0.0, 0.100), description="[m] phantom point (x_t, y_t) under the base axis")


class _FT:
    """A streaming 6-axis F/T sensor: per-run bias and drift drawn once, then per sample
    noise, quantisation and saturation (the chain of :func:`palpate.sim.sensors.ft_sensor`)."""

    def __init__(self, spec: FTSensorConfig, rng, ideal: bool):
        self.spec, self.rng, self.ideal = spec, rng, ideal
        self.rated = np.asarray(spec.rated, float)
        self._lo = -self.rated
        self._noise = np.asarray(spec.noise_std, float)
        self._q = Quantiser(spec.resolution)
        self.bias = rng.standard_normal(6) * np.asarray(spec.bias_std)
        self.drift = rng.standard_normal(6) * np.asarray(spec.drift_std)

    def read(self, true, t):
        if self.ideal:
            x = np.array(true, float)
        else:
            x = self._q(true + self.bias + t * self.drift + self.rng.standard_normal(6) * self._noise)
        sat = bool(np.any(np.abs(x) > self.rated))
        return np.minimum(np.maximum(x, self._lo), self.rated), sat  # np.clip, without its overhead


class _Pressure:
    """The three transmitters: a per-run offset (accuracy·span/2), white noise, the DAQ step."""

    def __init__(self, spec: PressureSensorConfig, rng, ideal: bool):
        self.spec, self.rng, self.ideal = spec, rng, ideal
        self.offset = rng.standard_normal(3) * (spec.accuracy * spec.span / 2.0)
        self._q = Quantiser(spec.quantum)

    def read(self, true):
        s = self.spec
        if self.ideal:
            x = np.array(true, float)
        else:
            x = self._q(true + self.offset + self.rng.standard_normal(3) * s.noise_std)
        sat = bool(np.any((x < s.range_min) | (x > s.range_max)))
        return np.minimum(np.maximum(x, s.range_min), s.range_max), sat


class _StillFriction:
    """The contact law of a still tissue: the phantom's elastic law (its friction off: no
    slip velocity) plus the anchored tangential spring of the module docstring, compiled
    (:mod:`palpate.sim.still_friction`; with ``c_law`` the shooting's Newton loop runs compiled).
    ``anchor`` (2,) [m] or None (not touching yet: no spring)."""

    __slots__ = ("bound", "P", "_out")

    def __init__(self, bound, mu: float, shear_modulus: float, r_s: float, anchor):
        self.bound = bound
        self.P = still_params(bound.P, anchor, mu, shear_modulus, r_s)
        self._out = np.empty(NOUT)

    @property
    def c_law(self) -> CLaw:
        """The compiled form of the law (:class:`palpate.rod.tip_law.CLaw`)."""
        from .still_friction_c import ADDRESS  # the C callback compiles (or loads) on first use

        return CLaw(ADDRESS, self.P, self.bound.bumps.reshape(-1), NOUT)

    def __call__(self, c, R) -> np.ndarray:
        still_friction_kernel(np.asarray(c, dtype=float), np.asarray(R, dtype=float), self.P,
                              self.bound.bumps, self._out)
        return self._out[:6].copy()


class FixedPhantomPlant:
    """The appendage on a fixed phantom, driven by pressure commands (the loop's plant).

    Parameters
    ----------
    robot : the appendage simulated (its ``pump`` table, or the default pump)
    phantom : the phantom (tissue, nodule, surface, contact law, sensor models)
    setup : where the phantom sits (:class:`PlantSetup`)
    seed : fixes the sensor draws (and the reality's: the rig's constants as for the
        phantom of experiment ``seed``, the run-to-run part once per plant)
    noise : False gives ideal sensors
    reality : the twin's ``[reality]`` (docs/simulator.md §7; a table, ``"none"``, a
        preset name, a TOML file; None: the phantom's): the appendage simulated is the
        drawn true one, the base sensor and the transmitters read through the drawn
        gains, offsets, mount, lines' pull, sync lag and extra noise before their
        datasheet models (as the slider twin's runs); the controller is given the config

    ``step(command (3,) [Pa], dt [s]) -> (t, base reading (6,), pressures (3,))``; a
    step whose equilibrium is lost repeats in 2, 4, 8 sub-steps, and if it is still lost
    the readings are None (a lost sample: the controller's watchdog sees it) and the
    sample's ``sim_status`` says why.
    """

    def __init__(self, robot: RobotConfig, phantom: PhantomConfig, setup: PlantSetup | None = None, *,
                 seed: int = 0, noise: bool = True, reality: RealityConfig | str | None = None):
        self.robot, self.phantom = robot, phantom
        self._P = pack_params(robot)  # the tip sensor's lever, packed once (not per step)
        cfg = phantom.reality if reality is None else load_reality(reality)
        self._reality = None
        if not cfg.is_none:
            draw = draw_reality(cfg, seed, robot)
            run = draw_run_reality(cfg, draw, seed, SWEEP_RUN_KEY)
            if not noise:
                run = dataclasses.replace(run, base_bias=np.zeros(6), base_drift=np.zeros(6))
            self._reality = (draw, run, run_noise_rng(seed, SWEEP_RUN_KEY) if noise else None)
            robot = true_robot(robot, draw)
        self._sim_robot = robot  # the appendage simulated (the true one under a reality)
        self._p_hist: list[tuple[float, np.ndarray]] = []
        self.setup = setup or PlantSetup()
        self.pump = robot.pump if robot.pump is not None else PumpConfig()
        law = ContactLaw.from_phantom(phantom, robot.tip.sphere_radius, self.setup.surface_height)
        self._law = dataclasses.replace(law, tip_velocity=False)
        rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 21]))
        sens = phantom.sensors
        self._base = _FT(sens.base, rng, not noise)
        self._tip = _FT(sens.tip, rng, not noise)
        self._pres = _Pressure(sens.pressure, rng, not noise)
        self.t = 0.0
        self.p = np.full(3, self.pump.vent_pressure)
        free = solve(self._sim_robot, self.p, tip_wrench=np.zeros(6))
        if not free.converged:
            raise RuntimeError("the vented appendage has no free-hanging equilibrium")
        self._x = free.base_wrench
        self._c = free.contact
        self._anchor = None  # the friction spring's anchor on the tissue (x, y) [m]
        self._mu = phantom.contact.friction
        self._G = phantom.tissue.youngs_modulus / 3.0  # incompressible
        self._fallbacks: dict = {}
        self._rows: dict[str, list] = {k: [] for k in (
            "t", "p_true", "p_meas", "base", "tip", "contact", "tip_wrench", "fn", "delta",
            "status", "command")}

    def _solve(self, p, x_prev):
        ox, oy = self.setup.origin
        # no slip velocity: the phantom's own (velocity) friction is off, the spring is on
        bound = _StillFriction(self._law.at(slider_y=oy, pass_x=ox, tissue_velocity=(0.0, 0.0, 0.0)),
                               self._mu, self._G, self.robot.tip.sphere_radius, self._anchor)
        return bound, solve(self._sim_robot, p, contact_law=bound, x0=x_prev, fallback_cache=self._fallbacks)

    def step(self, command, dt: float):
        """Apply ``command`` (3,) [Pa] for ``dt`` [s]; return (t, base (6,), pressures (3,))
        or (t, None, None) when the equilibrium is lost."""
        p_new = self.pump.step(self.p, command, dt)
        bound, r = self._solve(p_new, self._x)
        if not r.converged:  # quasi-static continuation in the pressures
            for m in (2, 4, 8):
                x, ok = self._x, True
                for j in range(1, m + 1):
                    bound, r = self._solve(self.p + (p_new - self.p) * j / m, x)
                    if not r.converged:
                        ok = False
                        break
                    x = r.base_wrench
                if ok:
                    break
        self.p = p_new
        self.t += dt
        rows = self._rows
        rows["t"].append(self.t)
        rows["command"].append(np.asarray(command, float).copy())
        rows["p_true"].append(p_new.copy())
        if not r.converged:
            st = int(r.status) or int(Status.NOT_CONVERGED)
            for k, w in (("p_meas", 3), ("base", 6), ("tip", 6), ("contact", 3), ("tip_wrench", 6)):
                rows[k].append(np.full(w, np.nan))
            rows["fn"].append(np.nan)
            rows["delta"].append(np.nan)
            rows["status"].append(st)
            return self.t, None, None
        self._x, self._c = r.base_wrench, r.contact
        ev = bound.bound.evaluate(self._c, r.tip_frame)
        self._slip(ev)
        base_in, p_in, tip_load = self._reality_inputs(p_new, r)
        base_m, s1 = self._base.read(base_in, self.t)
        tip_true = tip_sensor_reading(self._P, self._c[None], r.tip_frame[None], tip_load[None])[0]
        tip_m, s2 = self._tip.read(tip_true, self.t)
        p_m, s3 = self._pres.read(p_in)
        rows["p_meas"].append(p_m)
        rows["base"].append(base_m)
        rows["tip"].append(tip_m)
        rows["contact"].append(self._c.copy())
        rows["tip_wrench"].append(r.tip_wrench.copy())
        rows["fn"].append(ev.normal_force)
        rows["delta"].append(max(ev.indentation, 0.0))
        rows["status"].append(int(Status.SATURATED) if (s1 or s2 or s3) else 0)
        return self.t, base_m, p_m

    def _reality_inputs(self, p_true, r):
        """(base sensor input (6,), transmitters' input (3,), the load the tip sensor
        sees (6,)) of this step: the true ones, or through the reality (docs/simulator.md
        §7: :func:`~palpate.sim.reality.base_sensor_reality`, the drift on the plant's
        clock, the pressures ``sync_lag`` late from the step history)."""
        if self._reality is None:
            return self._x, p_true, r.tip_wrench
        draw, run, rng = self._reality
        t = np.array([self.t])
        base = base_sensor_reality(self._x[None], p_true[None], t, draw, run, rng)[0] + self.t * run.base_drift
        self._p_hist.append((self.t, p_true.copy()))
        lag = run.sync_lag
        while len(self._p_hist) > 2 and self._p_hist[1][0] <= self.t - abs(lag) - 1e-12:
            self._p_hist.pop(0)  # keep the history the lag reaches back into
        p_seen = p_true
        if lag > 0.0:
            th = np.array([h[0] for h in self._p_hist])
            ph = np.array([h[1] for h in self._p_hist])
            p_seen = np.array([np.interp(self.t - lag, th, ph[:, j]) for j in range(3)])
        no_lag = dataclasses.replace(run, sync_lag=0.0)
        pres = pressure_reality(p_seen[None], t, draw, no_lag, rng)[0]
        tip = r.tip_wrench + distal_mass_load(self.robot, draw, r.tip_frame[None])[0]
        return base, pres, tip

    def _slip(self, ev) -> None:
        """The return map: anchor on first touch, slide it where the spring is past 2 μ F_n / k_t."""
        if not ev.normal_force > 0.0:
            self._anchor = None
            return
        if self._anchor is None:
            self._anchor = ev.spot[:2].copy()
            return
        s = ev.spot[:2] - self._anchor if self._mu != 0.0 else np.zeros(2)  # the spring's stretch
        k_t = mindlin_stiffness(self._G, self.robot.tip.sphere_radius, ev.indentation)
        n = math.hypot(s[0], s[1])
        lim = 2.0 * self._mu * ev.normal_force / k_t if k_t > 0 else 0.0
        if n > lim:
            self._anchor = ev.spot[:2] - s * (lim / n)

    def columns(self) -> dict[str, np.ndarray]:
        """The steps so far as run-file columns (docs/file-formats.md: today's continuum
        columns, ``slider_y`` the constant ``origin_y``) plus ``cmd_p1..3`` [Pa], the
        pressure commands the pump received."""
        R = {k: np.asarray(v) for k, v in self._rows.items()}
        n = R["t"].size
        ox, oy = self.setup.origin
        h = self.setup.surface_height
        cols: dict[str, np.ndarray] = {"t": R["t"], "slider_y": np.full(n, oy)}
        for j in range(3):
            cols[f"p{j + 1}"] = R["p_meas"][:, j]
        for j, key in enumerate(WRENCH_KEYS):
            cols[f"base_{key}"] = R["base"][:, j]
        for j, key in enumerate(WRENCH_KEYS):
            cols[f"tip_{key}"] = R["tip"][:, j]
        cols["sim_status"] = R["status"].astype(np.int64)
        c, w = R["contact"], R["tip_wrench"]
        for j, key in enumerate("xyz"):
            cols[f"true_p{key}"] = c[:, j]
        for j, key in enumerate(WRENCH_KEYS):
            cols[f"true_{key}"] = w[:, j]
        in_contact = np.nan_to_num(R["fn"]) > 0.0
        kz, ky = secant_stiffness(c, w, h, in_contact)
        cols["true_kz"], cols["true_ky"] = kz, ky
        e = np.full(n, np.nan)
        ok = np.isfinite(c[:, 0])
        e[ok] = surface_height_map(self.phantom, c[ok, 0] + ox, c[ok, 1] + oy)
        cols["true_surface"] = e
        cols["true_indentation"] = R["delta"]
        for j in range(3):
            cols[f"true_p{j + 1}"] = np.where(np.isfinite(c[:, 0]), R["p_true"][:, j], np.nan)
        for j in range(3):
            cols[f"cmd_p{j + 1}"] = R["command"][:, j]
        return cols

    @property
    def normal_force(self) -> np.ndarray:
        """(N,) the true normal force of each step [N] (NaN where lost)."""
        return np.asarray(self._rows["fn"], float)

    @property
    def true_contact(self) -> np.ndarray:
        """(N, 3) the true contact point of each step, base frame [m]."""
        return np.asarray(self._rows["contact"], float).reshape(-1, 3)
