"""Model-free check of the base moment scale on Load1 (docs/validation.md).

Statics: during a push the base moment changes by c x dF (lever to the tip times the force
change), whatever the rod does. Per push, the least-squares ratio of that lever moment to
the recorded moment change, with c the tracked tip and dF the base force change or the
Nano17 force (in the tracked frame).

    python scripts/tmtdyn_statics.py [DATA_DIR]
"""

import sys
from pathlib import Path

import numpy as np

from palpate.calibration.setup import base_reading, tip_reading, tracked_tip
from palpate.config import load_robot
from palpate.io.recording import read_recording

DEFAULT = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "tmtdyn"


def _ratio(moment, lever):
    a, b = moment[:, :2].ravel(), lever[:, :2].ravel()
    return float(a @ b / (a @ a))


def main() -> None:
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    rec = read_recording(data / "Load1.csv")
    r = load_robot("tmtdyn-stiff-flop")
    unscaled = r.model_copy(update={"mount": r.mount.model_copy(update={"moment_scale": 1.0})})
    x, frame = tracked_tip(r.tracker.registration(), rec.tracker_tip, rec.tracker_quat)
    w = base_reading(unscaled, rec.base - np.asarray(r.bias.base))  # raw changes, base frame
    tip = tip_reading(r, rec.tip, frame)[:, :3]
    f_nano = np.einsum("nij,nj->ni", frame, tip)
    loaded = np.flatnonzero(np.linalg.norm(tip, axis=1) > 0.1)
    pushes = np.split(loaded, np.flatnonzero(np.diff(loaded) > 5) + 1)
    for s in pushes:
        before = np.arange(max(0, s[0] - 15), s[0] - 5)  # free samples just before the push
        dm = w[s, 3:] - w[before, 3:].mean(0)
        df = w[s, :3] - w[before, :3].mean(0)
        k_base = _ratio(dm, np.cross(x[s], df))
        k_nano = _ratio(dm, np.cross(x[s], f_nano[s]))
        mag = np.linalg.norm(df, axis=1)
        gain = float(mag @ np.linalg.norm(f_nano[s], axis=1) / (mag @ mag))
        print(f"push t={rec.t[s[0]]:.1f}-{rec.t[s[-1]]:.1f} s: moment scale {k_base:.3f} (base force lever), "
              f"{k_nano:.3f} (Nano17 force lever); |F_Nano17| / |dF_base| {gain:.3f}")


if __name__ == "__main__":
    main()
