"""The active search on the twin: the demo phantoms (dev) and random phantoms it was not
tuned on (fresh), docs/control.md §10.

Usage: python benchmarks/active_search_twin.py OUT_DIR [--set dev|fresh] [--workers 2] [--only I ...]

dev: the shipped phantom (the M8 nut at the block centre, the 0.4 mm hump) and the same
phantom without its nut, sensor seed 0: the runs the rule was built on.
fresh: the study's random phantoms (configs/study.toml: nut or none, M6/M8/M10, depth
1-4 mm, rotation, modulus ±20 %, hump or none) of study seed ``FRESH_SEED``, phantoms
0..``FRESH_N``-1, sensor seed 1000 + i. The seed was fixed in the commit that added this
script, before any of them was run. fresh-nut: the first ``NUT_N`` phantoms with a nut
of study seed ``NUT_SEED`` (fixed before they were run). Writes each search to OUT_DIR/<name>/ (palpate sweep
--strategy active's files) and prints a Markdown table; machine and load first.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

FRESH_SEED = 2127
FRESH_N = 8
#: fresh-nut: the first NUT_N phantoms of study seed NUT_SEED that hold a nut (fixed, like
#: FRESH_SEED, in a commit before any was run: FRESH_SEED's eight held only two nuts)
NUT_SEED = 2128
NUT_N = 4


def _cases(which: str):
    from palpate.sim import load_phantom
    from palpate.study.config import load_study_config
    from palpate.study.draw import build_phantom, draw_phantom

    base = load_phantom("phantom")
    if which == "dev":
        d = base.to_dict()
        d["nodule"]["enabled"] = False
        from palpate.config import validate_config
        from palpate.sim import PhantomConfig

        return [("demo", base, 0, "M8 2 mm, hump"),
                ("demo-no-nut", validate_config(PhantomConfig, d, "demo without its nut"), 0, "none, hump")]
    cfg = load_study_config("study")
    out = []
    seed, idx = FRESH_SEED, list(range(FRESH_N))
    if which == "fresh-nut":
        seed, idx = NUT_SEED, [i for i in range(100) if draw_phantom(cfg, NUT_SEED, i, 1.0).nodule][:NUT_N]
    for i in idx:
        dr = draw_phantom(cfg, seed, i, base.tissue.youngs_modulus)
        what = (f"{dr.size} {1e3 * dr.depth:.1f} mm" if dr.nodule else "none") + (", hump" if dr.hump else "")
        out.append((f"fresh-{seed}-{i}", build_phantom(base, dr), 1000 + i, what))
    return out


def _one(args):
    name, ph, seed, what, out = args
    from palpate.app.sweep_active import active_experiment

    doc = active_experiment(Path(out) / name, phantom=ph, seed=seed, overwrite=True, progress=False)
    nod = doc["nodule"]
    truth = list(ph.nodule.centre) if ph.nodule.enabled else None
    return {"name": name, "phantom": what, "truth_m": truth, "detected": nod["detected"],
            "centre_m": nod["centre_m"], "error_mm": nod["error_mm"], "sigma_mm": nod["centre_sigma_mm"],
            "stop": doc["stop"], "presses": doc["presses"], "probing_time_s": doc["probing_time_s"],
            "force_rms_pct": doc["force_rms_error_pct"], "path_mm": doc["path_error_mm"]["mean"],
            "decision_wall_s": doc["decision_wall_s"], "wall_s": doc["wall_time_s"]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--set", choices=("dev", "fresh", "fresh-nut"), default="dev")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", type=int, nargs="*", help="case indices to run")
    a = ap.parse_args()
    cases = _cases(a.set)
    if a.only:
        cases = [cases[i] for i in a.only]
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cpus, load {os.getloadavg()}")
    t0 = time.time()
    with ProcessPoolExecutor(a.workers) as ex:
        rows = list(ex.map(_one, [(*c, a.out) for c in cases]))
    print(f"{len(rows)} searches in {time.time() - t0:.0f} s wall, load {os.getloadavg()}")
    print("| phantom | nut | answer | error [mm] | centre σ [mm] | stop | presses | probing time [s] |"
          " force RMS [%] | path [mm] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ans = "nodule" if r["detected"] else "no nodule"
        print(f"| {r['name']} | {r['phantom']} | {ans} | {r['error_mm']} | {r['sigma_mm']} | {r['stop']} | "
              f"{r['presses']} | {r['probing_time_s']} | {r['force_rms_pct']} | {r['path_mm']} |")
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / f"summary-{a.set}.json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
