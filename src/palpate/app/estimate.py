"""``palpate estimate``: a run file in, the estimator output (and shapes) out.

The job is :func:`palpate.estimation.estimate_file` (also :func:`palpate.estimate_file`);
this module parses the arguments, shows the progress and prints the summary.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from ..estimation.batch import DEFAULT_CHUNK, EstimateSummary, estimate_file
from ..io.plausibility import PlausibilityWarning
from ..io.table import check_input_file
from .cli.argtypes import ROBOT_HELP, UNITS, int_at_least, positive_float, pressure_unit, rtol
from .cli.errors import EXIT_OK, print_warning
from .cli.progress import ProgressBar

__all__ = ["NAME", "HELP", "configure", "run", "speed_line"]

NAME = "estimate"
HELP = "estimate contact point and tip load from a run file (base F/T + pressures)"
DESCRIPTION = (
    "Estimate, for every sample of a run file, the contact point c [m] and the tip "
    "load [F_t (N), M_t (N·m)] (base frame, moment about c) from the base reading "
    "and the chamber pressures, with the Cosserat-rod model (the paper's method). "
    "The run file needs the columns t [s], p1 p2 p3 [gauge, --pressure-unit], "
    "base_fx base_fy base_fz [N], base_mx base_my base_mz [N·m]. "
    "Output columns: t, px, py, pz [m], fx, fy, fz [N], mx, my, mz [N·m], status, "
    "status_name (see docs/file-formats.md).")

# --------------------------------------------------------------------------- command

def configure(p: argparse.ArgumentParser) -> None:
    from ..filtering.kalman import DEFAULT_LAG, SMOOTHING_METHODS
    from ..rod.tolerances import DEFAULT_ATOL, DEFAULT_RTOL

    p.add_argument("run", metavar="RUN.csv", help="run file (CSV with a header row)")
    p.add_argument("--robot", default="stiff-flop", metavar="ROBOT", help=ROBOT_HELP)
    p.add_argument("-o", "--output", required=True, metavar="OUT.csv",
                   help="estimator output CSV (never replaced without --force)")
    p.add_argument("--shape", metavar="SHAPE.npz", default=None,
                   help="also write the backbone shapes: s (M,) arc length [m], "
                        "shape (N,M,3) backbone points [m, base frame], t, status")
    p.add_argument("--shape-points", type=int_at_least(2), default=51, metavar="M",
                   help="points per backbone shape (with --shape; default %(default)s)")
    p.add_argument("--rtol", type=rtol, default=None,
                   help="relative tolerance of the adaptive integrator (dimensionless; "
                        f"default: the kernel's, {DEFAULT_RTOL:g})")
    p.add_argument("--atol", type=positive_float, default=None,
                   help="absolute tolerance of the adaptive integrator (state units: m, N, "
                        f"N·m; default: the kernel's, {DEFAULT_ATOL:g})")
    p.add_argument("--pressure-unit", type=pressure_unit, default="Pa", metavar="UNIT",
                   help=f"unit of the p1, p2, p3 columns: {UNITS} (default %(default)s)")
    p.add_argument("--skip-bad-rows", action="store_true",
                   help="mark rows with bad input (status bad_input, NaN results) and carry "
                        "on instead of stopping at the first one")
    p.add_argument("--keep-columns", action="store_true",
                   help="copy all run columns except t into the output, untouched")
    p.add_argument("--tip-frame", action="store_true",
                   help="add the tip frame R(l_m) as columns r11..r33 (row-major)")
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.add_argument("--chunk", type=int_at_least(1), default=None, metavar="N",
                   help=f"samples per call of the batch kernel (default {DEFAULT_CHUNK})")
    p.add_argument("--progress", choices=("auto", "always", "never"), default="auto",
                   help="progress bar on stderr: auto = on a terminal, for files longer "
                        "than one chunk (default %(default)s)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.add_argument("--uncertainty", action="store_true",
                   help="add px_std … mz_std (1σ from the robot's [noise] table, linearised), "
                        "nonlinearity and uncertainty_flag columns (docs/uncertainty.md)")
    p.add_argument("--covariance", metavar="FILE.parquet", default=None,
                   help="also write the per-sample 9x9 covariance of (c, F_t, M_t) as Parquet (pyarrow)")
    p.add_argument("--smooth", choices=SMOOTHING_METHODS, default="none",
                   help="smooth the estimates over time with their covariance: kalman (causal) or rts "
                        "(offline smoother); default %(default)s")
    p.add_argument("--smooth-lag", type=positive_float, default=None, metavar="SAMPLES",
                   help=f"longest ramp lag of the causal filter, which sets its process noise (default "
                        f"{DEFAULT_LAG:g}, that of a 25-sample moving average)")


def run(args: argparse.Namespace) -> int:
    check_input_file(args.run, "run file")  # a typo is reported before the kernel loads
    chunk = args.chunk or DEFAULT_CHUNK
    bar = ProgressBar("never" if args.quiet else args.progress, threshold=chunk, unit="samples")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PlausibilityWarning)  # in summary.warnings
            summary = estimate_file(
                args.run, args.output, args.robot, shape_path=args.shape,
                shape_points=args.shape_points, rtol=args.rtol, atol=args.atol,
                skip_bad_rows=args.skip_bad_rows, force=args.force,
                pressure_unit=args.pressure_unit, keep_columns=args.keep_columns,
                tip_frame=args.tip_frame, chunk_size=chunk,
                progress=bar.callback("estimating"),
                uncertainty=args.uncertainty, covariance_path=args.covariance, smoothing=args.smooth,
                smooth_lag=args.smooth_lag)
    finally:
        bar.close()
    if summary.problems:
        n_bad = summary.n_samples - summary.n_estimated
        print_warning(f"{n_bad} row(s) of {args.run} not estimated (bad_input); "
                      f"first: {summary.problems[0]}")
    for note in summary.warnings:
        print_warning(note)
    if not args.quiet:
        print(f"{args.run}: {summary.n_samples} samples")
        print(speed_line(summary))
        counts = ", ".join(f"{k} {v}" for k, v in summary.status_counts.items())
        print(f"status: {counts}")
        wrote = str(summary.output) + (f", {summary.shape_output}" if summary.shape_output else "")
        print(f"wrote {wrote}")
    sys.stdout.flush()
    return EXIT_OK


def speed_line(s: EstimateSummary) -> str:
    """The estimation rate, apart from start-up (loading the kernel) and file work; for a
    file streamed in blocks (reading, estimating and writing overlap), the rate end to end
    and the CPU seconds of each stage."""
    if s.stages:
        rate = s.n_estimated / s.elapsed if s.elapsed > 0 else 0.0
        cpu = ", ".join(f"{k} {v:.3g} s" for k, v in s.stages.items())
        return (f"{s.n_estimated} samples in {s.elapsed:.3g} s ({rate:,.0f} samples/s, file work overlapped "
                f"with the estimation); start-up {s.startup_time:.3g} s; CPU by stage: {cpu}")
    rate = s.n_estimated / s.estimate_time if s.estimate_time > 0 else 0.0
    other = max(s.elapsed - s.estimate_time - s.startup_time, 0.0)
    return (f"{s.n_estimated} samples estimated in {s.estimate_time:.3g} s ({rate:,.0f} samples/s); "
            f"start-up {s.startup_time:.3g} s, reading and writing {other:.3g} s")
