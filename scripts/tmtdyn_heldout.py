"""Held-out figures of the TMTDyn calibration (docs/validation.md), on data no fit has seen.

There are only two recordings (the third of the rig is not public), so "a held-out recording
of the Load1 rig" is made from Load1 itself, frozen before any scoring:

- **held-out split**: Load1 from t = 40 s on (15.4 s, 28 % of the run, the fourth push), is
  never seen by the fit. The fit uses Load1 t < 40 s (pushes 1-3) and the whole NoLoad (a
  remount, with its own registration). The model-error term comes from leaving each of the
  three fit pushes out in turn, inside t < 40 s. Scored on t >= 40 s: tip position, tip force
  while pushed, and the tip-force coverage at 1σ / 2σ with and without the model-error term.
- **NoLoad halves**: NoLoad's registration is fitted on one half of its run and scored at
  the TMTDyn instants of the other half (Load1 whole in both folds).
- **coverage on Load1** with the config in OUT_CONFIG (``make calibrate-real``), whose
  model-error term comes from Load1's own leave-one-push-out residuals (semi in-sample).

    python scripts/tmtdyn_heldout.py [DATA_DIR] [--config TOML] [--out JSON]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from palpate.calibration.coverage import rest_noise, tip_force_coverage
from palpate.calibration.crossval import leave_one_push_out, pooled, push_windows
from palpate.calibration.params import GAIN_NAMES
from palpate.calibration.pipeline import calibrate_setup
from palpate.calibration.validation import error_metrics, nearest_samples, validate_recording
from palpate.config import load_robot
from palpate.estimation import estimate_samples
from palpate.io.recording import read_recording

SPLIT = 40.0  # s: between push 3 (35.2-37.2 s) and push 4 (43.5-45.9 s); frozen before scoring
REST_END = 5.5  # s: the first pressure rises at 6 s
INSTANTS = [8.7, 15.15, 21.7, 26.2, 31.1, 35.1, 39.2, 44.6, 50.9]
EXTRA = ["moment_scale", *GAIN_NAMES]
REMOUNTS = {"NoLoad": "NoLoad"}


def _cover(c) -> dict:
    out = {}
    for key in ("all", "pushed_part"):
        p = c[key]
        if p is None:
            continue
        out[key] = {"samples": p["samples"], "cover1": np.round(p["cover1"], 3).tolist(),
                    "cover2": np.round(p["cover2"], 3).tolist(),
                    "sigma_median_N": np.round(p["sigma_median_N"], 4).tolist(),
                    "error_rms_N": np.round(p["error_rms_N"], 4).tolist()}
    return out


def _coverage_pair(robot, rec, index):
    return {"with_model_term": _cover(tip_force_coverage(robot, rec, index=index)),
            "without": _cover(tip_force_coverage(robot, rec, index=index, include_model=False))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("data", nargs="?", default=str(Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
                                                   / "tmtdyn"))
    ap.add_argument("--config", help="the calibrated config to check coverage on Load1 with (default: shipped)")
    ap.add_argument("--robot", default="tmtdyn-authors", help="starting config of every fit")
    ap.add_argument("--out", help="write the figures as JSON here")
    ap.add_argument("--skip-noload", action="store_true", help="leave out the NoLoad halves (2 fits)")
    args = ap.parse_args(argv)
    data = Path(args.data)
    load1, noload = read_recording(data / "Load1.csv"), read_recording(data / "NoLoad.csv")
    start = load_robot(args.robot)
    results: dict = {"split_s": SPLIT}
    t_all = time.time()

    # 1. held-out split
    t0 = time.time()
    fit_idx = np.flatnonzero(load1.t < SPLIT)
    test_idx = np.flatnonzero(load1.t >= SPLIT)
    out = calibrate_setup(start, [load1, noload], extra=EXTRA, remounts=REMOUNTS, index={"Load1": fit_idx})
    robot = out.robot.model_copy(update={"noise": rest_noise(out.robot, load1, REST_END)})
    fit_seconds = time.time() - t0
    res = validate_recording(robot, load1, index=test_idx, estimate=estimate_samples)
    m = error_metrics(res, test_idx)
    windows = [w for w in push_windows(robot, load1) if load1.t[w[-1]] < SPLIT]
    cv = leave_one_push_out(start, [load1, noload], "Load1", remounts=REMOUNTS, extra=EXTRA, windows=windows,
                            within=fit_idx, estimate=estimate_samples)
    cov = cv.model_tip_force_cov
    robot = robot.model_copy(update={"noise": robot.noise.model_copy(
        update={"model_tip_force_cov": tuple(map(tuple, cov.tolist()))})})
    results["heldout"] = {
        "fit_seconds": round(fit_seconds, 1), "metrics": m,
        "lopo_within_fit": {"pushes": len(windows), "force_pushed_N": pooled(cv.folds, "tip_force_error_N"),
                            "position_pushed_mm": pooled(cv.folds, "tip_position_error_mm_loaded"),
                            "model_sigma_N": np.sqrt(np.diag(cov)).round(4).tolist()},
        "coverage": _coverage_pair(robot, load1, test_idx)}
    print(json.dumps({"heldout": {k: results["heldout"][k] for k in ("fit_seconds", "lopo_within_fit")},
                      "position_mm": m["tip_position_error_mm"],
                      "position_pushed_mm": m["tip_position_error_mm_loaded"],
                      "force_pushed_N": m["tip_force_error_N"], "coverage": results["heldout"]["coverage"]}),
          flush=True)

    # 2. NoLoad halves
    if not args.skip_noload:
        mid = 0.5 * (noload.t[0] + noload.t[-1])
        folds = []
        for fit_half, test_half in ((noload.t < mid, noload.t >= mid), (noload.t >= mid, noload.t < mid)):
            o = calibrate_setup(start, [load1, noload], extra=EXTRA, remounts=REMOUNTS,
                                index={"NoLoad": np.flatnonzero(fit_half)})
            inst = [t for t in INSTANTS if test_half[nearest_samples(noload.t, [t])[0]]]
            idx = nearest_samples(noload.t, inst)
            mm = error_metrics(validate_recording(o.robot, noload, index=idx, registration="NoLoad",
                                                    estimate=estimate_samples), idx)
            folds.append({"instants": inst, "position_mm": mm["tip_position_error_mm"]})
            print(json.dumps({"noload_fold": folds[-1]}), flush=True)
        n = sum(len(f["instants"]) for f in folds)
        results["noload_halves"] = {"folds": folds, "pooled_mm": sum(
            f["position_mm"]["mean"] * len(f["instants"]) for f in folds) / n}

    # 3. coverage on the whole of Load1 with the calibrated config
    cfg = load_robot(args.config or "tmtdyn-stiff-flop")
    if cfg.noise is not None:
        results["coverage_load1"] = _coverage_pair(cfg, load1, None)
    results["seconds"] = round(time.time() - t_all)
    print(json.dumps({k: v for k, v in results.items() if k != "heldout"}))
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
