"""Calibration closes the loop on the twin (issue 18 item 4; docs/simulator.md §7.6).

For each seed: a Load1-like calibration recording of the twin rig under the drawn reality
(``palpate.sim.rig_recording``), calibrated from the nominal config by the library function
behind ``palpate calibrate`` (``--fit-also stiffening moment_scale base_gain``, with
``--input-noise`` unless ``--plain``), every fitted value scored against the drawn truth in
its standard errors (``palpate.study.calibration_loop``). With ``--errors SEEDS``: the
palpation twin of those seeds (scenarios I-III, 1 repeat, 1 pass) estimated with the nominal
config, with the calibrated one, and the ideal twin (``none``) of the same seed.

    python benchmarks/calibration_loop.py --seeds 1-10 --workers 2            # dev draws
    python benchmarks/calibration_loop.py --seeds 11-30 --workers 2 --errors 11 12 13
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np


def _seeds(text: list[str]) -> list[int]:
    out = []
    for t in text:
        a, _, b = t.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


#: effects ``--off`` can switch off: those no calibration parameter describes (lines, pressure
#: gains, sync lag), the mass beyond the tip sensor (the model's body lacks it) and the extra noise
OFF = {"lines": {"line_force": (0.0, 0.0, 0.0), "line_force_std": 0.0},
       "pressure_gain": {"pressure_gain_rel_std": 0.0}, "sync": {"sync_lag_max": 0.0},
       "cap": {"tip_mass": 0.0, "tip_mass_std": 0.0},
       "noise": {"base_noise_std": (0.0,) * 6, "pressure_noise_std": (0.0,) * 3}}


def _one(args):
    seed, reality, eiv, errors, off = args
    from palpate.config import load_robot
    from palpate.sim import load_phantom, run_experiment
    from palpate.sim.reality import load_reality
    from palpate.study.calibration_loop import check_draw, config_for_runs, contact_errors, error_summary

    robot = load_robot("stiff-flop")
    ph = load_phantom("phantom")
    real = load_reality(reality)
    for k in off:
        real = real.model_copy(update=OFF[k])
    check, out, truth = check_draw(robot, real, ph.sensors, seed, errors_in_variables=eiv)
    res = {"seed": seed, "names": list(check.names), "values": check.values.tolist(),
           "stderr": check.stderr.tolist(), "truth": check.truth.tolist(), "z": check.z.tolist(),
           "pairs_ok": check.pairs_ok, "seconds": check.seconds, "notes": out.notes}
    if errors:
        runs = run_experiment(scenarios=("I", "II", "III"), repeats=1, seed=seed, phantom=ph.model_copy(
            update={"reality": real}), robot=robot).runs
        ideal = run_experiment(scenarios=("I", "II", "III"), repeats=1, seed=seed, phantom=ph, robot=robot).runs
        res["errors"] = {"nominal": error_summary(contact_errors(robot, runs)),
                         "calibrated": error_summary(contact_errors(config_for_runs(out.robot, truth), runs)),
                         "ideal": error_summary(contact_errors(robot, ideal))}
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reality", default="tmtdyn", help="preset name or TOML with a [reality] table")
    ap.add_argument("--seeds", nargs="+", default=["1-10"], help="seeds or ranges A-B")
    ap.add_argument("--errors", nargs="*", type=int, default=[], help="seeds whose palpation twin to estimate")
    ap.add_argument("--plain", action="store_true", help="calibrate without --input-noise (the default command)")
    ap.add_argument("--off", nargs="+", choices=sorted(OFF), default=[],
                    help="switch these effects of the reality off")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--json", default=None, metavar="FILE",
                    help="append every draw's figures there as it ends (one JSON object a line)")
    ap.add_argument("--from", dest="load", nargs="+", default=None, metavar="JSONL",
                    help="no calibration: report the draws of these --json files")
    a = ap.parse_args(argv)
    if a.load:
        res = []
        for p in a.load:
            text = open(p).read()
            res += json.loads(text) if text.lstrip().startswith("[") else [
                json.loads(line) for line in text.splitlines() if line.strip()]
        report(sorted(res, key=lambda r: r["seed"]))
        return 0
    seeds = _seeds(a.seeds)
    print(f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}; python {platform.python_version()}")
    mode = "plain" if a.plain else "errors in variables (--input-noise)"
    print(f"reality {a.reality}{' without ' + ' '.join(a.off) if a.off else ''}; seeds {seeds}; {mode}; "
          f"workers {a.workers}")
    t0 = time.perf_counter()
    jobs = [(s, a.reality, not a.plain, s in a.errors, tuple(a.off)) for s in seeds]
    res = []

    def keep(r):  # each draw as it ends (one JSON line), so an interrupted run keeps what it did
        res.append(r)
        if a.json:
            with open(a.json, "a") as f:
                f.write(json.dumps(r) + "\n")

    if a.workers > 1:
        with ProcessPoolExecutor(a.workers) as ex:
            for fut in as_completed([ex.submit(_one, j) for j in jobs]):
                keep(fut.result())
    else:
        for j in jobs:
            keep(_one(j))
    res.sort(key=lambda r: r["seed"])
    print(f"{len(res)} calibrations in {time.perf_counter() - t0:.0f} s wall; load average {os.getloadavg()[0]:.1f}")
    report(res)
    return 0


def report(res: list[dict]) -> None:
    """Print the coverage per group, per parameter and the estimate errors of the draws ``res``."""
    from palpate.study.calibration_loop import GROUPS

    print(f"seeds {[r['seed'] for r in res]}; calibration wall time {np.median([r['seconds'] for r in res]):.0f} s "
          "median")
    print("\n| parameters | within 1 se | within 2 se | of | median abs(z) |\n|---|---|---|---|---|")
    tot = [0, 0, 0]
    for g, names in GROUPS.items():
        z = np.array([zz for r in res for n, zz in zip(r["names"], r["z"], strict=True) if n in names])
        if z.size == 0:
            continue
        w1, w2 = int(np.sum(np.abs(z) <= 1)), int(np.sum(np.abs(z) <= 2))
        tot = [tot[0] + w1, tot[1] + w2, tot[2] + z.size]
        print(f"| {g} | {100 * w1 / z.size:.0f} % | {100 * w2 / z.size:.0f} % | {z.size} | "
              f"{np.median(np.abs(z)):.2f} |")
    print(f"| **all** | {100 * tot[0] / tot[2]:.0f} % | **{100 * tot[1] / tot[2]:.1f} %** | {tot[2]} | |")
    print(f"channel map right in {sum(r['pairs_ok'] for r in res)} of {len(res)}")
    worst = {}
    for r in res:
        for n, zz in zip(r["names"], r["z"], strict=True):
            worst.setdefault(n, []).append(zz)
    print("\nper parameter, mean z and share within 2 se:")
    print(", ".join(f"{n} {np.mean(v):+.1f} ({100 * np.mean(np.abs(v) <= 2):.0f} %)" for n, v in worst.items()))
    err = [r for r in res if "errors" in r]
    if err:
        print("\n| seed | estimate | contact samples | tip position [mm] | tip force error / force |")
        print("|---|---|---|---|---|")
        for r in err:
            for k in ("ideal", "nominal", "calibrated"):
                e = r["errors"][k]
                print(f"| {r['seed']} | {k} | {e['samples']} | {e['position_mm']:.2f} | {e['force_pct']:.1f} % |")
            c, i = r["errors"]["calibrated"], r["errors"]["ideal"]
            print(f"| {r['seed']} | calibrated / ideal | | {c['position_mm'] / i['position_mm']:.2f}× | "
                  f"{c['force_pct'] / i['force_pct']:.2f}× |")


if __name__ == "__main__":
    sys.exit(main())
