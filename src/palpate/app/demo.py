"""``palpate demo``: the paper's experiment end to end, on the digital twin.

Simulates scenarios I, II, III (continuum probe) and IV (rigid probe), three repeats
each, over several lateral passes (the run files and manifest are written to
``DIR/experiment``, the runs stay in memory); estimates every sample once
(docs/model.md §9.1: tare and pressure offsets from the free air); images the estimates
with the default settings (§9.1: contact at the lowest point of the tip sphere, Hertz
surface fit) and again with the ``paper`` preset's imaging definitions (§9: contact on
the tip axis, the linear surface formula) on the same estimates; writes the reports
``DIR/index.html`` and ``DIR/paper/index.html`` and ``DIR/summary.json``, and prints a
short summary.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from ..io.atomic import write_atomic
from ..io.errors import OutputDirectoryError
from .cli.argtypes import add_reality_option, int_at_least, positive_float

__all__ = ["NAME", "HELP", "configure", "run", "run_demo", "TARGETS", "PAPER_PRESET"]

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
#: the second imaging the demo reports: docs/model.md §9's imaging as the paper defines
#: it, on the same estimates as the first (so with the pressure offsets fitted: the
#: demo estimates each sample once; ``palpate image --preset paper`` reads them raw)
PAPER_PRESET = {"preset": "paper", "estimation": {"pressure_offsets": True}}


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


def _import_imaging() -> None:
    from ..plot import figures  # noqa: F401
    from . import image  # noqa: F401 - the imaging and the plotting, imported ahead


def _paper_imaging(est, man, manifest, out, settings, warns, figures) -> dict:
    """The demo's second imaging (the preset paper), written to ``out``; its summary."""
    from .image import image_estimated

    return image_estimated(est, man, manifest, out, settings, progress=False, warnings=warns,
                           figures=figures, links=[("the main report (defaults, docs/model.md §9.1)",
                                                    "../index.html")]).summary()


def run_demo(out_dir: str | Path = "demo-output", force: bool = False, *, seed: int = 0,
             passes: int = 3, repeats: int = 3, progress: bool = True,
             workers: int | None = None, sample_rate: float | None = None, figures: bool = True,
             reality=None) -> int:
    """Run the demo; return the exit code (0 when everything was written).

    Parameters
    ----------
    out_dir : output directory; an existing non-empty one needs ``force``
    force : replace the files of a previous demo in ``out_dir``
    seed : seed of the twin (the same seed gives the same numbers)
    passes : lateral passes of each scenario (for the 2D maps)
    repeats : runs per scenario and pass
    progress : progress bars on stderr
    workers : processes for the simulation (None: every core; 1: all in this process);
        with more than one, the second imaging runs in a process of its own beside the
        first. The numbers do not depend on it.
    sample_rate : the twin's sampling rate [Hz] (None: the phantom's, 50 Hz); with a
        lower one, fewer passes and repeats and no figures the demo is a smoke run of a
        few seconds, not the paper's statistics
    figures : draw the figures (most of the imaging's time)
    reality : the twin's ``[reality]`` (``"none"``, ``"tmtdyn"``, a TOML file; default the
        phantom's, none): the estimator is given the nominal robot (docs/simulator.md §7)
    """
    from ..estimation import estimate_experiment
    from ..imaging import ImagingSettings
    from ..imaging.paper_figures import PAPER_FIG9
    from ..io.experiment import Experiment
    from ..io.manifest import manifest_from_dict
    from .image import image_estimated
    from .simulate import simulate_experiment

    t0 = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not force:
        raise OutputDirectoryError(f"{out}: directory exists and is not empty; pass force=True "
                                   "to replace a previous demo's files")
    out.mkdir(parents=True, exist_ok=True)
    exp_dir = out / "experiment"
    phantom = None
    if sample_rate is not None:
        from ..sim.phantom import load_phantom

        phantom = load_phantom()
        phantom = phantom.model_copy(update={"setup": phantom.setup.model_copy(update={"sample_rate": sample_rate})})
    exp = simulate_experiment(exp_dir, passes=passes, repeats=repeats, seed=seed, phantom=phantom,
                              progress=progress, force=True, workers=workers, reality=reality)
    t_sim = time.perf_counter() - t0
    manifest = exp_dir / "manifest.json"
    man = manifest_from_dict(exp.manifest, str(manifest))
    s_default, s_paper = ImagingSettings(), ImagingSettings(**PAPER_PRESET)
    if s_default.for_estimation != s_paper.for_estimation:  # one estimate must serve both
        raise RuntimeError("the demo's two imagings need the same estimation settings")
    # the second imaging (most of its time is figures) in a second process while this one
    # draws the first: the same calls either way, so the same files. The process starts
    # (and imports the plotting) while this one estimates.
    pool = None
    if figures and (workers is None or workers > 1) and (os.cpu_count() or 1) > 1:
        pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
        pool.submit(_import_imaging)
    # the runs as simulated, in memory: estimated once, imaged twice
    est, warns = estimate_experiment(Experiment(man, manifest, tuple(r.record for r in exp.runs)),
                                     s_default.for_estimation)
    t_est = time.perf_counter() - t0 - t_sim
    second = (list(est), man, manifest, out / "paper", s_paper, warns, figures)
    try:
        fut = pool.submit(_paper_imaging, *second) if pool is not None else None
        img = image_estimated(list(est), man, manifest, out, s_default, progress=progress,
                              warnings=warns, figures=figures,
                              links=[("the same estimates imaged with the preset paper "
                                      "(docs/model.md §9)", "paper/index.html")])
        m = img.summary()
        mp = fut.result() if fut is not None else _paper_imaging(*second)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    head, head_p = _headline(m), _headline(mp)
    elapsed = time.perf_counter() - t0
    summary = {
        **head,
        "elapsed_s": elapsed,
        "simulate_s": t_sim,
        "estimate_s": t_est,
        "imaging_s": elapsed - t_sim - t_est,
        "targets": TARGETS,
        "meets_target": _verdict(head),
        "settings": "docs/model.md §9.1 definitions (palpate image defaults)",
        "paper": {**head_p, "meets_target": _verdict(head_p), "settings": PAPER_PRESET,
                  "report": str(out / "paper" / "index.html"),
                  "paper_comparison": mp.get("paper_comparison")},
        # the paper's Fig. 9 read on the default maps, and the paper's own figures
        "paper_comparison": m.get("paper_comparison"),
        "paper_comparison_ideal_sensors": m.get("paper_comparison_ideal_sensors"),
        "paper_figures": PAPER_FIG9,
        "continuum_only": m.get("continuum_only"),
        "experiment": {"runs": len(exp.files), "seed": seed, "passes": passes,
                       "repeats": repeats, "sample_rate_hz": sample_rate, "figures": figures,
                       "invalid_samples": exp.summary.get("invalid_samples")
                       if isinstance(exp.summary, dict) else None},
        "report": str(out / "index.html"),
        "warnings": list(img.warnings.texts()),
        "imaging": m,
    }
    write_atomic(out / "summary.json", json.dumps(summary, indent=2, default=str))
    _print(summary, out)
    return 0 if img.complete else 1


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
    p.add_argument("--passes", type=int_at_least(1), default=3, metavar="N",
                   help="lateral passes of each scenario, for the 2D maps (default %(default)s)")
    p.add_argument("--repeats", type=int_at_least(1), default=3, metavar="N",
                   help="runs per scenario and pass (default %(default)s; 1 with --passes 1 is a "
                   "quick look, not the paper's statistics)")
    p.add_argument("--seed", type=int_at_least(0), default=0, metavar="S",
                   help="seed of the twin (default %(default)s)")
    p.add_argument("--workers", type=int_at_least(1), default=None, metavar="N",
                   help="processes (default: every core); the numbers do not depend on it")
    p.add_argument("--sample-rate", type=positive_float, default=None, metavar="HZ",
                   help="the twin's sampling rate (default: the phantom's, 50 Hz)")
    p.add_argument("--no-figures", action="store_true", help="tables, summary and reports without figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_reality_option(p)


def run(args: argparse.Namespace) -> int:
    rc = run_demo(Path(args.out), force=args.force, seed=args.seed, passes=args.passes, repeats=args.repeats,
                  progress=not args.no_progress, workers=args.workers, sample_rate=args.sample_rate,
                  figures=not args.no_figures, reality=args.reality)
    return rc if isinstance(rc, int) and not isinstance(rc, bool) else 0
