"""The twin's estimation errors under a ``[reality]`` against the real rig's (issue 18).

Simulates scenarios I-III (and IV for the paper's figures) with ``--reality`` (default
``tmtdyn``), estimates every continuum run with the manifest's robot (the nominal config
the estimator is given) and prints, per scenario and over all, on the samples in contact
(``sim_status`` 0, true indentation > 0): the mean tip-position error [mm] and the mean
|tip-force error| over the mean |true tip force| [%], the real rig's measures
(docs/validation.md: 2.7-4.4 mm, 23-25 %). Then images the runs (benchmarks/
calibrate_twin.py: the paper's Fig. 9 rises, the k* ratio, Table I MSTDs).

Usage::

    python benchmarks/reality_twin.py [--reality tmtdyn] [--seed 5] [--repeats 3]
        [--passes 1] [--only EFFECT ...] [--no-image] [--keep DIR]

``--only KEY`` keeps only those keys of the reality table (the others at ``none``): the
share of each effect.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

TARGET = {"position_mm": (2.5, 6.0), "force_pct": (15.0, 35.0)}
#: which keys make up each effect, for --only
EFFECTS = {
    "modulus": ("youngs_modulus_scale", "youngs_modulus_rel_std", "stiffening", "stiffening_std"),
    "tip_mass": ("tip_mass", "tip_mass_std"),
    "force_gain": ("base_force_gain", "base_force_gain_run_std"),
    "moment_gain": ("base_moment_gain", "base_moment_gain_rel_std"),
    "base_noise": ("base_noise_std", "base_bias_std", "base_drift_std"),
    "pressure": ("pressure_gain_rel_std", "pressure_offset_std", "pressure_noise_std"),
    "lines": ("line_force", "line_force_std"),
    "mount": ("mount_tilt_std", "mount_yaw_std"),
    "sync": ("sync_lag_max",),
}


def run_errors(robot, runs, oracle=None) -> dict:
    """Per scenario: (position errors [m], force errors [N], |true force| [N]) on contact samples.

    ``oracle`` = (reality config, seed): estimate instead with the true robot from readings
    the drawn sensor effects are undone from (:func:`palpate.sim.reality.invert_reality`):
    the floor a perfect calibration would reach.
    """
    from palpate.rod import estimate
    from palpate.sim.reality import draw_reality, draw_run_reality, invert_reality, true_robot

    out: dict = {}
    if oracle is not None:
        draw = draw_reality(oracle[0], oracle[1], robot)
        est_robot = true_robot(robot, draw)
    for r in runs:
        if r.spec.probe != "continuum":
            continue
        c = r.columns
        ok = (c["sim_status"] == 0) & (c["true_indentation"] > 0)
        if not ok.any():
            continue
        W = np.stack([c[f"base_{k}"] for k in ("fx", "fy", "fz", "mx", "my", "mz")], 1)[ok]
        P = np.stack([c[f"p{j}"] for j in (1, 2, 3)], 1)[ok]
        if oracle is None:
            e = estimate(robot, W, P)
        else:
            run = draw_run_reality(oracle[0], draw, oracle[1], r.spec.seed_key)
            e = estimate(est_robot, *invert_reality(W, P, c["t"][ok], draw, run))
        good = e.status == 0
        cp = np.stack([c[f"true_p{k}"] for k in "xyz"], 1)[ok][good]
        F = np.stack([c[f"true_f{k}"] for k in "xyz"], 1)[ok][good]
        acc = out.setdefault(r.spec.scenario, [[], [], [], 0])
        acc[0].append(np.linalg.norm(e.contact[good] - cp, axis=1))
        acc[1].append(np.linalg.norm(e.tip_wrench[good, :3] - F, axis=1))
        acc[2].append(np.linalg.norm(F, axis=1))
        acc[3] += int(np.count_nonzero(~good))
    return {s: tuple(np.concatenate(v) for v in a[:3]) + (a[3],) for s, a in out.items()}


def summarise(errs: dict) -> dict:
    rows = {}
    for s in sorted(errs) + ["all"]:
        parts = [errs[k] for k in sorted(errs)] if s == "all" else [errs[s]]
        pe = np.concatenate([p[0] for p in parts])
        fe = np.concatenate([p[1] for p in parts])
        fm = np.concatenate([p[2] for p in parts])
        rows[s] = {"samples": int(pe.size), "failed": int(sum(p[3] for p in parts)),
                   "position_mm": 1e3 * float(pe.mean()), "position_p95_mm": 1e3 * float(np.percentile(pe, 95)),
                   "force_N": float(fe.mean()), "mean_force_N": float(fm.mean()),
                   "force_pct": 100.0 * float(fe.mean() / fm.mean())}
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reality", default="tmtdyn")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--passes", type=int, default=1)
    ap.add_argument("--only", nargs="+", choices=sorted(EFFECTS), default=None)
    ap.add_argument("--no-image", action="store_true", help="errors only (no scenario IV, no imaging)")
    ap.add_argument("--keep", default=None, metavar="DIR")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--oracle", action="store_true",
                    help="also: the estimate with the true robot and the sensor effects undone")
    a = ap.parse_args(argv)
    from palpate.app.simulate import simulate_experiment
    from palpate.config import robot_from_dict
    from palpate.sim import load_phantom
    from palpate.sim.reality import REALITY_NONE, load_reality

    real = load_reality(a.reality)
    if a.only:
        keep = {k for e in a.only for k in EFFECTS[e]}
        base = REALITY_NONE.model_dump()
        real = real.model_copy(update={k: v for k, v in real.model_dump().items() if k in keep}
                               | {k: base[k] for k in base if k not in keep and k != "name"})
    ph = load_phantom("phantom").model_copy(update={"reality": real})
    print(f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}; python {platform.python_version()}")
    print(f"reality {a.reality}{' only ' + ' '.join(a.only) if a.only else ''}; seed {a.seed}, "
          f"repeats {a.repeats}, passes {a.passes}")
    scen = ("I", "II", "III") if a.no_image else ("I", "II", "III", "IV")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.keep or Path(tmp) / "exp")
        t0 = time.perf_counter()
        exp = simulate_experiment(out, scenarios=scen, repeats=a.repeats, passes=a.passes,
                                  seed=a.seed, phantom=ph, progress=False, force=True,
                                  workers=a.workers)
        t_sim = time.perf_counter() - t0
        robot = robot_from_dict(exp.manifest["robot"], "manifest [robot]")
        tables = [("nominal config", summarise(run_errors(robot, exp.runs)))]
        if a.oracle:
            tables.append(("oracle calibration", summarise(run_errors(robot, exp.runs, (real, a.seed)))))
        rows = tables[0][1]
        print(f"simulated {exp.summary['samples']} samples in {t_sim:.0f} s "
              f"({exp.summary['invalid_samples']} invalid)\n")
        print("| estimate | scenario | contact samples | tip position, mean [mm] | p95 [mm] | tip force, "
              "mean error [N] | mean force [N] | error / force |")
        print("|---|---|---|---|---|---|---|---|")
        for label, tab in tables:
            for s, r in tab.items():
                print(f"| {label} | {s} | {r['samples']} | {r['position_mm']:.2f} | "
                      f"{r['position_p95_mm']:.2f} | {r['force_N']:.3f} | {r['mean_force_N']:.3f} | "
                      f"{r['force_pct']:.1f} % |")
        al = rows["all"]
        for k, (lo, hi) in TARGET.items():
            print(f"target {k} {lo}-{hi}: {al[k]:.2f} ({'in' if lo <= al[k] <= hi else 'OUT'})")
        if a.no_image:
            return 0
        from calibrate_twin import PAPER_TABLE1, _print_table, calibrate

        res = calibrate(ph.to_dict(), from_dir=out, windows=(25,))
        _print_table(res, 25)
        for q, vals in PAPER_TABLE1.items():
            tw = res["table1"].get(q, {})
            ratio = [tw.get(s, np.nan) / v for s, v in zip(("I", "II", "III"), vals)]
            print(f"MSTD {q} twin/paper I/II/III: {' / '.join(f'{x:.2f}' for x in ratio)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
