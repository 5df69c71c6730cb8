"""The paper's experiment in software: every run of a probing set, and its manifest.

:func:`run_experiment` plans the runs (scenarios × repeats × passes, and the rigid
probe's indentations), simulates them (:mod:`palpate.sim.runs`) and returns them with
their :class:`~palpate.io.manifest.Manifest` (docs/interfaces.md). Given the seed, the
runs are the same bit for bit. Writing them is the app's job
(:func:`palpate.app.simulate.simulate_experiment`).
"""

from __future__ import annotations

import time
import warnings
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .._version import __version__
from ..config import ConfigError, RobotConfig, load_robot
from ..io.manifest import MANIFEST_FORMAT, Manifest, ManifestRun
from .parallel import resolve_workers, simulate_runs
from .phantom import RIGID_SCENARIO, PhantomConfig, check_rigid_probe_clearance, load_phantom
from .reality import RealityConfig, draw_reality, load_reality, true_robot
from .runs import OFF_PHANTOM, RunResult, RunSpec, SimulationWarning
from .sensors import noise_from_sensors

__all__ = [
    "ExperimentRuns",
    "SimulationInputError",
    "plan_runs",
    "run_experiment",
]


class SimulationInputError(ValueError):
    """Arguments of an experiment that cannot be simulated (unknown scenario, ...)."""


@dataclass
class ExperimentRuns:
    """What :func:`run_experiment` simulated.

    Attributes
    ----------
    manifest : the experiment's :class:`~palpate.io.manifest.Manifest`
    runs : the :class:`RunResult` of each run (columns in memory), manifest order
    summary : counts over all runs (samples, invalid, solver failures, saturated, off the
        block, runs without contact)
    warnings : one line per problem met (no contact, off the block, ...)
    elapsed : wall time [s]
    """

    manifest: Manifest
    runs: list[RunResult]
    summary: dict
    warnings: list[str] = field(default_factory=list)
    elapsed: float = 0.0


def _mm(x: float) -> str:
    """Millimetres for a file name: 0.0004 -> "0.4", -0.004 -> "-4", -0.0 -> "0"."""
    v = round(x * 1e3, 6)
    return f"{v if v != 0 else 0.0:g}"


def _scenario_code(name: str) -> int:
    # stable across processes (unlike hash()): adding a scenario leaves the others' seeds
    return zlib.crc32(name.encode("utf-8"))


def _lines(phantom: PhantomConfig, passes: int) -> list[float]:
    x0 = phantom.nodule.centre[0] if phantom.nodule.enabled else phantom.tissue.centre[0]
    sp = phantom.setup.pass_spacing
    return [x0 + (k - (passes - 1) / 2.0) * sp for k in range(passes)]


def plan_runs(phantom: PhantomConfig, scenarios=("I", "II", "III", "IV"), repeats: int = 3,
              passes: int = 1) -> list[RunSpec]:
    """The runs of an experiment, in manifest order.

    Continuum scenarios give ``repeats × passes`` runs each, the rigid probe (``"IV"``)
    ``repeats × passes × len(rigid_probe.indentations)``. Passes follow phantom lines
    ``x_t`` spaced ``setup.pass_spacing`` apart, centred on the nodule.

    Raises
    ------
    SimulationInputError
        Unknown scenario, or repeats / passes below 1.
    ConfigError
        Scenario IV is planned and a rigid-probe indentation reaches the nodule.
    """
    if not isinstance(repeats, int) or repeats < 1:
        raise SimulationInputError(f"repeats must be a positive integer, got {repeats!r}")
    if not isinstance(passes, int) or passes < 1:
        raise SimulationInputError(f"passes must be a positive integer, got {passes!r}")
    if isinstance(scenarios, str):
        scenarios = (scenarios,)
    names = list(dict.fromkeys(scenarios))
    if not names:
        raise SimulationInputError("no scenario to simulate")
    known = phantom.scenario_names
    for s in names:
        if s not in known:
            raise SimulationInputError(f"unknown scenario {s!r}; the phantom config has "
                                       f"{', '.join(known)}")
    if RIGID_SCENARIO in names:
        check_rigid_probe_clearance(phantom)
    lines = _lines(phantom, passes)
    specs: list[RunSpec] = []
    for s in names:
        code = _scenario_code(s)
        for rep in range(1, repeats + 1):
            for k, lx in enumerate(lines):
                if s == RIGID_SCENARIO:
                    for j, d in enumerate(phantom.rigid_probe.indentations):
                        specs.append(RunSpec(f"{s}-r{rep}-x{_mm(lx)}-d{_mm(d)}.csv"
                                             if passes > 1 else f"{s}-r{rep}-d{_mm(d)}.csv",
                                             s, rep, "rigid", lx, (code, rep, k, j + 1), d))
                else:
                    specs.append(RunSpec(f"{s}-r{rep}-x{_mm(lx)}.csv", s, rep, "continuum",
                                         lx, (code, rep, k, 0)))
    return specs


def _manifest_entry(res: RunResult, phantom: PhantomConfig) -> ManifestRun:
    s = res.spec
    e = {"file": s.file, "scenario": s.scenario, "repeat": s.repeat, "probe": s.probe,
         "pass_x": res.info["pass_x"], "line_x": s.line_x}
    if s.probe == "continuum":
        sc = phantom.scenarios[s.scenario]
        e["pressures_atm"] = list(sc.pressures_atm)
        e["settled_pressures_atm"] = list(sc.settled_pressures_atm)
    else:
        e["indentation"] = s.indentation
    for k in ("samples", "invalid_samples", "solver_failures", "saturated_samples",
              "off_phantom_samples", "contact_samples", "contact_time", "slider_start",
              "variation"):
        e[k] = res.info[k]
    if "reality" in res.info:
        e["reality"] = res.info["reality"]
    return ManifestRun(**e)


def run_experiment(scenarios=("I", "II", "III", "IV"), repeats: int = 3, passes: int = 1,
                   seed: int = 0, noise: bool = True,
                   phantom: PhantomConfig | str | Path | None = None,
                   robot: RobotConfig | str | Path | None = None, variation: bool = True,
                   progress: Callable[[int, int, str], None] | None = None,
                   workers: int | None = 1,
                   reality: RealityConfig | str | Path | None = None) -> ExperimentRuns:
    """Simulate the paper's probing experiment; return the runs and their manifest.

    Writes nothing: :func:`palpate.app.simulate.simulate_experiment` writes the run files
    and ``manifest.json``.

    Parameters
    ----------
    scenarios : continuum scenarios (keys of ``phantom.scenarios``, e.g. I, II, III)
        and/or ``"IV"`` for the rigid probe
    repeats : runs per scenario and pass
    passes : lateral passes (phantom lines x_t) per scenario, for 2D maps
    seed : fixes every random draw; the same seed gives the same runs bit for bit
    noise : False: ideal sensors (no noise, bias, drift, quantisation)
    phantom : a :class:`PhantomConfig`, a TOML path or a built-in name (default the
        paper's set-up, ``"phantom"``)
    robot : a :class:`RobotConfig`, a TOML path or a built-in name (default
        ``"stiff-flop"``)
    variation : False: no run-to-run variation of the set-up (repeats then differ only
        by sensor noise)
    progress : called as ``progress(done_samples, total_samples, run_file)``
    workers : processes that simulate runs side by side (None: every core; 1: this
        process alone). The runs are the same bit for bit whatever the count.
    reality : replaces the phantom's ``[reality]`` table: a
        :class:`~palpate.sim.reality.RealityConfig`, ``"none"``, a preset name
        (``"tmtdyn"``) or a TOML file with a ``[reality]`` table (docs/simulator.md §7).
        None keeps the phantom's. The manifest's robot stays the given (nominal) config.

    Returns
    -------
    ExperimentRuns

    Raises
    ------
    ConfigError
        A robot or phantom config that cannot be used (names the file and key).
    SimulationInputError
        Unknown scenario, repeats or passes below 1.

    Warns
    -----
    SimulationWarning
        One per problem met (a run without contact, contact off the block, ...).
    """
    t_start = time.perf_counter()
    if not isinstance(phantom, PhantomConfig):
        phantom = load_phantom("phantom" if phantom is None else phantom)
    if not isinstance(robot, RobotConfig):
        robot = load_robot("stiff-flop" if robot is None else robot)
    if reality is not None:
        phantom = phantom.model_copy(update={"reality": load_reality(reality)})
    if robot.tip.sphere_radius <= 0 and any(s != RIGID_SCENARIO for s in scenarios):
        raise ConfigError("robot: [tip.sphere_radius] must be positive to touch the phantom")
    specs = plan_runs(phantom, scenarios, repeats, passes)
    n = phantom.setup.n_samples
    total = n * len(specs)

    k = resolve_workers(workers, len(specs))
    done = [0] * len(specs)

    def tick(i: int, samples: int) -> None:
        if progress is None or samples <= done[i]:
            return
        first = done[i] == 0
        done[i] = samples
        if samples % 25 == 0 or first or samples >= n:  # a redraw per sample would cost more
            progress(sum(done), total, specs[i].file)

    if progress is not None:
        progress(0, total, specs[0].file if specs else "")
    results = simulate_runs(robot, phantom, specs, seed=seed, noise=noise, variation=variation,
                            workers=k, progress=tick)
    msgs: list[str] = [m for r in results for m in r.warnings]
    if progress is not None:
        progress(total, total, "simulated")

    summary = {
        "runs": len(results),
        "samples": int(sum(r.info["samples"] for r in results)),
        "invalid_samples": int(sum(r.info["invalid_samples"] for r in results)),
        "solver_failures": int(sum(r.info["solver_failures"] for r in results)),
        "saturated_samples": int(sum(r.info["saturated_samples"] for r in results)),
        "off_phantom_samples": int(sum(r.info["off_phantom_samples"] for r in results)),
        "runs_without_contact": int(sum(r.info["contact_samples"] == 0 for r in results)),
    }
    su = phantom.setup
    manifest = Manifest(
        format=MANIFEST_FORMAT,
        generator=f"palpate {__version__} (palpate.sim)",
        seed=int(seed),
        noise=bool(noise),
        variation=bool(variation),
        robot=_with_twin_noise(robot, phantom, noise).model_dump(mode="json", exclude_none=True),
        phantom=phantom.to_dict(),
        surface_height=su.surface_height,
        slider_speed=su.slider_speed,
        sample_rate=su.sample_rate,
        nodule=({"x_t": phantom.nodule.centre[0], "y_t": phantom.nodule.centre[1]}
                if phantom.nodule.enabled else None),
        sim_status={"0": "valid", "1-6": "shooting failed (palpate.rod.Status)",
                    "7": "a sensor saturated", str(OFF_PHANTOM): "contact off the block"},
        summary=summary,
        runs=[_manifest_entry(r, phantom) for r in results],
        **_reality_record(phantom, robot, seed),
    )
    for m in msgs:
        warnings.warn(m, SimulationWarning, stacklevel=2)
    return ExperimentRuns(manifest, results, summary, msgs, time.perf_counter() - t_start)


def _reality_record(phantom: PhantomConfig, robot: RobotConfig, seed: int) -> dict:
    """The manifest's ``reality`` key (nothing for ``none``): the table, the phantom's draw
    and the true appendage simulated (the runs' own draws are in ``runs[].reality``)."""
    if phantom.reality.is_none:
        return {}
    d = draw_reality(phantom.reality, seed, robot)
    return {"reality": {"config": phantom.reality.model_dump(mode="json", exclude_none=True),
                        "drawn": d.to_dict(),
                        "true_robot": true_robot(robot, d).model_dump(mode="json", exclude_none=True)}}


def _with_twin_noise(robot: RobotConfig, phantom: PhantomConfig, noise: bool) -> RobotConfig:
    """The robot as the manifest records it: with the ``[noise]`` table of the twin's
    sensors (exact zeros for ideal sensors), which are the truth for a twin run."""
    nz = noise_from_sensors(phantom.sensors)
    if not noise:
        nz = nz.model_copy(update={"base_std": (0.0,) * 6, "pressure_std": (0.0,) * 3,
                                   "base_bias_std": (0.0,) * 6, "pressure_bias_std": (0.0,) * 3})
    return robot.model_copy(update={"noise": nz})
