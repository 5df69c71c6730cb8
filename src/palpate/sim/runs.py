"""One probing run of the twin: continuum appendage (scenarios I-III) or rigid probe (IV).

A run is a pure function of the robot, the phantom, the run's specification and its
random generators; it returns the run-file columns of docs/interfaces.md plus the
ground truth. Time line of a run (docs/simulator.md §5):

1. ``t = 0``: the phantom sits ``approach_distance`` below the plane and already
   slides along -y at ``V_y``. The slider start ``s_y(0)`` centres the run's range
   of contact points on the block, and the lateral offset ``pass_x`` puts the
   settled contact on the requested phantom line ``x_t`` (both from the free and
   the settled appendage, solved first);
2. ``0 < t < approach_time``: the phantom rises to the plane (smoothstep), the tip
   touches at some sample ``t_c``;
3. ``t > t_c``: the pressures settle from the scenario values to ``p*`` with a
   first-order transient (docs/model.md §10);
4. each sample is solved to quasi-static equilibrium by shooting with the contact
   law, warm-started from the previous sample's base wrench.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..config import RobotConfig
from ..io.columns import CONTINUUM_COLUMNS, RIGID_COLUMNS, WRENCH_KEYS
from ..io.runs import RunData, RunInfo, run_from_columns
from ..rod import Status, solve, tip_sensor_reading
from ..rod.frames import rigid_probe_reading_from_load
from ..units import ATM
from .contact import NOUT, OUT_DELTA, OUT_FN, ContactLaw, contact_batch, surface_height_map
from .phantom import PhantomConfig
from .reality import RealityDraw, apply_run_reality, draw_reality, true_robot
from .sensors import ft_sensor, pressure_transmitter
from .truth import secant_stiffness

__all__ = [
    "RunSpec",
    "RunResult",
    "SimulationWarning",
    "OFF_PHANTOM",
    "CONTINUUM_COLUMNS",
    "RIGID_COLUMNS",
    "simulate_continuum_run",
    "simulate_rigid_run",
    "approach_offset",
    "pressure_schedule",
]

#: sim_status of a sample whose contact lies outside the tissue block's footprint
#: (the law there extrapolates the block as an infinite layer). Solver failures carry
#: the :class:`palpate.rod.Status` code of the solve, saturation ``Status.SATURATED``.
OFF_PHANTOM = int(Status.OFF_PHANTOM)

_WRENCH = WRENCH_KEYS

#: sub-steps of the time continuation that retries a sample whose equilibrium is lost
#: (docs/simulator.md §3). Until 20 Dec 2026 also 8 and 16: those never rescued a sample
#: of the paper set, the demo or a 40-phantom study (764 runs; its only two rescues took
#: 2 and 4 sub-steps), so the outputs of all three are the same bits without them.
SUBSTEPS = (2, 4)
#: whether a sub-step's solve may fall back to the homotopy (the sample's own solve
#: always may). Off since 20 Dec 2026: on those sets no sub-step the homotopy solved led
#: to a rescue, and each failing sub-step's homotopy cost ~0.1 core-s (issue 20).
SUBSTEP_HOMOTOPY = False


class SimulationWarning(UserWarning):
    """Something in a run that makes its data less useful (no contact, off the block...)."""


@dataclass(frozen=True)
class RunSpec:
    """What to simulate in one run.

    Attributes
    ----------
    file : run-file name, e.g. ``"I-r1-x0.csv"``
    scenario : ``"I"``, ``"II"``, ``"III"`` ... or ``"IV"`` (rigid probe)
    repeat : 1-based repeat index
    probe : ``"continuum"`` or ``"rigid"``
    line_x : phantom line x_t the pass should follow [m]; the run sets its lateral
        offset ``pass_x`` (x_t = c_x + pass_x) so that the settled contact point lies
        on it, so every scenario probes the same line
    seed_key : integers that, with the experiment seed, fix the run's randomness
    indentation : rigid probe depth below the plane [m] (rigid runs only)
    """

    file: str
    scenario: str
    repeat: int
    probe: str
    line_x: float
    seed_key: tuple[int, ...]
    indentation: float | None = None


@dataclass
class RunResult:
    """Columns of one run file and what happened.

    ``columns`` maps each column name (in file order) to an (N,) array. ``info`` holds
    the run's realised variation, contact time and the counts of invalid samples.
    """

    spec: RunSpec
    columns: dict[str, np.ndarray]
    info: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def status(self) -> np.ndarray:
        return self.columns["sim_status"]

    @property
    def record(self) -> RunData:
        """The run as the one run record (:class:`palpate.io.RunData`), with the facts
        its manifest entry gives; the arrays are shared, not copied."""
        s = self.spec
        return run_from_columns(self.columns, RunInfo(
            name=s.file, probe=s.probe, scenario=s.scenario, repeat=s.repeat,
            pass_x=float(self.info["pass_x"]), line_x=s.line_x, indentation=s.indentation))


def approach_offset(t: np.ndarray, approach_time: float, distance: float):
    """Phantom position below the plane during the approach, and its rate.

    ``a(t) = D (1 - S(t/T))`` with the smoothstep ``S(u) = 3u^2 - 2u^3`` (C1: the
    phantom starts and stops rising smoothly); 0 after ``T``.

    Returns (a (N,) [m], da/dt (N,) [m/s]).
    """
    t = np.asarray(t, dtype=float)
    if distance <= 0 or approach_time <= 0:
        return np.zeros_like(t), np.zeros_like(t)
    u = np.clip(t / approach_time, 0.0, 1.0)
    a = distance * (1.0 - (3 * u**2 - 2 * u**3))
    da = np.where(t < approach_time, -distance * 6 * u * (1 - u) / approach_time, 0.0)
    return a, da


def pressure_schedule(t: float, p0: np.ndarray, p_star: np.ndarray, t_contact: float | None,
                      tau: float) -> np.ndarray:
    """Chamber-pair pressures at time t [Pa] (docs/model.md §10).

    ``p0`` until the first contact sample ``t_contact``, then
    ``p* + (p0 - p*) exp(-(t - t_c)/tau)``.
    """
    if t_contact is None or t <= t_contact:
        return p0.copy()
    return p_star + (p0 - p_star) * math.exp(-(t - t_contact) / tau)


def _rngs(seed: int, key: tuple[int, ...]):
    """Independent generators for the physical variation and for the sensors."""
    ss = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, *key])
    phys, sens = ss.spawn(2)
    return np.random.default_rng(phys), np.random.default_rng(sens)


def _variation(phantom: PhantomConfig, rng: np.random.Generator, enabled: bool) -> dict:
    v = phantom.variation
    draw = {
        "pressure_offset": rng.standard_normal(3) * v.pressure_std,
        "surface_offset": rng.standard_normal() * v.surface_offset_std,
        "slider_start": rng.uniform(0.0, 1.0) * v.slider_start_max,
        "settling_scale": math.exp(rng.standard_normal() * v.settling_time_rel_std),
        "indentation_offset": rng.standard_normal() * v.indentation_std,
    }
    if not enabled:  # same draws, then zeroed: the sensor stream does not shift
        draw = {"pressure_offset": np.zeros(3), "surface_offset": 0.0, "slider_start": 0.0,
                "settling_scale": 1.0, "indentation_offset": 0.0}
    return draw


def _off_block(phantom: PhantomConfig, x_t, y_t) -> np.ndarray:
    x0, x1, y0, y1 = phantom.tissue.bounds
    return (x_t < x0) | (x_t > x1) | (y_t < y0) | (y_t > y1)


def _slider_start(phantom: PhantomConfig, spec: RunSpec, y_lo: float, y_hi: float,
                  jitter: float) -> tuple[float, str]:
    """Slider start s_y(0) that centres the run's range of contact points on the block.

    ``[y_lo, y_hi]`` is the range of ``c_y + s_y - s_y(0)`` the run will cover (from the
    first contact to the end). Returns (s0, warning or "").
    """
    x0, x1, b0, b1 = phantom.tissue.bounds
    s0 = 0.5 * (b0 + b1) - 0.5 * (y_lo + y_hi) + jitter
    msg = ""
    if s0 < 0:
        msg = (f"{spec.file}: the tip lies too far along +y for the phantom's placement "
               f"(tissue.centre y_t = {0.5 * (b0 + b1):.4g} m); the slider starts at s_y = 0")
        s0 = 0.0
    elif y_hi - y_lo > b1 - b0:
        msg = (f"{spec.file}: the run covers {1e3 * (y_hi - y_lo):.0f} mm of phantom, more "
               f"than the block's {1e3 * (b1 - b0):.0f} mm; its ends lie off the block "
               "(shorten setup.duration)")
    return s0, msg


def _settled_contact(robot: RobotConfig, phantom: PhantomConfig, p_star: np.ndarray,
                     surface_offset: float, x0: np.ndarray) -> np.ndarray:
    """Contact point of the appendage at ``p_star`` sliding steadily on flat tissue."""
    flat = phantom.model_copy(update={
        "nodule": phantom.nodule.model_copy(update={"enabled": False}),
        "surface": phantom.surface.model_copy(update={"bumps": ()}),
    })
    law = ContactLaw.from_phantom(flat, robot.tip.sphere_radius).at(surface_offset=surface_offset)
    r = solve(robot, p_star, contact_law=law, x0=x0)
    if not r.converged:
        return solve(robot, p_star, tip_wrench=np.zeros(6)).contact
    return r.contact


def simulate_continuum_run(robot: RobotConfig, phantom: PhantomConfig, spec: RunSpec, *,
                           seed: int = 0, noise: bool = True, variation: bool = True,
                           law: ContactLaw | None = None,
                           on_sample: Callable[[int], None] | None = None,
                           reality: RealityDraw | None = None) -> RunResult:
    """Simulate one continuum-probe run (scenarios I-III).

    Parameters
    ----------
    robot, phantom : configs
    spec : the run (``spec.scenario`` must be a key of ``phantom.scenarios``)
    seed : experiment seed; with ``spec.seed_key`` it fixes every random draw
    noise : False gives ideal sensors (no noise, bias, drift or quantisation)
    variation : False removes the run-to-run variation of the set-up
    law : contact law for the robot's tip sphere (built from the phantom if None)
    on_sample : called with the number of samples done, for progress bars
    reality : the phantom's drawn reality (default: drawn from ``phantom.reality`` and
        ``seed``; ``none`` draws nothing). ``robot`` is then the config the estimator is
        given, the appendage simulated is :func:`~palpate.sim.reality.true_robot`.

    Returns
    -------
    RunResult with the columns :data:`CONTINUUM_COLUMNS`.
    """
    if reality is None and not phantom.reality.is_none:
        reality = draw_reality(phantom.reality, seed, robot)
    nominal = robot
    if reality is not None:
        robot = true_robot(robot, reality)
    sc = phantom.scenarios[spec.scenario]
    su = phantom.setup
    if law is None:
        law = ContactLaw.from_phantom(phantom, robot.tip.sphere_radius)
    rng_phys, rng_sens = _rngs(seed, spec.seed_key)
    var = _variation(phantom, rng_phys, variation)
    n = su.n_samples
    dt = 1.0 / su.sample_rate
    t = np.arange(n) * dt
    p0 = np.asarray(sc.pressures_atm, dtype=float) * ATM + var["pressure_offset"]
    ps = np.asarray(sc.settled_pressures_atm, dtype=float) * ATM + var["pressure_offset"]
    tau = su.settling_time * var["settling_scale"]
    msgs: list[str] = []

    # the free appendage (no contact) and the settled appendage sliding on flat tissue
    # fix where the run lies on the phantom
    free = solve(robot, p0, tip_wrench=np.zeros(6))
    if not free.converged:
        raise RuntimeError(
            f"{spec.file}: the free appendage at the scenario {spec.scenario} pressures has "
            f"no equilibrium ({Status.describe(free.status)})")
    c_free = free.contact
    c_set = _settled_contact(robot, phantom, ps, var["surface_offset"], free.base_wrench)
    y_lo = min(c_free[1], c_set[1])
    y_hi = max(c_free[1], c_set[1]) + su.slider_speed * t[-1]
    s0, msg = _slider_start(phantom, spec, y_lo, y_hi, var["slider_start"])
    if msg:
        msgs.append(msg)
    pass_x = spec.line_x - c_set[0]
    sy = s0 + su.slider_speed * t
    a, da = approach_offset(t, su.approach_time, su.approach_distance)
    if c_free[2] >= su.surface_height + var["surface_offset"] + a[0]:
        msgs.append(f"{spec.file}: the free tip (z = {c_free[2]:.4g} m) is already in the "
                    f"tissue at t = 0; increase setup.approach_distance "
                    f"({su.approach_distance} m)")

    base = np.full((n, 6), np.nan)
    contact = np.full((n, 3), np.nan)
    frame = np.full((n, 3, 3), np.nan)
    tipw = np.full((n, 6), np.nan)
    fnorm = np.full(n, np.nan)
    delta = np.full(n, np.nan)
    pres = np.empty((n, 3))
    status = np.zeros(n, dtype=np.int64)
    x_prev = free.base_wrench
    c_prev, t_prev = c_free, 0.0
    t_c = None
    substepped = 0
    # a sample whose equilibrium is lost is tried again in sub-steps, each ending at the
    # same sample: its cold start and homotopy are then reused, not repeated
    fallbacks: dict = {}
    # the embedded nut's inner solve starts from the last converged sample's displacement
    nut_prev = np.zeros(3)

    def solve_at(time, x_start, c_start, t_start, k=None, homotopy=True):
        """Equilibrium at ``time`` (sample ``k``'s time, if given) starting from the state
        at ``t_start``."""
        p = pressure_schedule(time, p0, ps, t_c, tau)
        if k is None:
            a_t, da_t = approach_offset(np.array([time]), su.approach_time, su.approach_distance)
            a_t, da_t = a_t[0], da_t[0]
        else:
            a_t, da_t = a[k], da[k]
        bound = law.at(slider_y=s0 + su.slider_speed * time, pass_x=pass_x,
                       surface_offset=var["surface_offset"] + a_t,
                       tissue_velocity=(0.0, -su.slider_speed, da_t),
                       previous_contact=c_start, dt=time - t_start, nut_guess=nut_prev)
        return p, bound, solve(robot, p, contact_law=bound, x0=x_start, fallback_cache=fallbacks,
                               homotopy=homotopy)

    for k in range(n):
        p, bound, r = solve_at(t[k], x_prev, c_prev, t_prev, k)
        if not r.converged and k > 0:
            # quasi-static time continuation: march to t_k in 2, then 4 sub-steps
            for m in SUBSTEPS:
                xs, cs, ts = x_prev, c_prev, t_prev
                for j in range(1, m + 1):
                    tj = t[k] if j == m else t_prev + (t[k] - t_prev) * j / m
                    p, bound, r = solve_at(tj, xs, cs, ts, k if j == m else None,
                                           homotopy=SUBSTEP_HOMOTOPY)
                    if not r.converged:
                        break
                    xs, cs, ts = r.base_wrench, r.contact, tj
                if r.converged:
                    substepped += 1
                    break
        pres[k] = p
        if r.converged:
            base[k] = r.base_wrench
            contact[k] = r.contact
            frame[k] = r.tip_frame
            tipw[k] = r.tip_wrench
            ev = bound.evaluate(contact[k], frame[k])
            fnorm[k] = ev.normal_force
            delta[k] = max(ev.indentation, 0.0)
            x_prev, c_prev, t_prev = base[k], contact[k], t[k]
            nut_prev = ev.nodule_displacement
            if t_c is None and ev.normal_force > 0.0:
                t_c = t[k]
        else:
            status[k] = int(r.status) or int(Status.NOT_CONVERGED)
        if on_sample is not None:
            on_sample(k + 1)

    ok = status == 0
    in_contact = ok & (fnorm > 0.0)
    if not in_contact.any():
        lowest = np.nanmax(contact[:, 2]) if ok.any() else float("nan")
        msgs.append(f"{spec.file}: the probe never reached the tissue (lowest contact point "
                    f"z = {lowest:.4g} m, surface at h = {su.surface_height} m)")
    x_t = contact[:, 0] + pass_x
    y_t = contact[:, 1] + sy
    off = in_contact & _off_block(phantom, x_t, y_t)

    # sensors: a fixed order of draws from the sensor generator
    ideal = not noise
    base_in, tip_in, pres_in = base, tipw, pres
    if reality is not None:  # what the true sensors see (docs/simulator.md §7)
        base_in, tip_in, pres_in, real_info = apply_run_reality(
            nominal, reality, seed, spec.seed_key, t, base, pres, frame, tipw, noise)
    base_m, base_sat = ft_sensor(base_in, phantom.sensors.base, rng_sens, t, ideal)
    tip_true = np.full((n, 6), np.nan)
    tip_true[ok] = tip_sensor_reading(robot, contact[ok], frame[ok], tip_in[ok])
    tip_m, tip_sat = ft_sensor(tip_true, phantom.sensors.tip, rng_sens, t, ideal)
    p_m, p_sat = pressure_transmitter(pres_in, phantom.sensors.pressure, rng_sens, ideal)
    sat = ok & (base_sat | tip_sat | p_sat)
    status[sat] = int(Status.SATURATED)
    status[off & (status == 0)] = OFF_PHANTOM
    bad = ~ok
    for arr in (base_m, tip_m, p_m):
        arr[bad] = np.nan

    kz, ky = secant_stiffness(contact, tipw, su.surface_height, in_contact)
    # undeformed surface below the plane at (x_t, y_t) of c: bumps, seating offset, approach
    e_true = np.full(n, np.nan)
    e_true[ok] = (surface_height_map(phantom, x_t[ok], y_t[ok]) + var["surface_offset"]
                  + a[ok])

    cols: dict[str, np.ndarray] = {"t": t, "slider_y": sy}
    for j in range(3):
        cols[f"p{j + 1}"] = p_m[:, j]
    for j, key in enumerate(_WRENCH):
        cols[f"base_{key}"] = base_m[:, j]
    for j, key in enumerate(_WRENCH):
        cols[f"tip_{key}"] = tip_m[:, j]
    cols["sim_status"] = status
    _truth_columns(cols, contact, tipw, kz, ky, e_true, delta)
    for j in range(3):
        cols[f"true_p{j + 1}"] = np.where(ok, pres[:, j], np.nan)

    info = _info(spec, status, var, s0, t_c, in_contact, off, pass_x)
    info["substepped_samples"] = substepped
    info["free_tip"] = c_free.tolist()
    info["settled_tip"] = c_set.tolist()
    if reality is not None:
        info["reality"] = real_info
    _emit(msgs, off, spec)
    return RunResult(spec, cols, info, msgs)


def simulate_rigid_run(phantom: PhantomConfig, spec: RunSpec, *, seed: int = 0,
                       noise: bool = True, variation: bool = True,
                       on_sample: Callable[[int], None] | None = None) -> RunResult:
    """Simulate one rigid-probe run (scenario IV).

    The probe is vertical and rigid; its contact point (sphere bottom) is held at
    ``(position, h + indentation)`` in the base frame after being lowered during the
    approach, while the phantom slides under it. Its tip sensor reads in the base
    axes about an origin ``rigid_probe.sensor_offset`` above the contact point.

    Returns
    -------
    RunResult with the columns :data:`RIGID_COLUMNS`.
    """
    if spec.indentation is None or not spec.indentation > 0:
        raise ValueError(f"{spec.file}: a rigid run needs a positive indentation")
    if phantom.nodule.enabled and spec.indentation >= phantom.nodule.depth:
        raise ValueError(f"{spec.file}: indentation {spec.indentation} m reaches nodule.depth "
                         f"({phantom.nodule.depth} m); the rigid probe would cut into the nut")
    su, rp = phantom.setup, phantom.rigid_probe
    rng_phys, rng_sens = _rngs(seed, spec.seed_key)
    var = _variation(phantom, rng_phys, variation)
    n = su.n_samples
    t = np.arange(n) / su.sample_rate
    msgs: list[str] = []
    s0, msg = _slider_start(phantom, spec, rp.position[1],
                            rp.position[1] + su.slider_speed * t[-1], var["slider_start"])
    if msg:
        msgs.append(msg)
    sy = s0 + su.slider_speed * t
    a, _ = approach_offset(t, su.approach_time, su.approach_distance)
    h = su.surface_height
    commanded = np.empty((n, 3))
    commanded[:, 0], commanded[:, 1] = rp.position
    commanded[:, 2] = h + spec.indentation - a
    c = commanded.copy()
    c[:, 2] += var["indentation_offset"]
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    pass_x = spec.line_x - rp.position[0]
    law = ContactLaw.from_phantom(phantom, rp.sphere_radius)
    out = np.empty((n, NOUT))
    # contact_batch sets s_y and the plane per sample; pass_x comes from the bound law
    contact_batch(c, R, law.at(pass_x=pass_x).P, law.bumps, np.ascontiguousarray(sy),
                  np.full(n, h + var["surface_offset"]), out)
    tipw = out[:, :6].copy()
    fn = out[:, OUT_FN]
    in_contact = fn > 0.0
    # sensor origin sensor_offset above c, base axes: tau = M_t + (c - o_s) x F
    tip_true = rigid_probe_reading_from_load(tipw, rp.sensor_offset)
    tip_m, tip_sat = ft_sensor(tip_true, phantom.sensors.tip, rng_sens, t, not noise)
    status = np.zeros(n, dtype=np.int64)
    status[tip_sat] = int(Status.SATURATED)
    x_t, y_t = c[:, 0] + pass_x, c[:, 1] + sy
    off = in_contact & _off_block(phantom, x_t, y_t)
    status[off & (status == 0)] = OFF_PHANTOM
    if not in_contact.any():
        msgs.append(f"{spec.file}: the rigid probe never reached the tissue")
    kz, ky = secant_stiffness(c, tipw, h, in_contact)
    e_true = surface_height_map(phantom, x_t, y_t) + var["surface_offset"]

    cols: dict[str, np.ndarray] = {"t": t, "slider_y": sy}
    for j, key in enumerate("xyz"):
        cols[f"probe_{key}"] = commanded[:, j]
    for j, key in enumerate(_WRENCH):
        cols[f"tip_{key}"] = tip_m[:, j]
    cols["sim_status"] = status
    _truth_columns(cols, c, tipw, kz, ky, e_true, np.maximum(out[:, OUT_DELTA], 0.0))
    if on_sample is not None:
        on_sample(n)
    info = _info(spec, status, var, s0, float(t[np.argmax(in_contact)]) if in_contact.any()
                 else None, in_contact, off, pass_x)
    _emit(msgs, off, spec)
    return RunResult(spec, cols, info, msgs)


def _truth_columns(cols, contact, tipw, kz, ky, e_true, delta):
    for j, key in enumerate("xyz"):
        cols[f"true_p{key}"] = contact[:, j]
    for j, key in enumerate(_WRENCH):
        cols[f"true_{key}"] = tipw[:, j]
    cols["true_kz"] = kz
    cols["true_ky"] = ky
    cols["true_surface"] = e_true
    cols["true_indentation"] = delta


def _info(spec, status, var, s0, t_c, in_contact, off, pass_x) -> dict:
    return {
        "pass_x": float(pass_x),
        "samples": int(status.size),
        "invalid_samples": int(np.count_nonzero(status)),
        "solver_failures": int(np.count_nonzero((status != 0) & (status != int(Status.SATURATED))
                                                & (status != OFF_PHANTOM))),
        "saturated_samples": int(np.count_nonzero(status == int(Status.SATURATED))),
        "off_phantom_samples": int(np.count_nonzero(off)),
        "contact_samples": int(np.count_nonzero(in_contact)),
        "contact_time": None if t_c is None else float(t_c),
        "slider_start": float(s0),
        "variation": {k: (v.tolist() if isinstance(v, np.ndarray) else float(v))
                      for k, v in var.items()},
    }


def _emit(msgs: list[str], off: np.ndarray, spec: RunSpec) -> None:
    if off.any():
        msgs.append(f"{spec.file}: {int(off.sum())} contact samples lie outside the tissue "
                    f"block (sim_status {OFF_PHANTOM})")
    for m in msgs:
        warnings.warn(m, SimulationWarning, stacklevel=3)
