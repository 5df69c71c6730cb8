"""``palpate demo``: the paper's experiment end to end, on the digital twin.

Simulates scenarios I, II, III (continuum probe) and IV (rigid probe), three repeats
each, over several lateral passes; images the result with the default settings
(docs/model.md §9.1: contact at the lowest point of the tip sphere, Hertz surface fit,
pressure offsets from the free air) and again with the ``paper`` preset (§9 as the
paper defines it); writes the reports ``DIR/index.html`` and ``DIR/paper/index.html``
and ``DIR/summary.json``, and prints a short summary.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path
from typing import Any

from ..io.atomic import write_atomic
from ..io.errors import OutputDirectoryError

__all__ = ["NAME", "HELP", "configure", "run", "run_demo", "TARGETS", "REFINED", "PAPER_PRESET"]

NAME = "demo"
HELP = "simulate the paper's experiment, image it and write a report"
DESCRIPTION = "Run the end-to-end demo and write its outputs to a directory."

#: accuracy targets of the demo, with the paper's figures for scale
TARGETS = {
    "tip_force_error_pct": 5.0,   # paper: 6-20 %
    "surface_error_mm": 0.12,     # paper: 0.17 mm
    "kz_error_pct": 10.0,
    "nodule_error_mm": 2.0,
    "nodule_error_mm_continuum": 2.0,  # the continuum probe alone, rigid probe left out
}
#: the options that used to be "refined" are docs/model.md §9.1, now the defaults
REFINED = {"contact_point": "sphere", "surface_exponent": 1.5}
#: the second imaging the demo reports: docs/model.md §9 as the paper defines it
PAPER_PRESET = {"preset": "paper"}


def _num(x) -> float | None:
    if x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(v) else v


def _headline(m: dict[str, Any]) -> dict[str, Any]:
    """The summary.json keys from an imaging summary (``ImagingResult.summary()``)."""
    tf = m.get("tip_force_error_pct") or {}
    return {
        # |F_B - F_true| / |F_true| averaged over y_t, per scenario [%]
        "tip_force_error_pct": {sc: _num(v.get("norm")) for sc, v in tf.items()},
        "surface_error_mm": _num((m.get("surface_error_mm") or {}).get("map")),
        "kz_error_pct": _num((m.get("kz_error_pct") or {}).get("map")),
        "ky_error_pct": _num((m.get("ky_error_pct") or {}).get("map")),
        "nodule_error_mm": _num(m.get("nodule_error_mm")),
        "nodule_detected": bool((m.get("nodule") or {}).get("detected")),
        # which probe's maps gave the headline detection, and the continuum probe alone
        "nodule_probe": (m.get("nodule") or {}).get("probe"),
        "nodule_detected_continuum": bool((m.get("nodule_B") or {}).get("detected")),
        "nodule_error_mm_continuum": _num((m.get("nodule_B") or {}).get("error_mm")),
    }


def _verdict(h: dict[str, Any]) -> dict[str, bool | None]:
    tf = [v for v in h["tip_force_error_pct"].values() if v is not None]
    out: dict[str, bool | None] = {
        "tip_force_error_pct": (max(tf) <= TARGETS["tip_force_error_pct"]) if tf else None}
    for k in ("surface_error_mm", "kz_error_pct", "nodule_error_mm"):
        out[k] = None if h[k] is None else h[k] <= TARGETS[k]
    e = h.get("nodule_error_mm_continuum")
    out["nodule_error_mm_continuum"] = (e is not None and e <= TARGETS["nodule_error_mm_continuum"])
    return out


def run_demo(out_dir: str | Path = "demo-output", force: bool = False, *, seed: int = 0,
             passes: int = 3, repeats: int = 3, progress: bool = True,
             workers: int | None = None, reality=None) -> int:
    """Run the demo; return the exit code (0 when everything was written).

    Parameters
    ----------
    out_dir : output directory; an existing non-empty one needs ``force``
    force : replace the files of a previous demo in ``out_dir``
    seed : seed of the twin (the same seed gives the same numbers)
    passes : lateral passes of each scenario (for the 2D maps)
    repeats : runs per scenario and pass
    progress : progress bars on stderr
    workers : processes for the simulation and the second imaging (None: every core;
        1: all in this process). The numbers do not depend on it.
    reality : the twin's ``[reality]`` (``"none"``, ``"tmtdyn"``, a TOML file; default the
        phantom's, none): the estimator is given the nominal robot (docs/simulator.md §7)
    """
    from ..imaging.paper_figures import PAPER_FIG9
    from ..rod import estimate
    from ..sim.parallel import resolve_workers
    from .image import image_experiment
    from .simulate import simulate_experiment

    t0 = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not force:
        raise OutputDirectoryError(f"{out}: directory exists and is not empty; pass force=True "
                                   "to replace a previous demo's files")
    out.mkdir(parents=True, exist_ok=True)
    exp_dir = out / "experiment"
    exp = simulate_experiment(exp_dir, passes=passes, repeats=repeats, seed=seed,
                              progress=progress, force=True, workers=workers, reality=reality)
    t_sim = time.perf_counter() - t0
    manifest = exp_dir / "manifest.json"
    # the two imagings are independent: with two or more cores the preset paper's runs
    # in a second process meanwhile, each imaging's estimates on one thread
    side = resolve_workers(workers, 2) > 1
    pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) if side else None
    try:
        job = pool.submit(_image_paper, manifest, out / "paper", 1) if pool else None
        img = image_experiment(manifest, out, progress=progress,
                               estimator=partial(estimate, workers=1) if side else None,
                               links=[("the same experiment imaged with the preset paper "
                                       "(docs/model.md §9)", "paper/index.html")])
        m = img.summary()
        mp = job.result() if job else _image_paper(manifest, out / "paper", None)
    finally:
        if pool:
            pool.shutdown(cancel_futures=True)
    head, head_p = _headline(m), _headline(mp)
    elapsed = time.perf_counter() - t0
    summary = {
        **head,
        "elapsed_s": elapsed,
        "simulate_s": t_sim,
        "targets": TARGETS,
        "meets_target": _verdict(head),
        "settings": "docs/model.md §9.1 definitions (palpate image defaults)",
        # the refined options are the defaults now: the same imaging as above
        "refined": {**head, "meets_target": _verdict(head), "settings": REFINED,
                    "report": str(out / "index.html")},
        "paper": {**head_p, "meets_target": _verdict(head_p), "settings": PAPER_PRESET,
                  "report": str(out / "paper" / "index.html"),
                  "paper_comparison": mp.get("paper_comparison")},
        # the paper's Fig. 9 read on the default maps, and the paper's own figures
        "paper_comparison": m.get("paper_comparison"),
        "paper_comparison_ideal_sensors": m.get("paper_comparison_ideal_sensors"),
        "paper_figures": PAPER_FIG9,
        "continuum_only": m.get("continuum_only"),
        "experiment": {"runs": len(exp.files), "seed": seed, "passes": passes,
                       "repeats": repeats, "invalid_samples": exp.summary.get("invalid_samples")
                       if isinstance(exp.summary, dict) else None},
        "report": str(out / "index.html"),
        "warnings": list(img.warnings),
        "imaging": m,
    }
    write_atomic(out / "summary.json", json.dumps(summary, indent=2, default=str))
    _print(summary, out)
    return 0 if img.complete else 1


def _image_paper(manifest: Path, out: Path, estimate_workers: int | None) -> dict[str, Any]:
    """The imaging with the preset paper (maybe in another process); its summary."""
    from ..imaging import ImagingSettings
    from ..rod import estimate
    from .image import image_experiment

    res = image_experiment(manifest, out, ImagingSettings(**PAPER_PRESET), progress=False,
                           estimator=partial(estimate, workers=estimate_workers),
                           links=[("the main report (defaults, docs/model.md §9.1)",
                                   "../index.html")])
    return res.summary()


def _print(s: dict[str, Any], out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    def f(v, unit=""):
        return "—" if v is None else f"{v:.3g}{unit}"

    def mark(ok):
        return "" if ok is None else (" ✓" if ok else " ✗")

    con = Console()
    t = Table(title="palpate demo: the paper's experiment on the digital twin")
    t.add_column("quantity")
    t.add_column("defaults (§9.1)", justify="right")
    t.add_column("preset paper (§9)", justify="right")
    t.add_column("target", justify="right")
    r = s["paper"]
    for sc, v in s["tip_force_error_pct"].items():
        t.add_row(f"tip force error, scenario {sc}", f(v, " %"),
                  f(r["tip_force_error_pct"].get(sc), " %"), f"≤ {TARGETS['tip_force_error_pct']} %")
    rows = [("surface profile error", "surface_error_mm", " mm"),
            ("k_z error vs truth map", "kz_error_pct", " %"),
            ("k_y error vs truth map", "ky_error_pct", " %"),
            ("nodule centre error", "nodule_error_mm", " mm")]
    for label, key, unit in rows:
        tgt = f"≤ {TARGETS[key]}{unit}" if key in TARGETS else ""
        t.add_row(label, f(s[key], unit) + mark(s["meets_target"].get(key)),
                  f(r[key], unit) + mark(r["meets_target"].get(key)), tgt)
    t.add_row("nodule found by the continuum probe alone",
              "yes" if s["nodule_detected_continuum"] else "no",
              "yes" if r["nodule_detected_continuum"] else "no", "")
    t.add_row("its centre error", f(s["nodule_error_mm_continuum"], " mm")
              + mark(s["meets_target"].get("nodule_error_mm_continuum")),
              f(r["nodule_error_mm_continuum"], " mm")
              + mark(r["meets_target"].get("nodule_error_mm_continuum")), "≤ 2 mm")
    pc, pp = s.get("paper_comparison") or {}, r.get("paper_comparison") or {}
    for key, label, unit in (("rigid_kz_rise_pct", "rigid k_z rise over the nodule", " %"),
                             ("rigid_ky_rise_pct", "rigid k_y rise before it", " %"),
                             ("continuum_kz_rise_pct", "continuum k_z rise", " %"),
                             ("continuum_ky_rise_pct", "continuum k_y rise", " %"),
                             ("ky_lead_mm", "k_y peak before k_z peak", " mm"),
                             ("kstar_ratio_rigid_continuum", "rigid / continuum k*", "×")):
        ref = s.get("paper_figures", {}).get(key)
        t.add_row(label, f(pc.get(key), unit), f(pp.get(key), unit),
                  f"paper ≈ {ref:g}{unit}" if ref is not None else "")
    con.print(t)
    con.print(f"report: {out / 'index.html'}   summary: {out / 'summary.json'}   "
              f"elapsed: {s['elapsed_s']:.1f} s")


# --------------------------------------------------------------------------- command

def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--out", default="demo-output", metavar="DIR",
                   help="output directory (default %(default)s)")
    p.add_argument("--force", action="store_true", help="replace an existing output directory")
    from .cli.argtypes import add_reality_option

    add_reality_option(p)


def run(args: argparse.Namespace) -> int:
    rc = run_demo(Path(args.out), force=args.force, reality=args.reality)
    return rc if isinstance(rc, int) and not isinstance(rc, bool) else 0
