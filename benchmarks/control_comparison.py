"""Slider survey, sweep raster and active search on the same random phantoms
(docs/control.md §11, issue 21's comparison).

Usage: python benchmarks/control_comparison.py OUT_DIR [--workers 2] [--strategies slider active raster]
       python benchmarks/control_comparison.py OUT_DIR --table     (the Markdown tables of what finished)

The phantoms: ``N`` draws of study seed ``STUDY_SEED`` (configs/study.toml: nut or none,
M6/M8/M10, depth 1-4 mm, rotation, modulus ±20 %, hump or none), the same geometry for
all three strategies:

- slider: ``palpate study --phantoms N --seed STUDY_SEED`` (the slider survey, its
  second look, the shipped threshold; the twin's noise seed comes from (seed, i));
- active: ``palpate sweep --strategy active`` (the frozen search, 30 s budget), sensor
  seed ``SENSOR_SEED0 + i``;
- raster: ``palpate sweep --strategy raster`` at its defaults (5 lanes 4 mm apart, ±16 mm,
  0.1 and 0.3 N, two repeats: ~149 s of probing), sensor seed ``SENSOR_SEED0 + i``.

The seeds were fixed in the commit that added this script, before any phantom was run
(the development seeds of BRIEF.md were avoided). Scoring is the study's: a nodule is
found when one is declared within ``match_radius`` (5 mm) of the true centre;
sensitivity = found / phantoms with a nut, specificity = "no nodule" / phantoms
without (Wilson 95 % intervals). Each phantom's result is written to
OUT_DIR/<strategy>/<name>.json as it finishes (a rerun skips finished ones); the order
is slider, then the active searches, then the rasters in index order.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

STUDY_SEED = 48611
N = 20
SENSOR_SEED0 = 9000
STRATEGIES = ("slider", "active", "raster")


def _draws():
    from palpate.sim import load_phantom
    from palpate.study.config import load_study_config
    from palpate.study.draw import build_phantom, draw_phantom

    base = load_phantom("phantom")
    cfg = load_study_config("study")
    out = []
    for i in range(N):
        dr = draw_phantom(cfg, STUDY_SEED, i, base.tissue.youngs_modulus)
        out.append((i, dr, build_phantom(base, dr)))
    return cfg, out


def _what(dr) -> str:
    return (f"{dr.size} {1e3 * dr.depth:.1f} mm" if dr.nodule else "none") + (", hump" if dr.hump else "")


def _write(path: Path, row: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(row, indent=2) + "\n")
    tmp.replace(path)


def _sweep_one(args):
    """One sweep (active or raster) on phantom i; writes its row and returns it."""
    strategy, i, out = args
    from palpate.app.sweep import sweep_experiment
    from palpate.app.sweep_active import active_experiment

    _, draws = _draws()
    _, dr, ph = draws[i]
    name = f"{STUDY_SEED}-{i:02d}"
    w0, c0 = time.perf_counter(), time.process_time()
    run_dir = Path(out) / strategy / name
    if strategy == "active":
        doc = active_experiment(run_dir, phantom=ph, seed=SENSOR_SEED0 + i, overwrite=True, progress=False)
    else:
        doc = sweep_experiment(run_dir, phantom=ph, seed=SENSOR_SEED0 + i, overwrite=True, progress=False)
    nod = doc["nodule"]
    row = {"strategy": strategy, "index": i, "name": name, "phantom": _what(dr), "nut": bool(dr.nodule),
           "truth_m": [dr.x_t, dr.y_t] if dr.nodule else None,
           "detected": bool(nod["detected"]), "centre_m": nod["centre_m"], "error_mm": nod["error_mm"],
           "probing_time_s": doc["probing_time_s"], "wall_s": round(time.perf_counter() - w0, 1),
           "cpu_s": round(time.process_time() - c0, 1), "load_end": os.getloadavg()[0],
           "extra": {k: doc.get(k) for k in ("stop", "presses", "lanes_missed", "vented")}
           | {"centre_sigma_mm": nod.get("centre_sigma_mm"), "reason": nod.get("reason"),
              "force_rms_pct": doc["force_rms_error_pct"], "path_mm": doc["path_error_mm"]["mean"]}}
    _write(Path(out) / strategy / f"{name}.json", row)
    return row


def _slider(out: str) -> list[dict]:
    """The slider survey by ``palpate study`` (one worker; resumes), then one row per phantom."""
    cfg, draws = _draws()
    sdir = Path(out) / "slider" / "study"
    w0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "palpate", "study", "--phantoms", str(N), "--seed", str(STUDY_SEED),
                    "--workers", "1", "--no-progress", "-o", str(sdir)], check=True)
    wall = time.perf_counter() - w0
    with open(sdir / "results.csv", newline="") as fh:
        rows = {int(r["index"]): r for r in csv.DictReader(fh)}
    head = cfg.subset_names()[0][0]
    e = cfg.experiment
    res = []
    for i, dr, _ in draws:
        r = rows[i]
        det = r[f"{head}:detected"] == "1"
        err = float(r[f"{head}:error_mm"]) if det and dr.nodule else None
        look_s = float(r[f"{head}:look_s"] or 0.0)
        row = {"strategy": "slider", "index": i, "name": f"{STUDY_SEED}-{i:02d}", "phantom": _what(dr),
               "nut": bool(dr.nodule), "truth_m": [dr.x_t, dr.y_t] if dr.nodule else None, "detected": det,
               "centre_m": [float(r[f"{head}:x_t"]), float(r[f"{head}:y_t"])] if det else None,
               "error_mm": None if err is None else round(err, 3),
               # the slider's probing: every run's duration (approach included), the second look's too
               "probing_time_s": round(int(r["runs"]) * e.duration + look_s, 1),
               "wall_s": round(float(r["time_s"]), 1), "cpu_s": round(float(r["cpu_s"]), 1),
               "load_end": None, "extra": {"looks": r[f"{head}:looks"], "status": r["status"],
                                            "study_wall_s": round(wall, 1)}}
        _write(Path(out) / "slider" / f"{row['name']}.json", row)
        res.append(row)
    return res


def _done(out: str, strategy: str, i: int) -> bool:
    return (Path(out) / strategy / f"{STUDY_SEED}-{i:02d}.json").exists()


def run(out: str, workers: int, strategies, phantoms=None) -> None:
    """Run what is not finished in ``out``; ``phantoms`` (indices) limits the sweeps to those,
    in that order (scheduling only: each phantom's result does not depend on it)."""
    order = list(range(N)) if phantoms is None else list(phantoms)
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cpus, load {os.getloadavg()}",
          flush=True)
    t0 = time.time()
    jobs = []
    if "slider" in strategies and not all(_done(out, "slider", i) for i in range(N)):
        jobs.append(("slider", None))
    for s in ("active", "raster"):
        if s in strategies:
            jobs += [(s, i) for i in order if not _done(out, s, i)]
    with ProcessPoolExecutor(workers) as ex:
        pending = {}
        for s, i in jobs:
            fut = ex.submit(_slider, out) if s == "slider" else ex.submit(_sweep_one, (s, i, out))
            pending[fut] = (s, i)
        while pending:
            fin, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in fin:
                s, i = pending.pop(f)
                try:
                    f.result()
                    print(f"{time.time() - t0:7.0f} s: {s} {i} done, load {os.getloadavg()[0]:.1f}", flush=True)
                except Exception as err:  # noqa: BLE001 - one failure must not lose the rest
                    print(f"{time.time() - t0:7.0f} s: {s} {i} FAILED: {type(err).__name__}: {err}", flush=True)
    print(f"all in {time.time() - t0:.0f} s wall, load {os.getloadavg()}", flush=True)


def _rows(out: str, strategy: str) -> list[dict]:
    return [json.loads((Path(out) / strategy / f"{STUDY_SEED}-{i:02d}.json").read_text())
            for i in range(N) if _done(out, strategy, i)]


def _score(rows: list[dict], radius_mm: float) -> dict:
    from palpate.study.summary import wilson

    pos = [r for r in rows if r["nut"]]
    neg = [r for r in rows if not r["nut"]]
    found = [r for r in pos if r["detected"] and r["error_mm"] is not None and r["error_mm"] <= radius_mm]
    tn = [r for r in neg if not r["detected"]]
    errs = sorted(r["error_mm"] for r in found)
    return {"n": len(rows), "nuts": len(pos), "found": len(found), "free": len(neg), "tn": len(tn),
            "sens": wilson(len(found), len(pos)), "spec": wilson(len(tn), len(neg)),
            "err_median": statistics.median(errs) if errs else None, "err_max": errs[-1] if errs else None,
            "t_total": sum(r["probing_time_s"] for r in rows),
            "t_mean": sum(r["probing_time_s"] for r in rows) / len(rows) if rows else None}


def table(out: str) -> None:
    """The per-phantom table and the totals, Markdown."""
    from palpate.study.config import load_study_config

    radius_mm = 1e3 * load_study_config("study").experiment.match_radius
    rows = {s: {r["index"]: r for r in _rows(out, s)} for s in STRATEGIES}

    def cell(r):
        if r is None:
            return "not run"
        if not r["detected"]:
            ans = "none"
        elif r["error_mm"] is None:
            ans = "**nodule (false)**"
        else:
            ans = f"nodule {r['error_mm']:.2f} mm" + (" **(miss)**" if r["error_mm"] > radius_mm else "")
        return f"{ans}, {r['probing_time_s']:.1f} s"

    print("| phantom | nut | slider survey | raster | active |")
    print("|---|---|---|---|---|")
    _, draws = _draws()
    for i, dr, _ in draws:
        print(f"| {STUDY_SEED}-{i:02d} | {_what(dr)} | " + " | ".join(cell(rows[s].get(i))
                                                                     for s in ("slider", "raster", "active")) + " |")
    print()
    print("| strategy | phantoms | sensitivity (95 % CI) | specificity (95 % CI) | error [mm] median / max |"
          " probing time [s] total / mean |")
    print("|---|---|---|---|---|---|")
    for s in ("slider", "raster", "active"):
        rs = list(rows[s].values())
        if not rs:
            print(f"| {s} | 0 | | | | |")
            continue
        c = _score(rs, radius_mm)

        def ci(k, n, w):
            return "–" if not n else f"{k}/{n} = {k / n:.2f} ({w[0]:.2f}–{w[1]:.2f})"

        e = "–" if c["err_median"] is None else f"{c['err_median']:.2f} / {c['err_max']:.2f}"
        print(f"| {s} | {c['n']} | {ci(c['found'], c['nuts'], c['sens'])} | {ci(c['tn'], c['free'], c['spec'])} |"
              f" {e} | {c['t_total']:.0f} / {c['t_mean']:.1f} |")
    for s in ("raster", "active"):
        if not rows[s]:
            continue
        print(f"\n{s}:\n\n| phantom | answer | centre σ [mm] | stop | presses | force RMS [%] | path [mm] | wall [s] |")
        print("|---|---|---|---|---|---|---|---|")
        for _, r in sorted(rows[s].items()):
            x = r["extra"]
            print(f"| {r['name']} | {cell(r)} | {x.get('centre_sigma_mm')} | {x.get('stop')} | {x.get('presses')} |"
                  f" {x.get('force_rms_pct')} | {x.get('path_mm')} | {r['wall_s']:.0f} |")
    walls = {s: [r["wall_s"] for r in rows[s].values()] for s in STRATEGIES}
    print()
    for s, w in walls.items():
        if w:
            print(f"{s}: wall {min(w):.0f}-{max(w):.0f} s a phantom (median {sorted(w)[len(w) // 2]:.0f} s)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--strategies", nargs="+", choices=STRATEGIES, default=list(STRATEGIES))
    ap.add_argument("--phantoms", type=int, nargs="+", choices=range(N), metavar="I",
                    help="the sweeps of these phantom indices only, in this order")
    ap.add_argument("--table", action="store_true", help="print the tables of what finished and exit")
    a = ap.parse_args()
    if a.table:
        table(a.out)
    else:
        run(a.out, a.workers, a.strategies, a.phantoms)


if __name__ == "__main__":
    main()
