"""``palpate validate``: estimates of a recording against every independent measurement it carries."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .cli.argtypes import finite_float, int_at_least

NAME = "validate"
HELP = "compare estimates with a recording's tracker and tip sensor (mm, N, deg)"
DESCRIPTION = (
    "Run the model on a recording (docs/file-formats.md, 'Recordings') and compare it with every "
    "independent measurement the recording carries: the tracked tip position [mm] and orientation "
    "[deg], and the tip F/T sensor's force [N] (its cap's weight removed). Forward estimator (base "
    "F/T + pressures) when the recording has base readings, else shooting. The tracker is scored "
    "against the config's rig registration [tracker], or a remount's with --registration NAME; a "
    "config whose tracker was never calibrated is refused. Prints the whole-run and pushed figures "
    "against the targets (--target-position-mm, --target-force-n); -o DIR writes index.html, "
    "metrics.json and plots (docs/validation.md).")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN", help="recording CSV (docs/file-formats.md, 'Recordings')")
    parser.add_argument("--robot", required=True, help="robot config (TOML path or built-in name)")
    parser.add_argument("-o", "--out", metavar="DIR", help="write figures and index.html here")
    parser.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    parser.add_argument("--at", nargs="+", type=finite_float, metavar="T",
                        help="restrict the metrics to the samples nearest these instants [s]; each must lie "
                             "within the recording's time range")
    parser.add_argument("--registration", metavar="NAME",
                        help="score the tracker against the remount [tracker.recordings.NAME] of the config "
                             "(default: the rig's [tracker]); never chosen from the file name")
    parser.add_argument("--mode", choices=("forward", "shooting"),
                        help="forward estimator (default when base readings exist) or shooting")
    parser.add_argument("--every", type=int_at_least(1), default=1, metavar="K",
                        help="use every K-th sample only (quick checks); default 1")
    parser.add_argument("--target-position-mm", type=finite_float, default=3.0, metavar="MM",
                        help="target of the mean tip position error, whole run and pushed (default 3.0)")
    parser.add_argument("--target-force-n", type=finite_float, default=0.06, metavar="N",
                        help="target of the mean tip force error while pushed (default 0.06)")
    parser.add_argument("--force", action="store_true", help="overwrite files in DIR")


def run(args: argparse.Namespace) -> int:
    return _run(args)


def _run(args: argparse.Namespace) -> int:
    from ..calibration.validation import error_metrics, nearest_samples, validate_recording
    from ..config import load_robot
    from ..estimation import estimate_samples
    from ..io.recording import file_sha256, read_recording
    from ..plot.validation_report import Targets, summary_text

    if args.out:
        _check_out(Path(args.out), args.force)
    rec = read_recording(args.run)
    robot = load_robot(args.robot)
    _check_registration(robot, rec, args)
    if args.at:
        _check_instants(rec, args.at)
    if args.every > 1:
        rec = rec.subset(np.arange(0, len(rec), args.every))
    index = nearest_samples(rec.t, args.at) if args.at else None
    quiet = args.json
    if not quiet:
        print(f"validating {rec.path} ({len(rec)} samples; {', '.join(rec.columns())}) with {args.robot}"
              + (f", tracker remount {args.registration}" if args.registration else ""), file=sys.stderr)
    from rich.console import Console

    with Console(stderr=True).status("running the model on every sample …", spinner="dots"):
        res = validate_recording(robot, rec, args.mode, estimate=estimate_samples,
                                 shape_points=12 if args.out else 0, index=index, registration=args.registration)
    metrics = error_metrics(res, None if index is None else index)
    metrics["recording"] = str(rec.path)
    if args.registration:
        metrics["registration"] = args.registration
    if args.at:
        metrics["at"] = [float(x) for x in args.at]
    # a figure counts only on data the config was not fitted on: say when it was
    fit = robot.fitted_on
    metrics["fitted_on"] = list(fit.files) if fit is not None else None
    metrics["in_sample"] = fit.holds(rec.path.name, file_sha256(rec.path)) if fit is not None else None
    targets = Targets(args.target_position_mm, args.target_force_n)
    if args.json:
        print(json.dumps(metrics))
    else:
        print(summary_text(metrics, targets))
    if args.out:
        _write_report(Path(args.out), res, metrics, force=args.force, targets=targets, robot=args.robot)
        if not quiet:
            print(f"wrote {Path(args.out) / 'index.html'}", file=sys.stderr)
    return 0


def _check_registration(robot, rec, args) -> None:
    """Refuse, before any model runs, a tracker that the config never registered."""
    from ..config import UncalibratedTrackerError
    from .cli.errors import UserError

    if rec.tracker_tip is None:
        if args.registration:
            raise UserError(f"{rec.path}: --registration {args.registration} given, but the recording has no "
                            "tracker columns (em_tip_x, em_tip_y, em_tip_z)")
        return
    try:
        if robot.tracker is None:
            raise UncalibratedTrackerError("the config has no [tracker] table")
        robot.tracker.registration(args.registration)
    except UncalibratedTrackerError as err:
        raise UserError(f"{rec.path} has tracker columns, but robot {args.robot}: {err}. Its tracker was never "
                        "calibrated, and positions scored against an unregistered tracker mean nothing: run "
                        "palpate calibrate with this rig's recordings, or give --registration NAME of a "
                        "remount") from None
    except KeyError as err:
        raise UserError(f"--registration {args.registration}: robot {args.robot}: {err.args[0]}") from None


def _check_instants(rec, instants) -> None:
    """Every --at instant within the recording's time range (half a sample spacing of slack)."""
    from .cli.errors import UserError

    t0, t1 = float(rec.t[0]), float(rec.t[-1])
    half = 0.5 * float(np.median(np.diff(rec.t))) if len(rec) > 1 else 0.0
    bad = [x for x in instants if x < t0 - half or x > t1 + half]
    if bad:
        raise UserError(f"--at {' '.join(f'{x:g}' for x in bad)}: outside the recording's time range "
                        f"{t0:g} … {t1:g} s ({rec.path})")


_OUTPUTS = ("time_series.png", "error_histogram.png", "backbone_3d.png", "metrics.json", "index.html")


def _check_out(out: Path, force: bool) -> None:
    """Fail before any computation if DIR holds an output and --force is not given."""
    if out.exists() and not out.is_dir():
        from .cli.errors import UserError
        raise UserError(f"{out}: exists and is not a directory")
    if not force:
        exist = [n for n in _OUTPUTS if (out / n).exists()]
        if exist:
            from ..io.errors import OutputExistsError
            raise OutputExistsError(out / exist[0])


def _write_report(out: Path, res, metrics: dict, force: bool, targets, robot: str) -> None:
    from ..io.atomic import atomic_output
    from ..plot.validation import fig_backbone_3d, fig_error_histogram, fig_time_series
    from ..plot.validation_report import render_validation_html

    out.mkdir(parents=True, exist_ok=True)
    figs = {"time_series.png": fig_time_series(res), "error_histogram.png": fig_error_histogram(res),
            "backbone_3d.png": fig_backbone_3d(res)}
    _check_out(out, force)
    for name, fig in figs.items():
        fig.savefig(out / name, dpi=110)
    with atomic_output(out / "metrics.json", force=True, newline=None) as f:
        f.write(json.dumps(metrics, indent=2) + "\n")
    captions = [("time_series.png", "estimate vs measurement over time",
                 "tracked tip point and tip-sensor force (cap weight removed); pushed samples shaded"),
                ("error_histogram.png", "error histograms", "whole run and pushed samples"),
                ("backbone_3d.png", "3-D view",
                 "estimated backbone at eight instants and the tracked tip path, base frame, mm")]
    ack = ("Recordings from TMTDyn. This product includes software developed by the S.M.Hadi Sadati."
           if "tmtdyn" in (str(metrics.get("recording", "")) + robot).lower() else "")
    page = render_validation_html(metrics, captions, targets=targets, robot=robot, acknowledgement=ack)
    with atomic_output(out / "index.html", force=True, newline=None) as f:
        f.write(page)
