"""``palpate image``: stiffness imaging of an experiment, written to a directory.

:func:`image_experiment` is the job: :func:`palpate.estimation.estimate_manifest` reads the
manifest and its runs (:func:`palpate.io.read_experiment`) and estimates them, and
:func:`image_estimated` images runs already estimated (the demo estimates once and
images twice): :func:`palpate.imaging.process_runs` computes, :mod:`palpate.plot` draws
and renders, and this module writes tables, maps, figures and the report.
The report ``index.html`` is first written as a placeholder that says the
imaging is incomplete, and atomically replaced by the full report at the end, so a crash
never leaves a half-written report that looks finished.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..estimation import EstimatedRun, estimate_manifest
from ..imaging import ImagingResult, ImagingSettings, process_runs
from ..imaging.next_lane import coef_arrays, matched_json
from ..imaging.result import jsonable
from ..imaging.settings import load_settings, parse_overrides
from ..imaging.settings_groups import SmoothingSettings
from ..io.atomic import write_atomic
from ..io.manifest import Manifest, read_manifest
from ..notices import NoticeKind, Notices
from .cli.argtypes import int_at_least
from .cli.errors import EXIT_INTERRUPTED, EXIT_OK, UserError, print_error, print_warning
from .cli.progress import ProgressBar

__all__ = ["NAME", "HELP", "configure", "run", "image_experiment", "image_estimated"]

NAME = "image"
HELP = "stiffness imaging of an experiment (tables, maps, figures, report)"
DESCRIPTION = (
    "Image an experiment: estimate the tip loads of its runs from the base readings, "
    "pre-process (contact trimming, moving average, y_t resampling), compute k, k*, the "
    "surface, maps and the nodule detection, and write Table I, figures and a "
    "self-contained index.html to DIR.")


def _csv_text(header: list[str], rows: list[list[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow(["" if (isinstance(v, float) and not math.isfinite(v)) else
                    (f"{v:.10g}" if isinstance(v, float) else v) for v in r])
    return buf.getvalue()


def image_experiment(manifest_path: str | Path, out_dir: str | Path,
                     settings: ImagingSettings | None = None, progress: bool = True, *,
                     estimator: Callable | None = None, figures: bool = True,
                     links: list[tuple[str, str]] | None = None) -> ImagingResult:
    """Image an experiment: read, estimate, pre-process, image, plot, report.

    Parameters
    ----------
    manifest_path : path of ``manifest.json`` (or its directory)
    out_dir : output directory (created; existing files of the same names are replaced
        — ``palpate image`` refuses an existing non-empty directory without ``--force``)
    settings : :class:`ImagingSettings`, defaults if None
    progress : show a rich progress bar on stderr
    estimator : replaces :func:`palpate.rod.estimate` (see
        :data:`palpate.estimation.stage.Estimator`)
    figures : write the figures (False: tables and report only)
    links : (label, relative URL) of related reports to link from this one

    Returns
    -------
    :class:`ImagingResult`

    Raises
    ------
    ManifestError
        When the manifest itself is unusable.
    ImagingInputError
        When no run has a single estimated sample (every file missing, say); the report
        says so. Every other problem becomes a warning.

    Output files (in ``out_dir``): ``index.html`` (the report), ``table1.md``,
    ``table1.csv``, ``pairs.csv``, ``summary.json`` is *not* written here (the demo's),
    ``imaging.json`` (headline numbers, detection, warnings, trimming), ``settings.json``,
    ``maps.npz``, ``profiles/<run>.csv``, ``figures/fig*.png`` (+ svg/pdf if asked).
    """
    t0 = time.perf_counter()
    s = settings or ImagingSettings()
    mpath = Path(manifest_path)
    if mpath.is_dir():
        mpath = mpath / "manifest.json"

    def job(bar) -> tuple[list[EstimatedRun], Manifest, list[str]]:
        man, _ = read_manifest(mpath)  # fail early on an unusable manifest
        if bar:
            bar.task("estimating runs", len(man.runs))

        def tick(name):
            if bar:
                bar.update(advance=1, description=f"estimating {name}")

        est, man, warns = estimate_manifest(mpath, s.for_estimation, slider_speed=s.experiment.slider_speed,
                                            estimator=estimator, progress=tick)
        return list(est), man, warns

    return _with_report(mpath, Path(out_dir), s, progress, figures, links, t0, job)


def image_estimated(runs: list[EstimatedRun], manifest: Manifest, manifest_path: str | Path,
                    out_dir: str | Path, settings: ImagingSettings | None = None,
                    progress: bool = True, *, warnings: Notices | None = None,
                    figures: bool = True, links: list[tuple[str, str]] | None = None
                    ) -> ImagingResult:
    """Image runs already estimated (:func:`palpate.estimation.estimate_runs`) and write
    the outputs of :func:`image_experiment`; ``warnings`` are the earlier stages'."""
    t0 = time.perf_counter()
    s = settings or ImagingSettings()
    mpath = Path(manifest_path)
    return _with_report(mpath, Path(out_dir), s, progress, figures, links, t0,
                        lambda bar: (list(runs), manifest, Notices(warnings or ())))


def _with_report(mpath: Path, out: Path, s: ImagingSettings, progress: bool, figures: bool,
                 links, t0: float, job) -> ImagingResult:
    """Write the placeholder report, run ``job(bar)`` -> (runs, manifest, warnings) and
    image; a failure is said in the report."""
    from ..plot.report_html import failure_html, placeholder_html  # matplotlib-free

    out.mkdir(parents=True, exist_ok=True)
    report = out / "index.html"
    write_atomic(report, placeholder_html(str(mpath)))

    bar = ProgressBar("always", remaining=False) if progress else None
    try:
        runs, man, warns = job(bar)
        return _image(runs, man, warns, mpath, out, s, bar, figures, t0, links)
    except BaseException as err:
        # say so in the report rather than leave the placeholder (or nothing) behind
        try:
            write_atomic(report, failure_html(str(mpath), err))
        except Exception:
            pass
        raise
    finally:
        if bar:
            bar.close()


def _image(runs: list[EstimatedRun], man: Manifest, warns: Notices, mpath: Path, out: Path,
           s: ImagingSettings, bar, figures: bool, t0: float,
           links: list[tuple[str, str]] | None = None) -> ImagingResult:
    from ..plot.report_html import render_report

    report = out / "index.html"
    _require_usable(mpath, runs, warns)
    h = s.experiment.surface_height or man.surface_height
    nod = man.nodule
    true_nod = (nod.x_t, nod.y_t) if nod else None
    if bar:
        if bar.has_task:  # estimated here, not handed in: close that line
            bar.update(description="estimated runs")
        bar.task("imaging", 4)
    core = process_runs(runs, s, surface_height=float(h), true_nodule=true_nod,
                        warnings=warns)
    res = ImagingResult(core, out, warnings=core.warnings, manifest=man,
                        manifest_path=mpath, links=tuple(links or ()))
    if bar:
        bar.update(advance=1, description="writing tables")
    files, notes = _write_tables(res)
    res = replace(res, files=files, warnings=res.warnings + notes)
    if bar:
        bar.update(advance=1, description="drawing figures")
    if figures:
        try:
            from ..plot import make_figures  # matplotlib: only when drawing

            figs, fw = make_figures(core, out / "figures", s.output.formats, s.output.dpi)
            res = replace(res, figures=figs, warnings=res.warnings + fw)
        except Exception as err:  # a broken figure must not lose the report
            res = replace(res, warnings=res.warnings + Notices.one(
                NoticeKind.FIGURE, f"figures could not be drawn: {type(err).__name__}: {err}"))
    if bar:
        bar.update(advance=1, description="writing report")
    res = replace(res, elapsed_s=time.perf_counter() - t0)
    written, notes = _guard("imaging", lambda: write_atomic(
        out / "imaging.json", json.dumps(_result_json(res), indent=2, allow_nan=False)))
    res = replace(res, files={**res.files, **written, "report": report}, warnings=res.warnings + notes)
    html = render_report(res)
    write_atomic(report, html)
    if bar:
        bar.update(advance=1, description="done")
    return replace(res, complete=True, elapsed_s=time.perf_counter() - t0)


def _require_usable(mpath: Path, runs, warns: Notices) -> None:
    """"No nodule" from no data would be a wrong answer: without a single estimated sample
    the imaging stops with an error that says why (the loader's warnings)."""
    from ..imaging import ImagingInputError

    if any(np.isfinite(np.asarray(r.contact, dtype=float)).all(axis=-1).any() for r in runs):
        return
    what = ("none of its runs could be read" if not runs
            else f"none of its {len(runs)} run(s) has a single estimated sample")
    why = "; ".join(warns.texts()[:3]) + (f"; and {len(warns) - 3} more" if len(warns) > 3 else "")
    raise ImagingInputError(f"{mpath}: nothing to image: {what}" + (f" ({why})" if why else ""))


def _guard(key: str, fn: Callable[[], Path]) -> tuple[dict[str, Path], Notices]:
    """({key: the file fn wrote}, no notice), or ({}, the notice that it could not)."""
    try:
        return {key: fn()}, Notices()
    except Exception as err:
        return {}, Notices.one(NoticeKind.OUTPUT, f"could not write {key}: {type(err).__name__}: {err}")


def _write_tables(res: ImagingResult) -> tuple[dict[str, Path], Notices]:
    """Write the tables, maps and profiles; returns (name -> file, notices of failures)."""
    from ..plot.report_html import pairs_csv, table1_csv, table1_markdown
    out, core = res.out_dir, res.core
    jobs: list[tuple[str, Callable[[], Path]]] = [
        ("table1_md", lambda: write_atomic(out / "table1.md", table1_markdown(core))),
        ("table1_csv", lambda: write_atomic(out / "table1.csv", table1_csv(core.table))),
        ("pairs_csv", lambda: write_atomic(out / "pairs.csv", pairs_csv(core.pair_table))),
        ("settings", lambda: write_atomic(out / "settings.json",
                                          json.dumps(core.settings.to_json_dict(), indent=2)))]

    def maps():
        buf = io.BytesIO()
        np.savez_compressed(buf, x=core.maps.x, y=core.maps.y,
                            **{k: v for k, v in core.maps.values.items()},
                            **coef_arrays(core))
        return write_atomic(out / "maps.npz", buf.getvalue())

    jobs.append(("maps", maps))
    for p in core.runs:
        if not p.channels:
            continue
        names = sorted(p.channels)
        # one checked look-up per channel, not one per sample
        cols = [np.asarray(core.grid, dtype=float)] + [np.asarray(p.channels[k], dtype=float) for k in names]
        rows = np.column_stack(cols).tolist()
        stem = Path(p.run.name).stem
        jobs.append((f"profile:{p.run.name}", lambda rows=rows, names=names, stem=stem: write_atomic(
            out / "profiles" / f"{stem}.csv", _csv_text(["y_t"] + names, rows))))
    files: dict[str, Path] = {}
    notes = Notices()
    for key, fn in jobs:
        f, n = _guard(key, fn)
        files.update(f)
        notes += n
    return files, notes


def _result_json(res: ImagingResult) -> dict[str, Any]:
    core = res.core
    runs = []
    for p in core.runs:
        w = p.window
        t = p.run.t
        runs.append({
            "file": p.run.name, "scenario": p.run.scenario, "repeat": p.run.repeat,
            "probe": p.run.probe, "pass_x": p.run.pass_x, "used": p.used,
            "samples": p.n_samples, "excluded": p.n_excluded,
            "onset_s": float(t[w.onset]) if w.onset is not None else None,
            "kept_s": [float(t[w.start]) if w.start < len(t) else None,
                       float(t[w.stop - 1]) if w.stop > 0 else None],
            "trim_method": w.method, "trim_note": w.note,
            "y_range_m": list(p.y_range),
            "pressure_offsets": p.run.pressure_fit.to_dict() if p.run.pressure_fit else None,
        })
    return jsonable({
        "summary": res.summary(),
        "nodule": core.nodule.to_dict(),
        "surface_height_m": core.surface_height,
        "grid_m": [float(core.grid[0]), float(core.grid[-1]), len(core.grid)]
        if len(core.grid) else None,
        "passes_m": core.passes,
        "runs": runs,
        "matched": matched_json(core),
        "warnings": list(res.warnings.texts()),
        "settings": core.settings.to_json_dict(),
    })


# --------------------------------------------------------------------------- command

def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("manifest", type=Path, help="experiment manifest.json (or its directory)")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="DIR",
                   help="output directory")
    p.add_argument("--force", action="store_true",
                   help="write into DIR even if it already holds files (replaces ours)")
    p.add_argument("--settings", type=Path, metavar="FILE",
                   help="imaging settings, TOML or JSON: one table per group ([smoothing], [detection], "
                   "...; docs/imaging.md), as the settings.json palpate image writes")
    p.add_argument("--preset", choices=["default", "paper"], default=None,
                   help="named definitions: default = docs/model.md §9.1 (sphere contact point, "
                   "Hertz surface, pressure offsets from free air); paper = §9 as the paper "
                   "defines them (--set still wins)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one setting by its dotted key, e.g. --set smoothing.window=50 or "
                   "--set smoothing.method=rts (VALUE read as JSON, else as text); repeatable")
    p.add_argument("--window", type=int_at_least(1), metavar="N",
                   help="smoothing window in samples (default "
                   f"{SmoothingSettings.model_fields['window'].default}; the paper used 100)")
    p.add_argument("--format", dest="formats", nargs="+", choices=["png", "svg", "pdf"],
                   help="figure formats (default png)")
    p.add_argument("--no-figures", action="store_true", help="tables and report only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _settings(args: argparse.Namespace) -> ImagingSettings:
    s = load_settings(args.settings) if args.settings else ImagingSettings()
    extra = list(args.overrides or [])
    if getattr(args, "preset", None):
        extra.insert(0, f"preset={args.preset}")
    if args.window is not None:
        extra.append(f"smoothing.window={args.window}")
    if args.formats:
        extra.append("output.formats=" + json.dumps(list(args.formats)))
    return parse_overrides(extra, s) if extra else s


def run(args: argparse.Namespace) -> int:
    """Run ``palpate image``; bad input raises a user error (exit 1, one line)."""
    s = _settings(args)
    man = args.manifest
    if not (man.is_file() or (man.is_dir() and (man / "manifest.json").is_file())):
        raise UserError(f"{man}: manifest not found")
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not args.force:
        raise UserError(f"{out}: output directory is not empty; use --force to write into it "
                        "(files of the same names are replaced)")
    try:
        res = image_experiment(man, out, s, progress=not args.no_progress,
                               figures=not args.no_figures)
    except KeyboardInterrupt:
        print_error("interrupted; the report in the output directory says it is incomplete")
        return EXIT_INTERRUPTED
    for w in res.warnings:
        print_warning(w)
    n = res.nodule
    probe = {"B": "continuum probe", "T": "continuum probe, tip sensor",
             "R": "rigid probe"}.get(res.summary()["nodule"].get("probe"), "")
    nod = (f"nodule at x_t = {1e3 * n.centre[0]:.1f} mm, y_t = {1e3 * n.centre[1]:.1f} mm "
           f"(confidence {n.confidence:.2f}, {probe})" if n.detected else "no nodule detected")
    print(f"imaged {len(res.core.runs)} runs in {res.elapsed_s:.1f} s; {nod}; "
          f"{len(res.warnings)} warning(s)")
    print(f"report: {res.report_path}")
    sys.stdout.flush()
    return EXIT_OK
