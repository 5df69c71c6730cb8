"""Model-free check of the base force gain on Load1 (docs/validation.md).

By statics the tip force in the base frame is the base force minus the weight. So a 3x3 map
K (and an offset) from the raw base force onto the Nano17 force (its cap's weight removed,
turned into the base frame by the tracked tip frame) can be fitted by least squares and
scored leaving one push out, with no rod model: once on the pushed samples only, once on
every sample (where slow base-force offsets enter).

    python scripts/tmtdyn_gain_check.py [DATA_DIR]
"""

import sys
from pathlib import Path

import numpy as np

from palpate.calibration.crossval import push_windows
from palpate.calibration.setup import registration_of, tip_reading, tracked_tip
from palpate.config import load_robot
from palpate.io.recording import read_recording

DEFAULT = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "tmtdyn"


def main() -> None:
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    r = load_robot("tmtdyn-stiff-flop")
    rec = read_recording(data / "Load1.csv")
    _, frame = tracked_tip(registration_of(r), rec.tracker_tip, rec.tracker_quat)
    nano = tip_reading(r, rec.tip, frame)[:, :3]
    target = -np.einsum("nij,nj->ni", frame, nano)  # the sensor reads the reaction of the load
    base = rec.base[:, :3] @ np.asarray(r.mount.rotation).T
    loaded = np.linalg.norm(nano, axis=1) > 0.1
    windows = push_windows(r, rec)

    def design(idx):
        return np.c_[base[idx], np.ones(len(idx))]

    for name, use in (("pushed samples only", loaded), ("every sample", np.ones(len(rec), bool))):
        errs = []
        for w in windows:
            fit = np.setdiff1d(np.flatnonzero(use), w)
            sol = np.linalg.lstsq(design(fit), target[fit], rcond=None)[0]
            test = w[loaded[w]]
            errs.append(np.linalg.norm(design(test) @ sol - target[test], axis=1))
        sol = np.linalg.lstsq(design(np.flatnonzero(use)), target[use], rcond=None)[0]
        sv = np.linalg.svd(sol[:3].T)[1]
        print(f"K fitted on {name}: leave one push out {np.concatenate(errs).mean():.4f} N "
              f"(per push {', '.join(f'{e.mean():.4f}' for e in errs)}); singular values of K "
              f"{', '.join(f'{s:.3f}' for s in sv)}")


if __name__ == "__main__":
    main()
