"""The measured residuals behind the `tmtdyn` reality preset (docs/simulator.md §7).

On Load1's pushes (tip sensor > 0.1 N), with the shipped calibrated config: the best 3x3
map B of the forward estimator's tip force onto the Nano17's (base frame, least squares,
``F_meas ≈ B F_est``), on the whole recording and on its two halves (t < 31 s, t >= 31 s).
Its inverse is what the base sensor reads of a force change (``base_force_gain``); the
halves' spread is the run-to-run part.

    python scripts/tmtdyn_reality.py [DATA_DIR]
"""

import sys
from pathlib import Path

import numpy as np

from palpate.calibration.validation import validate_recording
from palpate.config import load_robot
from palpate.estimation import estimate_samples
from palpate.io.recording import read_recording
from palpate.rod import estimate  # noqa: F401  (loads the kernels once)

DEFAULT = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "tmtdyn"


def _map(est, meas):
    B, *_ = np.linalg.lstsq(est, meas, rcond=None)
    return B.T


def main() -> None:
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    rec = read_recording(data / "Load1.csv")
    robot = load_robot("tmtdyn-stiff-flop")
    res = validate_recording(robot, rec, "forward", estimate=estimate_samples, shape_points=0)
    from palpate.calibration.setup import base_reading, pair_pressures

    e = estimate(robot, base_reading(robot, rec.base), pair_pressures(robot, rec.pressures))
    R = e.tip_frame  # the model's tip-sensor frame has the axes of R(l_m)
    f_est = np.einsum("nij,nj->ni", R, res.force_est)
    f_meas = np.einsum("nij,nj->ni", R, res.force_meas)
    ok = (res.status == 0) & (np.linalg.norm(res.force_meas, axis=1) > 0.1)
    print(f"Load1 pushes: {ok.sum()} samples, mean |F| {np.linalg.norm(f_meas[ok], axis=1).mean():.3f} N, "
          f"mean error {np.linalg.norm(f_est[ok] - f_meas[ok], axis=1).mean():.3f} N")
    B = _map(f_est[ok], f_meas[ok])
    G = np.linalg.inv(B)
    print("B (F_meas = B F_est), singular values", np.round(np.linalg.svd(B)[1], 3))
    print("base_force_gain = inv(B) =", np.round(G, 3).tolist())
    print(f"error after B: {np.linalg.norm(f_est[ok] @ B.T - f_meas[ok], axis=1).mean():.3f} N")
    X = f_est[ok]
    res_std = (f_meas[ok] - X @ B.T).std(0, ddof=3)
    se = np.sqrt(np.outer(res_std**2, np.diag(np.linalg.inv(X.T @ X))))
    print("standard errors of B (rows: measured axis, columns: estimated axis):", np.round(se, 3).tolist())
    print("spread of the estimated force per axis [N]:", np.round(X.std(0), 3).tolist(),
          "mean:", np.round(X.mean(0), 3).tolist())
    halves = []
    for name, sel in (("t < 31 s", rec.t < 31), ("t >= 31 s", rec.t >= 31)):
        Gh = np.linalg.inv(_map(f_est[ok & sel], f_meas[ok & sel]))
        halves.append(Gh)
        print(f"{name}: {int((ok & sel).sum())} samples, inv(B) =", np.round(Gh, 3).tolist())
    d = 0.5 * (halves[0] - halves[1])
    print(f"half the halves' difference, RMS over the 9 elements: {np.sqrt(np.mean(d**2)):.3f}")


if __name__ == "__main__":
    main()
