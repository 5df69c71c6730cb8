"""``palpate study``: detection performance over many random phantoms, on Dask.

Draws ``--phantoms`` random phantoms from ``--seed`` (ranges in ``study.toml``), runs
each one's probing experiment, estimation, imaging and detection as one Dask task,
appends one row per finished phantom to ``DIR/results.csv``, and writes the summary
(``study.json``), the figures (``plot/``) and the page (``index.html``). A rerun with
the same ``DIR`` and settings skips the finished phantoms. See docs/study.md.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

from ..io.atomic import write_atomic
from ..notices import NoticeKind, Notices
from .cli.argtypes import int_at_least
from .cli.errors import UserError, print_error
from .cli.progress import ProgressBar

NAME = "study"
HELP = "detection performance (sensitivity, specificity, ROC) over many random phantoms, on Dask"

STUDY_FORMAT = "palpate-study/1"


class StudyOptionError(UserError):
    """A command-line option or study setting that cannot be used."""


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``palpate study`` arguments."""
    parser.description = __doc__.split("\n\n")[1].replace("\n", " ").replace("``", "")  # no reST in --help
    parser.add_argument("--phantoms", type=int_at_least(1, "positive"), required=True, metavar="N",
                        help="number of random phantoms")
    parser.add_argument("--seed", type=int_at_least(0, "non-negative"), default=0, metavar="S",
                        help="study seed: phantom i depends on (S, i) only (default 0)")
    parser.add_argument("--scenarios", nargs="+", metavar="NAME",
                        help="scenarios simulated on every phantom (default: the config's, I II III)")
    parser.add_argument("--repeats", type=int_at_least(1, "positive"), metavar="R",
                        help="runs per scenario and pass (default: the config's)")
    parser.add_argument("--passes", type=int_at_least(1, "positive"), metavar="P",
                        help="lateral passes per scenario (default: the config's)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="Dask scheduler tcp://HOST:PORT (default: $DASK_SCHEDULER_ADDRESS, "
                        "else a local cluster)")
    parser.add_argument("--workers", type=int_at_least(1, "positive"), metavar="W",
                        help="local cluster worker processes (default: one per core)")
    parser.add_argument("--config", default="study", metavar="TOML",
                        help="study config (default: the shipped configs/study.toml)")
    parser.add_argument("-o", "--out", required=True, metavar="DIR",
                        help="study directory (created; reusing it resumes the study)")
    parser.add_argument("--second-look", type=int, choices=(0, 1, 2), metavar="N",
                        help="extra passes through an undecided best candidate after the survey "
                        "(default: the config's, 2)")
    parser.add_argument("--null-twins", action="store_true",
                        help="also image each nut phantom's null twin (nut off) and report the "
                        "paired signal, the detectable flag and the binned sensitivity")
    parser.add_argument("--null-only", action="store_true",
                        help="every phantom with its nut off: a null-phantom calibration set; "
                        "writes DIR/null-calibration.toml for the setting detection.calibration")
    parser.add_argument("--cache", metavar="DIR",
                        help="cache of the simulated runs (reused by any study with the same "
                        "phantoms; re-imaging then costs no simulation)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    from .cli.argtypes import add_reality_option

    add_reality_option(parser)


def load_config(args: argparse.Namespace):
    """The study config with the command-line overrides (validated again)."""
    from ..config import validate_config
    from ..study import StudyConfig, load_study_config

    cfg = load_study_config(args.config)
    data = cfg.model_dump(mode="json")
    e = data["experiment"]
    if args.scenarios:
        e["scenarios"] = list(args.scenarios)
        # subsets that name a scenario no longer simulated are dropped, not an error
        e["subsets"] = [s for s in e["subsets"] if set(s) <= set(args.scenarios)]
    for key in ("repeats", "passes", "second_look"):
        if getattr(args, key, None) is not None:
            e[key] = getattr(args, key)
    for key in ("null_twins", "null_only"):
        if getattr(args, key, False):
            e[key] = True
    return validate_config(StudyConfig, data, f"{args.config} (with the command-line options)")


def study_settings(cfg, seed: int, phantom, robot) -> dict[str, Any]:
    """What fixes every row of a study (hashed; the phantom count is not part of it)."""
    return {"format": STUDY_FORMAT, "seed": int(seed), "config": cfg.model_dump(mode="json"),
            "phantom": phantom.to_dict(), "robot": robot.model_dump(mode="json", exclude_none=True),
            "imaging": {}}


class _Bar:
    """Phantoms done, rate and ETA (the shared :class:`ProgressBar`), or nothing."""

    def __init__(self, enabled: bool, total: int, done: int):
        self.bar = ProgressBar("always" if enabled and total else "never", unit="phantoms")
        self.t0 = time.perf_counter()
        self.start_done = done
        self.bar.task("study", total)
        self.bar.update(done, total)

    def advance(self, done: int) -> None:
        dt = time.perf_counter() - self.t0
        n = done - self.start_done
        rate = f"{60 * n / dt:.1f} phantoms/min" if dt > 0 and n else "study"
        self.bar.update(done, description=rate)

    def close(self) -> None:
        self.bar.close()


def base_phantom(phantom, reality):
    """The study's base phantom with ``--reality`` (None: the phantom's own table). Each
    drawn phantom keeps it and draws its own reality from its twin seed."""
    if reality is None:
        return phantom
    from ..sim.reality import load_reality

    return phantom.model_copy(update={"reality": load_reality(reality)})


def run_in_dir(args: argparse.Namespace, *, client=None, delay_s: float = 0.0,
               figures: bool = True) -> dict[str, Any]:
    """Run (or resume) a study into ``args.out``; returns the study.json content.

    ``client`` runs the tasks on an existing ``distributed.Client`` (tests);
    ``delay_s`` delays every task (tests: to kill a worker during one); ``figures``
    False skips the figures (tests).
    """
    from ..config import load_robot
    from ..io.study_results import StudyResults, StudySettingsMismatch
    from ..sim import load_phantom
    from ..study import PhantomSpec, check_area, open_client, result_row, run_study

    t0 = time.perf_counter()
    cfg = load_config(args)
    base = base_phantom(load_phantom(cfg.phantom), getattr(args, "reality", None))
    robot = load_robot(cfg.robot)
    try:
        check_area(cfg, base)
    except ValueError as err:
        raise StudyOptionError(f"{args.config}: [{err}]") from None
    unknown = [s for s in cfg.experiment.scenarios if s not in base.scenario_names]
    if unknown:
        raise StudyOptionError(f"--scenarios: unknown scenario(s) {', '.join(unknown)}; the phantom "
                               f"config {cfg.phantom!r} has {', '.join(base.scenario_names)}")
    if args.scheduler is not None and args.workers is not None:
        raise StudyOptionError("--workers: not with --scheduler (the cluster's workers are started "
                               "with `dask worker`)")
    settings = study_settings(cfg, args.seed, base, robot)
    try:
        table = StudyResults.open(args.out, settings)
    except StudySettingsMismatch as err:
        raise StudyOptionError(str(err)) from None
    n = args.phantoms
    todo = [i for i in range(n) if i not in table.rows]
    cache = str(Path(args.cache).resolve()) if getattr(args, "cache", None) else None
    specs = [PhantomSpec(i, args.seed, cfg, settings["phantom"], settings["robot"], delay_s=delay_s,
                         cache=cache) for i in todo]
    bar = _Bar(not args.no_progress, n, n - len(todo))
    counted = {"new": 0}

    def on_result(res) -> None:
        if table.append(result_row(res)):
            counted["new"] += 1
        bar.advance(sum(1 for i in range(n) if i in table.rows))

    workers = None
    timing = {"setup_s": time.perf_counter() - t0}
    try:
        if client is not None:
            workers = len(client.scheduler_info().get("workers", {}))
            t1 = time.perf_counter()
            run = run_study(specs, client, on_result, key_prefix=f"phantom-{table.hash[:10]}")
        else:
            t_open = time.perf_counter()
            try:
                with open_client(args.scheduler, args.workers) as (cl, workers):
                    t1 = time.perf_counter()
                    timing["cluster_start_s"] = t1 - t_open
                    run = run_study(specs, cl, on_result, key_prefix=f"phantom-{table.hash[:10]}")
                    t2 = time.perf_counter()
            except ConnectionError as err:  # no scheduler at that address, or it went away
                raise StudyOptionError(str(err)) from None
            timing["cluster_close_s"] = time.perf_counter() - t2
        timing["tasks_s"] = (t2 if client is None else time.perf_counter()) - t1
    finally:
        bar.close()
    t3 = time.perf_counter()
    study = _finish(args, cfg, table, run, workers, counted["new"], t3 - t0, figures, timing)
    study["timing"]["summary_and_figures_s"] = time.perf_counter() - t3
    study["elapsed_s"] = time.perf_counter() - t0
    _write(Path(args.out) / "study.json", json.dumps(_clean(study), indent=2, allow_nan=False) + "\n")
    return study


def _finish(args, cfg, table, run, workers, new: int, elapsed: float, figures: bool,
            timing: dict[str, float]) -> dict[str, Any]:
    from ..study import summarise
    from ..study.report import render_study_html

    out = Path(args.out)
    n = args.phantoms
    rows = [table.rows[i] for i in range(n) if i in table.rows]
    names = [name for name, _ in cfg.subset_names()]
    summary = summarise(rows, names, sizes=cfg.nodule.sizes)
    e = cfg.experiment
    cpu = [r["cpu_s"] for r in rows if math.isfinite(r["cpu_s"])]
    wall = [r["time_s"] for r in rows if math.isfinite(r["time_s"])]
    study = {
        "phantoms": len(rows), "requested": n, "seed": args.seed,
        "sensitivity": summary["sensitivity"], "specificity": summary["specificity"],
        "auc": summary["auc"], "localisation_error_mm": summary["localisation_error_mm"],
        "elapsed_s": elapsed, "workers": workers, "ran_now": new,
        "skipped_finished": n - run.submitted, "failed": {str(k): v for k, v in run.failed.items()},
        "size": {"scenarios": list(e.scenarios), "repeats": e.repeats, "passes": e.passes,
                 "duration_s": e.duration, "runs_per_phantom": rows[0]["runs"] if rows else None},
        "phantom_cpu_s": {"mean": sum(cpu) / len(cpu) if cpu else None, "total": sum(cpu)},
        "phantom_wall_s": {"mean": sum(wall) / len(wall) if wall else None},
        "settings_hash": table.hash,
        "timing": dict(timing),
        **{k: v for k, v in summary.items() if k not in ("sensitivity", "specificity", "auc",
                                                          "localisation_error_mm", "phantoms")},
    }
    figs: dict[str, str] = {}
    warns = Notices()
    if rows and figures:
        try:
            from ..plot.study import study_figures

            paths, warns = study_figures(rows, summary, out / "plot", area=(cfg.area.x, cfg.area.y))
            figs = {k: str(p.relative_to(out)) for k, p in paths.items()}
        except ImportError as err:
            warns = Notices.one(NoticeKind.FIGURE, f"figures not drawn: {err}")
    study["figures"] = figs
    study["warnings"] = list(warns.texts())
    if e.null_only and rows:
        _write(out / "null-calibration.toml", null_calibration_toml(rows, names[0], args.seed, e))
        study["null_calibration"] = str(out / "null-calibration.toml")
    _write(out / "study.json", json.dumps(_clean(study), indent=2, allow_nan=False) + "\n")
    meta = {"seed": args.seed, "phantoms": f"{len(rows)} of {n}", **study["size"],
            "workers": workers, "elapsed (this invocation)": f"{elapsed:.1f} s",
            "mean core time per phantom": (f"{study['phantom_cpu_s']['mean']:.1f} s"
                                           if cpu else "—"),
            "settings hash": table.hash[:16]}
    if rows:
        _write(out / "index.html", render_study_html(summary, figs, meta))
    return study


def null_calibration_toml(rows: list[dict[str, Any]], subset: str, seed: int, e) -> str:
    """The null-phantom calibration (the setting ``detection.calibration``) of a ``--null-only`` study:
    each phantom's best matched-filter T after its second look, with its provenance."""
    t = [float(r[f"{subset}:t_final"]) for r in rows if r["status"] == "ok"]
    t = [v if math.isfinite(v) else -1e300 for v in t]
    src = (f"palpate study --null-only --seed {seed}, {len(t)} phantoms, scenarios {subset}, "
           f"{e.repeats} repeats, {e.passes} passes, {e.duration:g} s runs, second look {e.second_look}")
    vals = ", ".join(f"{v:.6g}" for v in t)
    return (f"# null-phantom calibration of the matched detection (docs/imaging.md)\n"
            f"source = {json.dumps(src)}\nseed = {seed}\nphantoms = {len(t)}\n"
            "statistic = \"the best valid candidate T (the C map's matched filter or the excess "
            "push U / coef.push_scale), max over survey and second look\"\n"
            f"t_null = [{vals}]\n")


def _clean(x):
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _write(path: Path, text: str) -> None:
    write_atomic(path, text)


def _print(study: dict[str, Any], out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    def pct(v):
        return "—" if v is None else f"{100 * v:.0f} %"

    def mm(v):
        return "—" if v is None else f"{v:.2f} mm"

    t = Table(title=f"palpate study: {study['phantoms']} phantoms, seed {study['seed']}")
    for c in ("scenarios", "sens.", "spec.", "sens. ≤3 mm", "AUC", "loc. med.", "loc. p90"):
        t.add_column(c, justify="right")
    for name, s in study["subsets"].items():
        loc = s["localisation_error_mm"]
        t.add_row(name, pct(s["sensitivity"]), pct(s["specificity"]), pct(s["shallow"]["sensitivity"]),
                  "—" if s["auc"] is None else f"{s['auc']:.3f}", mm(loc["median"]), mm(loc["p90"]))
    con = Console()
    con.print(t)
    con.print(f"page: {out / 'index.html'}   summary: {out / 'study.json'}   elapsed: "
              f"{study['elapsed_s']:.1f} s on {study['workers']} worker(s)")


def run(args: argparse.Namespace) -> int:
    """``palpate study``: 0 when every phantom has a row, 1 otherwise (rerun to retry)."""
    study = run_in_dir(args)
    _print(study, Path(args.out))
    if study["failed"]:
        print_error(f"{len(study['failed'])} phantom(s) failed on the cluster "
                    f"({', '.join(sorted(study['failed'], key=int))}); rerun the same command to retry")
        return 1
    return 0

