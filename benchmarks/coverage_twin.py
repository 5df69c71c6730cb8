"""Coverage of the per-sample uncertainty on twin runs: how often the truth is within kσ.

Usage: python benchmarks/coverage_twin.py SIM_DIR [--redraw K] [--every M]

SIM_DIR is a `palpate simulate` output directory. With ``--redraw K`` (for a directory
simulated with ``--no-noise``, whose readings are the true ones) each run's readings are
drawn afresh K times with the twin's own sensor models (palpate.sim.sensors; each draw a
new per-run bias), on every M-th sample: the per-run bias then averages over K·runs
draws instead of a handful.

For every continuum run: estimate with uncertainty (the manifest's robot, with the twin's
[noise] table), then the fraction of valid samples whose true contact point and tip load
(true_* columns) lie within 1σ and 2σ of the estimate, per component, per scenario.
Flagged (nonlinear) samples are counted separately. Prints a Markdown table
(docs/uncertainty.md carries the latest one).
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

import numpy as np

from palpate.config import robot_from_dict, validate_config
from palpate.rod.uncertainty import OUTPUT_NAMES, UncertaintyFlag, estimate_uncertainty
from palpate.sim.phantom import PhantomConfig
from palpate.sim.sensors import ft_sensor, noise_from_sensors, pressure_transmitter

TRUE = [f"true_{n}" for n in ("px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz")]
BASE = [f"base_{k}" for k in ("fx", "fy", "fz", "mx", "my", "mz")]


def read_csv(path: Path) -> dict[str, np.ndarray]:
    a = np.genfromtxt(path, delimiter=",", names=True)
    return {n: a[n] for n in a.dtype.names}


def main(sim_dir: str, redraw: int = 0, every: int = 1) -> None:
    d = Path(sim_dir)
    man = json.loads((d / "manifest.json").read_text())
    robot = robot_from_dict(man["robot"], "manifest [robot]")
    sensors = validate_config(PhantomConfig, man["phantom"], "manifest [phantom]").sensors
    if redraw:
        if man["noise"]:
            raise SystemExit("--redraw needs a directory simulated with --no-noise")
        robot = robot.model_copy(update={"noise": noise_from_sensors(sensors)})
    rng = np.random.default_rng(man["seed"] + 1)
    by_sc: dict[str, list] = {}
    for run in man["runs"]:
        sc = run["scenario"]
        if sc == "IV":
            continue
        c = read_csv(d / run["file"])
        ok = c["sim_status"] == 0
        W = np.stack([c[k] for k in BASE], 1)[ok]
        P = np.stack([c[f"p{j}"] for j in (1, 2, 3)], 1)[ok]
        truth = np.stack([c[k] for k in TRUE], 1)[ok]
        if not redraw:
            by_sc.setdefault(sc, []).append((estimate_uncertainty(robot, W, P), truth))
            continue
        t = c["t"][ok]
        sel = slice(None, None, every)
        for _ in range(redraw):
            Wn = ft_sensor(W, sensors.base, rng, t)[0][sel]
            Pn = pressure_transmitter(P, sensors.pressure, rng)[0][sel]
            by_sc.setdefault(sc, []).append((estimate_uncertainty(robot, Wn, Pn), truth[sel]))
    print(f"machine: {platform.machine()} {platform.processor() or ''} python {platform.python_version()}")
    print(f"sim dir: {d.name}, seed {man['seed']}, noise {man['noise']}, variation {man['variation']}"
          + (f"; readings redrawn {redraw}x per run on every {every}th sample" if redraw else "") + "\n")
    head = " | ".join(OUTPUT_NAMES)
    print(f"| scenario | {'draws' if redraw else 'runs'} | samples | flagged | within | {head} |")
    print("|---" * (5 + len(OUTPUT_NAMES)) + "|")
    for sc in sorted(by_sc) + ["all"]:
        items = [x for s in sorted(by_sc) for x in by_sc[s]] if sc == "all" else by_sc[sc]
        z = np.concatenate([np.abs(u.values - t) / u.std for u, t in items])
        flag = np.concatenate([u.flag for u, _ in items])
        good = flag == UncertaintyFlag.OK
        nflag = int(np.sum(flag == UncertaintyFlag.NONLINEAR))
        for k, nominal in ((1, 68.3), (2, 95.4)):
            cov = [100 * np.mean(z[good, j] <= k) for j in range(len(OUTPUT_NAMES))]
            cells = " | ".join(f"{x:.1f}" for x in cov)
            lead = f"| {sc} | {len(items)} | {int(good.sum())} | {nflag} |" if k == 1 else "| | | | |"
            print(f"{lead} {k}σ ({nominal}) | {cells} |")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sim_dir")
    ap.add_argument("--redraw", type=int, default=0)
    ap.add_argument("--every", type=int, default=1)
    a = ap.parse_args()
    main(a.sim_dir, a.redraw, a.every)
