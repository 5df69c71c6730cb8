"""`palpate study` on 1 and on 2 local workers: wall time, core time, speed-up.

    python benchmarks/bench_study.py [--phantoms 6] [--repeats 1] [--seed 1] [--json out.json] [--quick]

Runs the same study (same seed, phantoms and size) with ``--workers 1`` and ``--workers
2`` in fresh directories, and prints the machine, the load average before and after
(the machine may be shared), the wall time of each, the core time per phantom and
the speed-up. The rows of the two runs must be equal (checked). ``--quick``: two phantoms
of a tiny study (two 2.5 s runs each, :data:`QUICK_CONFIG`), a smoke run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the study of ``--quick``: two short runs per phantom on a small area
QUICK_CONFIG = """
[area]
x = [-0.001, 0.001]
y = [0.098, 0.102]
[experiment]
scenarios = ["I", "II"]
repeats = 1
passes = 1
duration = 2.5
subsets = [["I"]]
"""


def _study(out: Path, workers: int, a) -> tuple[float, dict]:
    cmd = [sys.executable, "-m", "palpate", "study", "--phantoms", str(a.phantoms), "--seed",
           str(a.seed), "--repeats", str(a.repeats), "--workers", str(workers), "-o", str(out),
           "--no-progress"] + (["--config", str(a.config)] if a.config else [])
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    return wall, json.loads((out / "study.json").read_text())


def _rows(out: Path) -> list[str]:
    lines = (out / "results.csv").read_text().splitlines()
    head = lines[0].split(",")
    keep = [i for i, c in enumerate(head) if c not in ("time_s", "cpu_s", "worker")]
    return sorted(",".join(r.split(",")[i] for i in keep) for r in lines[1:])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--phantoms", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--quick", action="store_true", help="two phantoms of a tiny study (a smoke run)")
    ap.add_argument("--no-pin", action="store_true", help="accepted for run_all (this benchmark is not pinned)")
    a = ap.parse_args()
    a.config = None
    load0 = os.getloadavg()
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        if a.quick:
            a.phantoms = min(a.phantoms, 2)
            a.config = Path(tmp) / "quick-study.toml"
            a.config.write_text(QUICK_CONFIG)
        for w in (1, 2):
            wall, st = _study(Path(tmp) / f"w{w}", w, a)
            res[w] = {"wall_s": wall, "study_elapsed_s": st["elapsed_s"],
                      "cpu_s_per_phantom": st["phantom_cpu_s"]["mean"]}
        same = _rows(Path(tmp) / "w1") == _rows(Path(tmp) / "w2")
    load1 = os.getloadavg()
    out = {"machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                       "python": platform.python_version()},
           "load_average_1min": [load0[0], load1[0]],
           "bench": "study", "quick": a.quick,
           "settings": vars(a) | {"json": None, "config": "quick" if a.quick else "study.toml"}, "runs": res,
           "speedup": res[1]["study_elapsed_s"] / res[2]["study_elapsed_s"],
           "rows_equal": same}
    print(json.dumps(out, indent=2, default=str))
    if a.json:
        a.json.write_text(json.dumps(out, indent=2, default=str))
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
