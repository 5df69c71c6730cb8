"""Kalman filter / RTS smoother against today's moving average, on twin runs (true_* columns).

Usage: python benchmarks/smoothing_twin.py SIM_DIR [--window 25] [--settle 2.0]

Per continuum run: the per-sample estimate with covariance (twin [noise] table), then
  raw        the per-sample estimate;
  MA centred the imaging default, a centred moving average of ``window`` samples (lag 0);
  MA causal  a trailing moving average of ``window`` samples (lag (window-1)/2);
  Kalman     the causal random-walk filter tuned to the same lag (window-1)/2;
  RTS        the offline smoother on the same model.
Errors against the truth: RMS of the tip force error |F_t - F_true| [N] and of the contact
point error [m], over all valid samples; and the same after removing each run's mean error
("scatter": the per-run sensor bias passes through every smoother unchanged and would
hide the differences). "settled": only samples after ``--settle`` seconds, past the
approach and contact transient that the imaging trims anyway. Prints Markdown tables
(docs/uncertainty.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from palpate.config import robot_from_dict
from palpate.estimation.onset import moving_average
from palpate.filtering.estimates import smooth_estimates
from palpate.rod.uncertainty import estimate_uncertainty

TRUE = [f"true_{n}" for n in ("px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz")]
BASE = [f"base_{k}" for k in ("fx", "fy", "fz", "mx", "my", "mz")]


def trailing_average(x: np.ndarray, w: int) -> np.ndarray:
    """Causal moving average of the last w samples (fewer at the start)."""
    cs = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    i = np.arange(1, x.shape[0] + 1)
    lo = np.maximum(0, i - w)
    return (cs[i] - cs[lo]) / (i - lo)[:, None]


def main(sim_dir: str, window: int, settle: float) -> None:
    d = Path(sim_dir)
    man = json.loads((d / "manifest.json").read_text())
    robot = robot_from_dict(man["robot"], "manifest [robot]")
    lag = (window - 1) / 2
    names = ["raw", f"MA centred {window}", f"MA causal {window}", f"Kalman (lag {lag:g})",
             f"RTS (lag {lag:g})", f"RTS (lag {lag / 2:g})"]
    acc = {k: {n: {"f": [], "c": [], "fs": [], "cs": []} for n in names} for k in ("all", "settled")}
    for run in man["runs"]:
        if run["scenario"] == "IV":
            continue
        a = np.genfromtxt(d / run["file"], delimiter=",", names=True)
        ok = a["sim_status"] == 0
        W = np.stack([a[k] for k in BASE], 1)[ok]
        P = np.stack([a[f"p{j}"] for j in (1, 2, 3)], 1)[ok]
        truth = np.stack([a[k] for k in TRUE], 1)[ok]
        t = a["t"][ok]
        u = estimate_uncertainty(robot, W, P)
        est = {
            names[0]: u.values,
            names[1]: moving_average(u.values, window),
            names[2]: trailing_average(u.values, window),
            names[3]: smooth_estimates(t, u, "kalman", lag)[0],
            names[4]: smooth_estimates(t, u, "rts", lag)[0],
            names[5]: smooth_estimates(t, u, "rts", lag / 2)[0],
        }
        for part, sel in (("all", slice(None)), ("settled", t >= t[0] + settle)):
            for n, v in est.items():
                e = (v - truth)[sel]
                ef, ec = e[:, 3:6], e[:, 0:3]
                a_ = acc[part][n]
                a_["f"].append(np.sum(ef**2, axis=1))
                a_["c"].append(np.sum(ec**2, axis=1))
                a_["fs"].append(np.sum((ef - ef.mean(0)) ** 2, axis=1))
                a_["cs"].append(np.sum((ec - ec.mean(0)) ** 2, axis=1))
    print(f"sim dir: {d.name}, seed {man['seed']}, {sum(len(x) for x in acc['all']['raw']['f'])} samples")
    for part in ("all", "settled"):
        print(f"\n{part}{f' (t >= {settle:g} s)' if part == 'settled' else ''}:\n")
        print("| method | RMS force error [mN] | RMS contact error [mm] | force scatter [mN] | contact scatter [mm] |")
        print("|---|---|---|---|---|")
        for n in names:
            r = {k: np.sqrt(np.mean(np.concatenate(v))) for k, v in acc[part][n].items()}
            print(f"| {n} | {1e3 * r['f']:.2f} | {1e3 * r['c']:.3f} | {1e3 * r['fs']:.2f} | {1e3 * r['cs']:.3f} |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sim_dir")
    ap.add_argument("--window", type=int, default=25)
    ap.add_argument("--settle", type=float, default=2.0)
    a = ap.parse_args()
    main(a.sim_dir, a.window, a.settle)
