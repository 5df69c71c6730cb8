"""Uncertainty coverage under a ``[reality]``, and a model-error term fitted on other runs.

Usage: python benchmarks/coverage_reality.py DEV_DIR TEST_DIR [--every M]

Both are `palpate simulate` directories made with the same ``--reality`` and different
seeds. On TEST_DIR's continuum runs, the samples in contact (valid, true indentation > 0):
the fraction whose true contact point and tip force lie within 1σ and 2σ of the estimate,
per component, (a) with the manifest's robot (the nominal config and the twin's datasheet
``[noise]``) and (b) with ``model_position_cov`` / ``model_tip_force_cov`` added to its
``[noise]``: the second moment (bias included) of the estimate's error on DEV_DIR's
contact samples (fitted there, never on TEST_DIR). Prints a Markdown table (docs/simulator.md §7.4).
"""

from __future__ import annotations

import json
import os
import platform
import sys
from pathlib import Path

import numpy as np

from palpate.config import robot_from_dict
from palpate.rod import estimate
from palpate.rod.uncertainty import UncertaintyFlag, estimate_uncertainty

BASE = [f"base_{k}" for k in ("fx", "fy", "fz", "mx", "my", "mz")]
NAMES = ("px", "py", "pz", "fx", "fy", "fz")


def _runs(d: Path, every: int):
    man = json.loads((d / "manifest.json").read_text())
    robot = robot_from_dict(man["robot"], f"{d}/manifest.json [robot]")
    for run in man["runs"]:
        if run["probe"] != "continuum":
            continue
        a = np.genfromtxt(d / run["file"], delimiter=",", names=True)
        ok = (a["sim_status"] == 0) & (a["true_indentation"] > 0)
        idx = np.flatnonzero(ok)[::every]
        W = np.stack([a[k] for k in BASE], 1)[idx]
        P = np.stack([a[f"p{j}"] for j in (1, 2, 3)], 1)[idx]
        T = np.stack([a[f"true_{k}"] for k in NAMES], 1)[idx]
        yield robot, run["scenario"], W, P, T


def model_error(dev: Path, every: int):
    errs = []
    for robot, _, W, P, T in _runs(dev, every):
        e = estimate(robot, W, P)
        g = e.status == 0
        errs.append(np.concatenate([e.contact, e.tip_wrench[:, :3]], 1)[g] - T[g])
    E = np.concatenate(errs)
    C = E.T @ E / E.shape[0]  # second moment: a user does not know the bias either
    return C[:3, :3], C[3:, 3:], int(E.shape[0])


def coverage(test: Path, every: int, model=None):
    z_all, by = [], {}
    for robot, sc, W, P, T in _runs(test, every):
        nz = robot.noise
        if model is not None:
            nz = nz.model_copy(update={"model_position_cov": tuple(map(tuple, model[0])),
                                       "model_tip_force_cov": tuple(map(tuple, model[1]))})
        u = estimate_uncertainty(robot, W, P, nz)
        good = u.flag == UncertaintyFlag.OK
        z = np.abs(u.values[:, :6] - T) / u.std[:, :6]
        by.setdefault(sc, []).append(z[good])
        z_all.append(z[good])
    by["all"] = z_all
    return {s: np.concatenate(v) for s, v in by.items()}


def main(dev: str, test: str, every: int = 1) -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    Cp, Cf, n = model_error(Path(dev), every)
    print(f"model error fitted on {Path(dev).name} ({n} contact samples): position σ "
          f"{np.round(1e3 * np.sqrt(np.diag(Cp)), 2).tolist()} mm, force σ "
          f"{np.round(np.sqrt(np.diag(Cf)), 3).tolist()} N; scored on {Path(test).name}\n")
    print("| [noise] | scenario | samples | within | " + " | ".join(NAMES) + " |")
    print("|---" * (4 + len(NAMES)) + "|")
    for label, model in (("datasheet", None), ("+ model error", (Cp, Cf))):
        cov = coverage(Path(test), every, model)
        for sc, z in cov.items():
            for k, nominal in ((1, 68.3), (2, 95.4)):
                cells = " | ".join(f"{100 * np.mean(z[:, j] <= k):.1f}" for j in range(len(NAMES)))
                lead = f"| {label} | {sc} | {z.shape[0]} |" if k == 1 else "| | | |"
                print(f"{lead} {k}σ ({nominal}) | {cells} |")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dev_dir")
    ap.add_argument("test_dir")
    ap.add_argument("--every", type=int, default=1)
    a = ap.parse_args()
    main(a.dev_dir, a.test_dir, a.every)
    sys.exit(0)
