"""`palpate sweep --reality tmtdyn`, before and after a calibration (issue 21; docs/control.md §7.2).

The procedure, frozen before the scored run (a user with a real rig does the same):

1. a calibration session of the rig: ``palpate simulate-rig --reality tmtdyn --seed S``
   (Load1-like pushes with a tip sensor and a tracker; the twin rig of experiment S: the
   same drawn modulus, stretch law, cap, base-sensor gain matrix and mount as the sweep's
   plant of seed S, its own run-to-run draw and sensor noise);
2. ``palpate calibrate rig.csv --robot stiff-flop --fit-also stiffening moment_scale
   base_gain --input-noise`` (the calibration loop's command, docs/simulator.md §7.6);
3. the sweep, narrow raster of docs/control.md §7.1 (5 lanes 3 mm apart, ±8 mm; 0.1 and
   0.3 N, two repeats), three times, side by side: the nominal config as before
   (``before``); ``--calibration calibrated.toml --pressure-tare`` (``after``, the figure
   that counts, declared so before any run); ``--calibration`` alone (``after_no_tare``,
   to tell the tables' share from the pressure zero's). The sweep never enters the
   calibration.

Seeds: 0 is development data (docs/control.md §7.1 ran it); the scored seed
:data:`SCORED_SEED` was fixed in the commit that froze this procedure, before it ran.

``--deming`` (docs/control.md §7.3, frozen in its own commit before any of its runs): step 2
adds ``--cap-in-body --gain-fit deming`` (the tip sensor's cap in the model's tip body before
the joint fit; then the lines' pull from free air and the gain by Deming regression; nothing
else changed), and only the arms ``before`` and ``after`` run, side by side. Seed 43 is then
development data (its first procedure was scored on it and the new fit was written after
looking at its calibration session); the fresh seed :data:`FRESH_SEED` was chosen in the
commit that froze it, never used before by a sweep, a study, a calibration loop or a demo.

    python benchmarks/sweep_reality_calibrated.py --seed 0 -o sweep-reality-dev
    python benchmarks/sweep_reality_calibrated.py --scored -o sweep-reality-scored
    python benchmarks/sweep_reality_calibrated.py --deming --seed 43 -o deming-dev
    python benchmarks/sweep_reality_calibrated.py --deming --fresh -o deming-fresh
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

#: never used before by a sweep (0, 1, 2, 7) or by the calibration loop (1-30)
SCORED_SEED = 43
#: the --deming procedure's fresh seed: not a development seed (0, 1, 2, 7, 43, 9000-9019), a study
#: seed (0, 1, 2, 50, 101, 20261219, 31337, 7919, 60221, 4711, 2127, 2128, 48611), a calibration
#: loop's (1-30) or a reality benchmark's (5, 7, 8, 9, 11, 12)
FRESH_SEED = 5309
GAIN_FIT = ["--cap-in-body", "--gain-fit", "deming"]
RASTER = ["--lanes", "5", "--lane-spacing", "0.003", "--half-length", "0.008"]
CALIBRATE = ["--robot", "stiff-flop", "--fit-also", "stiffening", "moment_scale", "base_gain", "--input-noise"]
PRESSURE_TARE = ["--pressure-tare"]


def _palpate() -> str:
    exe = Path(sys.executable).with_name("palpate")
    return str(exe) if exe.exists() else (shutil.which("palpate") or "palpate")


def _run(cmd: list[str], log: Path) -> dict:
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    with log.open("w") as fh:
        rc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, check=False).returncode
    wall = time.perf_counter() - t0
    load1 = os.getloadavg()
    if rc != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({rc}); see {log}")
    return {"cmd": " ".join(cmd[1:]), "wall_s": round(wall, 1),
            "load_1min": [round(load0[0], 2), round(load1[0], 2)]}


def _figures(d: Path) -> dict:
    doc = json.loads((d / "sweep.json").read_text())
    keys = ("force_rms_error_pct", "force_mean_error_pct", "path_error_mm", "probing_time_s", "control_step_us",
            "nodule", "lanes_missed", "vented", "lost_samples", "pressure_tare",
            "pressure_offsets_Pa", "wall_time_s")
    return {k: doc.get(k) for k in keys}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--seed", type=int, help="a development seed")
    g.add_argument("--scored", action="store_true", help=f"the scored seed ({SCORED_SEED})")
    g.add_argument("--fresh", action="store_true", help=f"the --deming procedure's fresh seed ({FRESH_SEED})")
    ap.add_argument("--deming", action="store_true", help="the procedure of docs/control.md §7.3 (--gain-fit deming)")
    ap.add_argument("-o", "--out", required=True, help="output directory (new)")
    a = ap.parse_args(argv)
    if a.fresh and not a.deming:
        ap.error("--fresh is the --deming procedure's seed")
    seed = SCORED_SEED if a.scored else FRESH_SEED if a.fresh else a.seed
    a.scored = a.scored or a.fresh
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=False)
    exe, s = _palpate(), str(seed)
    print(f"machine: {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"seed {seed} ({'scored' if a.scored else 'development'}); load {os.getloadavg()[0]:.2f}; "
          f"{'--deming' if a.deming else 'first procedure'}", flush=True)
    steps = {"simulate_rig": _run([exe, "simulate-rig", "--reality", "tmtdyn", "--seed", s, "-o",
                                   str(out / "rig"), "-q"], out / "simulate-rig.log")}
    rig = out / "rig" / "rig.csv"
    cal = out / "calibrated.toml"
    steps["calibrate"] = _run([exe, "calibrate", str(rig), *CALIBRATE, *(GAIN_FIT if a.deming else []),
                               "-o", str(cal)], out / "calibrate.log")
    sweep = [exe, "sweep", "--reality", "tmtdyn", "--seed", s, *RASTER, "-q"]
    arms = {"before": [], "after": ["--calibration", str(cal), *PRESSURE_TARE],
            "after_no_tare": ["--calibration", str(cal)]}
    if a.deming:
        del arms["after_no_tare"]
    with ThreadPoolExecutor(len(arms)) as pool:  # side by side
        futs = {k: pool.submit(_run, [*sweep, *extra, "-o", str(out / k)], out / f"{k}.log")
                for k, extra in arms.items()}
        for k, f in futs.items():
            steps[f"sweep_{k}"] = f.result()
    res = {"seed": seed, "scored": bool(a.scored), "deming": bool(a.deming), "steps": steps,
           **{k: _figures(out / k) for k in arms}}
    (out / "summary.json").write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
