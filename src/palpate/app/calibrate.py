"""``palpate calibrate``: fit a set-up from recordings and write a robot TOML that ``--robot`` accepts."""

from __future__ import annotations

import argparse
import json
import time

from .cli.argtypes import finite_float, int_at_least

NAME = "calibrate"
HELP = "fit a rig's set-up (mount, channels, offsets, E, tracker) from recordings; write a robot TOML"
DESCRIPTION = (
    "Fit a real rig's set-up from its recordings (docs/file-formats.md, 'Recordings'; "
    "docs/validation.md): the chamber channel map and layout, Young's modulus and the stiffening "
    "law, the base F/T sensor's tilt (and with --fit-also its moment scale or full 3x3 force gain "
    "base_gain), the tip F/T sensor's own model from free air (bias, the cap beyond it, its "
    "rotation), and the tracker's registration. The registration belongs to the rig ([tracker]): "
    "every recording shares it unless named with --remount (its tip tracker sensor was mounted "
    "differently; it gets [tracker.recordings.NAME]). Writes a robot TOML that --robot accepts, "
    "with each fitted value's standard error in a comment; never overwrites without --force.")
DEFAULT_ROBOT = "stiff-flop"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recordings", nargs="+", metavar="RECORDING",
                        help="recording CSVs (docs/file-formats.md, 'Recordings')")
    parser.add_argument("--robot", default=None,
                        help=f"starting robot config (path or built-in name); default {DEFAULT_ROBOT!r}, the "
                             "paper's 50 mm appendage, which is rarely your rig (a warning says so)")
    parser.add_argument("--remount", action="append", default=[], metavar="STEM[=NAME]",
                        help="the recording with this file stem had its tip tracker sensor mounted "
                             "differently: fit it its own [tracker.recordings.NAME] (NAME defaults to STEM)")
    parser.add_argument("-o", "--out", required=True, metavar="TOML", help="robot config to write")
    parser.add_argument("--fit-also", nargs="+", default=[], metavar="NAME",
                        help="more parameters to fit, e.g. moment_scale base_gain (the nine entries of the "
                             "3x3 force gain) tip_mass base_length force_scale pressure_offset1 base_bias_fz "
                             "(docs/file-formats.md lists them)")
    parser.add_argument("--no-pair-search", action="store_true",
                        help="keep the starting config's channel map and layout angle")
    parser.add_argument("--input-noise", action="store_true",
                        help="errors in variables: weigh each forward residual by the base F/T and pressure noise "
                             "measured on the recording, propagated through the model, and by the tip sensor's and "
                             "tracker's own noise; without it a gain on a noisy input comes out too small "
                             "(docs/simulator.md §7.6)")
    parser.add_argument("--gain-fit", choices=("joint", "deming"), default="joint",
                        help="joint (default): the base force gain as the joint fit leaves it; deming: then "
                             "measure the pressure lines' pull on the base force in free air and refit the 3x3 "
                             "gain by Deming regression on the pushes (noise in the base reading and the tip "
                             "sensor both; no pull towards zero; docs/control.md §7.3)")
    parser.add_argument("--cap-in-body", action="store_true",
                        help="add the cap the tip sensor shows in free air (its mass beyond the sensor) to the "
                             "model's tip body before the joint fit: its weight then bends the model as it bends "
                             "the appendage (docs/control.md §7.3)")
    parser.add_argument("--max-evaluations", type=int_at_least(1), default=60, metavar="N",
                        help="least-squares iterations per stage (default 60)")
    parser.add_argument("--noise-rest", type=finite_float, metavar="SECONDS",
                        help="write a [noise] table measured on the rest segment t < SECONDS of the first "
                             "recording with base F/T (pressures off, nothing touching)")
    parser.add_argument("--cross-validate", action="store_true",
                        help="then re-fit leaving one push out at a time (the recording with a tip F/T sensor), "
                             "report the held-out figures and write their tip-force covariance as the [noise] "
                             "model-error term (needs --noise-rest or a starting [noise]); slow: one fit per push")
    parser.add_argument("--note", action="append", default=[], metavar="TEXT",
                        help="a line for the written file's header (e.g. the data's acknowledgement)")
    parser.add_argument("--json", action="store_true", help="print the fit summary as JSON")
    parser.add_argument("--force", action="store_true", help="overwrite the output file")


def run(args: argparse.Namespace) -> int:
    return _run(args)


def _run(args: argparse.Namespace) -> int:
    import numpy as np
    from rich.console import Console

    from ..calibration.params import GAIN_NAMES, param
    from ..calibration.pipeline import calibrate_setup
    from ..calibration.setup import vector_from_rotation
    from ..calibration.toml_out import robot_toml
    from ..config import load_robot, robot_from_dict
    from ..io.atomic import atomic_output, check_writable
    from ..io.recording import file_sha256, read_recording
    from .cli.errors import UserError, print_warning

    out = check_writable(args.out, args.force)
    console = Console(stderr=True)
    recs = [read_recording(p) for p in args.recordings]
    if args.robot is None:
        print_warning(f"calibrate: no --robot given: starting from {DEFAULT_ROBOT!r}, the paper's 50 mm appendage; "
                      "give your rig's geometry (a TOML with its [module], [chambers], [tip]) with --robot")
        args.robot = DEFAULT_ROBOT
    robot = load_robot(args.robot)
    remounts = {}
    stems = [r.name for r in recs]
    for item in args.remount:
        stem, _, name = item.partition("=")
        if stem not in stems:
            raise UserError(f"--remount {item}: no recording with the file stem {stem!r} (given: {', '.join(stems)})")
        remounts[stem] = name or stem
    extra = []
    for x in args.fit_also:
        extra += GAIN_NAMES if x == "base_gain" else [x]
    for r in recs:
        console.print(f"[bold]{r.path}[/]: {len(r)} samples, {r.t[-1] - r.t[0]:.1f} s; "
                      f"columns: pressures, {', '.join(r.columns()) or 'nothing else'}")
    t0 = time.time()
    with console.status("calibrating …") as status:
        def progress(stage, k, cost):
            status.update(f"{stage}: model evaluation {k}, cost {cost:.4g}, {time.time() - t0:.0f} s")
        res = calibrate_setup(robot, recs, extra=extra, progress=progress, remounts=remounts,
                              search_pairs=not args.no_pair_search, max_evaluations=args.max_evaluations,
                              errors_in_variables=args.input_noise, cap_in_body=args.cap_in_body)
    fit = res.fit
    for note in res.notes:
        console.print(f"• {note}")
    fitted = {n: (float(v), float(s), param(n).unit) for n, v, s in zip(fit.names, fit.values, fit.stderr, strict=True)}
    tip = res.tip_sensor
    if tip is not None:
        fitted["mount.tip_mass_beyond"] = (tip.mass, tip.mass_se, "kg (free air)")
        for k, a in enumerate("xyz"):
            fitted[f"mount.tip_com_{a}"] = (float(tip.com[k]), float(tip.com_se[k]), "m (free air)")
            fitted[f"mount.tip_rotation_{a}"] = (float(np.degrees(vector_from_rotation(tip.rotation))[k]),
                                                  float(tip.rotation_se_deg[k]), "deg (free air)")
    names = ", ".join(str(r.path.name) for r in recs)
    rig = [str(r.path.name) for r in recs if r.name not in remounts and r.tracker_tip is not None]
    header = "".join(f"{n}\n" for n in args.note) + (
        f"Calibrated by palpate calibrate from {names}\n"
        + (f"tracker: [tracker] is the rig's registration (from {', '.join(rig)})"
           + "".join(f"; [tracker.recordings.{v}] the remount of {k}" for k, v in remounts.items()) + "\n"
           if any(r.tracker_tip is not None for r in recs) else "")
        + f"starting config: {args.robot}; fitted: {', '.join(fit.names)}\n"
        f"conditioning: largest / smallest singular value of the scaled Jacobian "
        f"{1 / max(float(fit.singular_values[-1]), 1e-300):.3g}\n"
        "residual RMS: " + "; ".join(f"{k} {v:.4g}" for k, v in fit.rms.items()) + "\n"
        + ("near-singular directions: " + "; ".join(fit.singular) if fit.singular
           else "no near-singular directions"))
    final = fit.robot
    if args.gain_fit == "deming":
        final, note = _deming(final, recs, remounts, fitted)
        header += "\n" + note
        console.print(f"• {note}")
    if args.noise_rest is not None:
        from ..calibration.coverage import rest_noise

        rec = next((r for r in recs if r.base is not None), None)
        if rec is None:
            raise UserError("--noise-rest: no recording has base F/T columns (base_fx … base_mz)")
        final = final.model_copy(update={"noise": rest_noise(final, rec, args.noise_rest)})
        header += (f"\n[noise]: white noise measured on {rec.path.name}, t < {args.noise_rest:g} s "
                   f"({int((rec.t < args.noise_rest).sum())} samples at rest)")
    cv_summary = None
    if args.cross_validate:
        final, cv_summary, cv_text = _cross_validate(final, robot, recs, remounts, extra, args, console)
        header += "\n" + cv_text
    # what it was fitted on (with the starting config's own), so that palpate validate
    # on one of these recordings says in-sample rather than "met"
    final = final.model_copy(update={"fitted_on": fitted_on(robot.fitted_on, recs, file_sha256)})
    text = robot_toml(final, header, fitted)
    robot_from_dict(__import__("tomllib").loads(text), str(out))  # what we write must load
    with atomic_output(out, force=args.force, newline=None) as f:
        f.write(text)
    summary = {"out": str(out), "seconds": round(time.time() - t0, 1), "pairs": list(res.pairs),
               "remounts": remounts,
               "condition": 1 / max(float(fit.singular_values[-1]), 1e-300),
               "parameters": {n: {"value": v, "stderr": s, "unit": u} for n, (v, s, u) in fitted.items()},
               "rms": fit.rms, "singular": fit.singular, "notes": res.notes, "success": fit.success,
               "cross_validation": cv_summary}
    if args.json:
        print(json.dumps(summary))
    else:
        for n, (v, s, u) in fitted.items():
            console.print(f"  {n:26s} {v:12.6g} ± {s:.2g} {u}")
        for k, v in fit.rms.items():
            console.print(f"  rms {k:32s} {v:.4g}")
        if fit.singular:
            console.print("[yellow]near-singular directions (the data does not determine them):[/]")
            for s in fit.singular:
                console.print(f"  {s}")
        console.print(f"wrote [bold]{out}[/] in {time.time() - t0:.0f} s")
    return 0


def _deming(robot, recs, remounts, fitted):
    """``--gain-fit deming``: the lines' pull and the gain refitted (calibration.gain_eiv) on the
    first recording with base F/T, tip F/T and tracker; ``fitted`` gets the new values."""
    import numpy as np

    from ..calibration.gain_eiv import refit_base_gain
    from ..calibration.params import GAIN_NAMES
    from .cli.errors import UserError

    rec = next((r for r in recs if r.base is not None and r.tip is not None and r.tracker_quat is not None), None)
    if rec is None:
        raise UserError("--gain-fit deming: no recording has base F/T, tip F/T and tracker orientation columns")
    g = refit_base_gain(robot, rec, remounts.get(rec.name))
    for n in GAIN_NAMES:
        i, j = "xyz".index(n[-2]), "xyz".index(n[-1])
        fitted[n] = (float(g.gain[i, j]), float(g.gain_se[i, j]), "- (Deming, bootstrap se)")
    for k, a in enumerate("xyz"):
        fitted[f"mount.line_force_{a}"] = (float(g.line_force[k]), float(g.line_force_se[k]), "N/Pa (free air)")
        fitted.pop(f"base_bias_f{a}", None)
    note = (f"--gain-fit deming on {rec.path.name}: lines' pull {np.round(g.line_force * 1e5, 4).tolist()} N per "
            f"100 kPa (sensor frame, {g.free_samples} free-air samples); gain by Deming regression on "
            f"{g.pushed_samples} pushed samples (noise base {np.round(g.sigma_base * 1e3, 1).tolist()} mN, tip "
            f"{g.sigma_tip * 1e3:.1f} mN); z row {np.round(g.gain[2], 3).tolist()} (joint fit "
            f"{np.round(g.gain_before[2], 3).tolist()}); force bias from its intercept")
    return g.robot, note


def fitted_on(before, recs, digest):
    """The ``[fitted_on]`` of a config fitted on ``recs`` (their paths' ``digest``) from one
    fitted on ``before`` (None: on nothing): the starting config's recordings, then these,
    each once. A starting record without digests keeps the names alone (matched by name:
    the cautious side)."""
    from ..config import FittedOn

    if before is not None and not before.sha256:
        names = list(dict.fromkeys([*before.files, *(r.path.name for r in recs)]))
        return FittedOn(files=tuple(names))
    files = list(before.files) if before is not None else []
    sums = list(before.sha256) if before is not None else []
    for r in recs:
        d = digest(r.path)
        if d not in sums:
            files.append(r.path.name)
            sums.append(d)
    return FittedOn(files=tuple(files), sha256=tuple(sums))


def _cross_validate(final, start, recs, remounts, extra, args, console):
    """Leave one push out (calibration/crossval.py); the config with the model-error term,
    a JSON-able summary and the header lines."""
    import numpy as np

    from ..calibration.crossval import leave_one_push_out, pooled, push_windows
    from ..estimation import estimate_samples
    from .cli.errors import UserError

    if final.noise is None:
        raise UserError("--cross-validate writes the [noise] model-error term: give --noise-rest SECONDS or a "
                        "starting config with a [noise] table")
    rec = next((r for r in recs if r.tip is not None and r.base is not None), None)
    if rec is None:
        raise UserError("--cross-validate: no recording has both base and tip F/T columns (no pushes to leave out)")
    windows = push_windows(final, rec, registration=remounts.get(rec.name))
    with console.status("cross-validating …") as status:
        def progress(k, n):
            status.update(f"cross-validating: fold {k + 1} of {n} (push {k + 1} left out)")
        cv = leave_one_push_out(start, recs, rec.name, remounts=remounts, extra=extra, windows=windows,
                                progress=progress, estimate=estimate_samples, search_pairs=not args.no_pair_search,
                                max_evaluations=args.max_evaluations)
    lines = []
    for k, f in enumerate(cv.folds):
        m = f.metrics
        lines.append(f"fold {k + 1} (push at {rec.t[f.window[0]]:.1f}-{rec.t[f.window[-1]]:.1f} s held out): "
                     f"tip force pushed {m['tip_force_error_N']['mean']:.4f} N ({m['tip_force_error_pct']['mean']:.1f} "
                     f"% of its {m['tip_force_peak_N']:.2f} N peak), tip position pushed "
                     f"{m['tip_position_error_mm_loaded']['mean']:.2f} mm; fit {f.seconds:.0f} s")
    force = pooled(cv.folds, "tip_force_error_N")
    pos = pooled(cv.folds, "tip_position_error_mm_loaded")
    lines.append(f"leave one push out, pooled over {len(cv.folds)} pushes: tip force pushed {force:.4f} N, "
                 f"tip position pushed {pos:.2f} mm")
    sd = np.sqrt(np.diag(cv.model_tip_force_cov))
    lines.append(f"[noise] model_tip_force_cov: covariance of the held-out tip-force residuals (base frame), "
                 f"sigma {np.round(sd, 4).tolist()} N")
    for line in lines:
        console.print(f"• {line}")
    noise = final.noise.model_copy(update={"model_tip_force_cov": tuple(map(tuple, cv.model_tip_force_cov.tolist()))})
    summary = {"pooled_force_pushed_N": force, "pooled_position_pushed_mm": pos,
               "model_tip_force_cov": cv.model_tip_force_cov.tolist(),
               "folds": [{"window_s": [float(rec.t[f.window[0]]), float(rec.t[f.window[-1]])],
                          "metrics": f.metrics, "seconds": f.seconds} for f in cv.folds]}
    return final.model_copy(update={"noise": noise}), summary, "\n".join(lines)
