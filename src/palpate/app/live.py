"""``palpate live``: estimate a live sensor stream (or a replayed run) as it comes.

Reads base readings from an ATI Net F/T (RDT over UDP) and pressures from UDP text
lines, estimates every sample with the streaming estimator, writes each row as it is
estimated (flushed every half second), shows rate, latency and drops on the terminal,
and optionally streams a 3-D view to rerun (``--view``, ``--save view.rrd``).
Ctrl-C stops it cleanly; the file is complete up to the last row.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

import numpy as np

from .cli.argtypes import ROBOT_HELP, finite_float, int_at_least, non_negative_float, positive_float, pressure_unit
from .cli.errors import EXIT_INTERRUPTED, EXIT_OK, UserError, print_warning

NAME = "live"
HELP = "estimate a live Net F/T + pressure stream (or a replayed run) as it comes"


def endpoint(default_port: int | None):
    """argparse type for ``HOST[:PORT]``."""
    from ..live.sources import parse_endpoint

    def conv(text: str):
        try:
            return parse_endpoint(text, default_port)
        except ValueError as err:
            raise argparse.ArgumentTypeError(str(err)) from None
    return conv


def rpy_matrix(rpy_deg) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), angles in degrees."""
    r, p, y = np.radians(rpy_deg)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def add_sensor_options(parser: argparse.ArgumentParser) -> None:
    """Counts and sensor-mount options, shared with ``palpate sim-sensor``."""
    parser.add_argument("--counts-per-force", type=positive_float, default=1e6, metavar="C",
                        help="RDT counts per newton (default %(default)g)")
    parser.add_argument("--counts-per-torque", type=positive_float, default=1e6, metavar="C",
                        help="RDT counts per newton-metre (default %(default)g; a sensor set up "
                             "in N·mm with 1e6 counts/N·mm has 1e9)")
    parser.add_argument("--sensor-rpy", type=finite_float, nargs=3, default=[0.0, 0.0, 0.0],
                        metavar=("ROLL", "PITCH", "YAW"),
                        help="rotation of the sensor frame in the base frame, degrees, "
                             "R = Rz(yaw) Ry(pitch) Rx(roll) (default 0 0 0)")
    parser.add_argument("--sensor-offset", type=finite_float, nargs=3, default=[0.0, 0.0, 0.0],
                        metavar=("X", "Y", "Z"),
                        help="sensor origin in the base frame [m] (default 0 0 0)")


def calibration(args):
    from ..live.rdt import SensorCalibration

    return SensorCalibration(args.counts_per_force, args.counts_per_torque,
                             rotation=tuple(map(tuple, rpy_matrix(args.sensor_rpy))),
                             offset=tuple(args.sensor_offset))


def read_played_run(path, pressure_unit: str):
    """A run file to stream (``live --replay``, ``sim-sensor``): bad rows are kept, marked
    ``bad_input``, but a time that is not a number or goes backwards is refused, naming
    the row (a stream is paced by its times, and a live loop never sees time run back).

    Raises
    ------
    RunFileError
        Missing file, missing column, or a bad ``t`` cell.
    """
    from ..io.columns import TIME_COLUMN
    from ..io.errors import RunFileError
    from ..io.runs import read_run

    run_data = read_run(path, skip_bad_rows=True, pressure_unit=pressure_unit)
    bad_t = [pr for pr in run_data.problems if pr.column == TIME_COLUMN]
    if bad_t:
        more = f" ({len(bad_t) - 1} more such row{'s' if len(bad_t) > 2 else ''})" if len(bad_t) > 1 else ""
        raise RunFileError(f"{bad_t[0].describe(path)}{more}; a streamed run needs strictly increasing times",
                           path, bad_t)
    return run_data


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Estimate contact point and tip load live, sample by sample, from an ATI Net F/T "
        "(RDT over UDP) and pressure lines 't,p1,p2,p3' on a UDP port, or from a replayed "
        "run file. Writes the estimate columns plus rdt_sequence, latency_us, flags, "
        "pressure_age_us and the inputs as estimated (docs/live.md), flushed every half "
        "second. Ctrl-C stops cleanly.")
    src = parser.add_argument_group("sources (one of --netft or --replay)")
    src.add_argument("--netft", type=endpoint(49152), metavar="HOST[:PORT]",
                     help="Net F/T sensor address (RDT port, default 49152)")
    src.add_argument("--pressure-udp", type=endpoint(None), metavar="HOST:PORT",
                     help="bind here for pressure lines (bound before the sensor is started)")
    src.add_argument("--pressure-from", metavar="HOST[:PORT]", default=None,
                     help="take pressure lines only from this sender; lines from any other are "
                          "counted, flagged foreign_pressure and never used (default: the "
                          "sensor's host)")
    src.add_argument("--replay", metavar="RUN", help="replay a run file through the live pipeline")
    src.add_argument("--speed", type=non_negative_float, default=1.0, metavar="X",
                     help="replay speed: 1 = the run's own pace, 0 = as fast as possible "
                          "(default %(default)g)")
    parser.add_argument("--robot", default="stiff-flop", metavar="ROBOT", help=ROBOT_HELP)
    parser.add_argument("-o", "--output", required=True, metavar="OUT.csv",
                        help="live estimate file (never replaced without --force)")
    parser.add_argument("--duration", type=positive_float, default=None, metavar="S",
                        help="stop after S seconds (default: until Ctrl-C or the sender stops)")
    parser.add_argument("--count", type=int_at_least(1), default=None, metavar="N", help="stop after N rows")
    parser.add_argument("--idle-timeout", type=positive_float, default=2.0, metavar="S",
                        help="stop when no packet came for S seconds (default %(default)g)")
    parser.add_argument("--start-timeout", type=positive_float, default=10.0, metavar="S",
                        help="give up when the first packet has not come after S seconds "
                             "(default %(default)g)")
    parser.add_argument("--pressure-unit", type=pressure_unit, default="Pa", metavar="UNIT",
                        help="unit of the pressure lines (or of the replayed run's columns); "
                             "gauge (default %(default)s)")
    parser.add_argument("--stale-ms", type=positive_float, default=50.0, metavar="MS",
                        help="flag a pressure sample older than this (default %(default)g ms)")
    add_sensor_options(parser)
    parser.add_argument("--rtol", type=positive_float, default=None, help="integrator relative tolerance")
    parser.add_argument("--atol", type=positive_float, default=None, help="integrator absolute tolerance")
    view = parser.add_argument_group("view (needs the extra palpate[live]: rerun-sdk)")
    view.add_argument("--view", action="store_true",
                      help="stream backbone, contact point, tip-force arrow and time series to a "
                           "rerun viewer (opened where there is a display)")
    view.add_argument("--save", metavar="VIEW.rrd", default=None,
                      help="record the view to a .rrd file (works without a display)")
    view.add_argument("--shape-points", type=int_at_least(1), default=21, metavar="M",
                      help="backbone points in the view (default %(default)s)")
    parser.add_argument("--realtime", action="store_true",
                        help="run the estimator thread with real-time priority (SCHED_FIFO 10, Linux; "
                             "needs CAP_SYS_NICE) so other load on the machine does not delay it")
    parser.add_argument("--status", choices=("auto", "always", "never"), default="auto",
                        help="live status line on stderr: auto = on a terminal (default %(default)s)")
    parser.add_argument("--force", action="store_true", help="replace an existing output file")
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")


class _Status:
    """The live status line, drawn by the estimator loop between packets (``on_status``).

    Plain text on stderr, redrawn in place on a terminal: a renderer in a thread of its
    own (rich's Live) held the GIL for milliseconds per redraw on a slow machine, and
    the packets that came meanwhile waited (p99 2.7 ms instead of 0.85 ms at 1 kHz).
    """

    def __init__(self, stats, source_stats, view, stream, terminal: bool):
        import collections

        self.st, self.ss, self.view = stats, source_stats, view
        self.stream, self.terminal = stream, terminal
        self._hist = collections.deque(maxlen=8)  # (time, rows) of the last ~2 s of redraws
        self._last_line = 0.0
        self.drawn = self.broken = False

    def text(self) -> str:
        import time

        now = time.monotonic()
        rows = self.st.rows
        self._hist.append((now, rows))
        t0, n0 = self._hist[0]
        rate = (rows - n0) / (now - t0) if now > t0 else 0.0
        m, q = self.st.recent_latency()
        med, p99 = (f"{m:,.0f}", f"{q:,.0f}") if rows else ("-", "-")
        ss = self.ss
        text = (f"rows {rows:,}  rate {rate:,.0f}/s  latency median {med} µs p99 {p99} µs  "
                f"lost {ss.lost}  dup {ss.duplicates}  late {ss.reordered}  "
                f"malformed {ss.malformed_packets}/{ss.malformed_lines}  foreign {ss.foreign_lines}  "
                f"stale {ss.stale_pressure}  failed {self.st.failed}")
        if self.view is not None:
            text += f"  view {self.view.shown} shown / {self.view.dropped} dropped"
        return text

    def __call__(self) -> None:
        if self.broken:
            return
        try:
            if self.terminal:
                self.stream.write("\r" + self.text() + "\x1b[K")
            else:  # a log file: one line a second, not four
                import time

                now = time.monotonic()
                if now - self._last_line < 1.0:
                    return
                self._last_line = now
                self.stream.write(self.text() + "\n")
            self.stream.flush()
            self.drawn = True
        except (OSError, ValueError):  # a closed terminal must not stop the estimates
            self.broken = True

    def close(self) -> None:
        if self.drawn and self.terminal and not self.broken:
            try:
                self.stream.write("\n")
                self.stream.flush()
            except (OSError, ValueError):
                pass


def set_realtime(on: bool = True) -> str:
    """SCHED_FIFO (priority 10) for the calling thread, or back to normal; returns a note
    if that is not possible here. Threads started before keep their own scheduling."""
    import os

    if not hasattr(os, "sched_setscheduler"):
        return "--realtime is not available on this platform"
    try:
        if on:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        else:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except OSError as err:
        return f"--realtime: cannot set real-time priority ({err.strerror}); running at normal priority"
    return ""


def run(args: argparse.Namespace) -> int:
    from ..io.table import check_input_file

    if args.replay is not None:
        check_input_file(args.replay, "run file")  # a typo is reported before the kernel loads
    from ..config import load_robot
    from ..estimation.streaming import sample_estimator
    from ..io.errors import OutputExistsError
    from ..live.pipeline import CsvSink, LivePipeline
    from ..live.sources import NetFTSource, PressureListener, ReplaySource
    from ..live.view import LiveView, ViewUnavailable

    if (args.netft is None) == (args.replay is None):
        raise UserError("give exactly one source: --netft HOST[:PORT] (with --pressure-udp) or --replay RUN")
    if args.netft is not None and args.pressure_udp is None:
        raise UserError("--netft needs --pressure-udp HOST:PORT for the chamber pressures")
    unit = args.pressure_unit
    robot = load_robot(args.robot)
    from pathlib import Path

    out = Path(args.output)
    if out.suffix.lower() in (".parquet", ".pq"):
        raise UserError(f"{out}: the live file is written row by row as CSV; give a .csv name (a Parquet "
                        "copy can be made afterwards, e.g. palpate estimate OUT.csv -o OUT.parquet)")
    if out.exists() and not args.force:
        raise OutputExistsError(out)
    tol = {k: v for k, v in (("rtol", args.rtol), ("atol", args.atol)) if v is not None}
    # load the compiled kernel now, not on the first packet
    sample_estimator(robot, **tol).update(0.0, np.zeros(3), np.array([0, 0, 0.4, 0, 0, 0]))
    view = None
    if args.view or args.save:
        try:
            view = LiveView(robot, spawn=args.view, save=args.save, shape_points=max(args.shape_points, 2), **tol)
        except ViewUnavailable as err:
            raise UserError(str(err)) from None
        if not view.wait_ready():
            print_warning("the viewer process has not started within 30 s; going on without waiting")
    if args.replay is not None:
        run_data = read_played_run(args.replay, unit)
        source = ReplaySource.from_run(run_data, speed=args.speed)
        where = f"replay of {args.replay} at speed {args.speed:g}"
    else:
        host, port = args.pressure_udp
        try:
            pl = PressureListener(host, port, unit=unit,
                                  allowed_from=args.pressure_from or args.netft[0])
        except OSError as err:
            raise UserError(str(err)) from None
        source = NetFTSource(*args.netft, pressure=pl, calibration=calibration(args),
                             stale_limit=args.stale_ms / 1e3)
        where = f"Net F/T {args.netft[0]}:{args.netft[1]}, pressures on {host}:{pl.address[1]}"
    try:
        sink = CsvSink(out, force=args.force)
    except BaseException:
        source.close()
        raise
    # the estimation stage one sample at a time: the robot's set-up tables, then the kernel
    pipe = LivePipeline(source, sample_estimator(robot, **tol), sink, duration=args.duration,
                        max_samples=args.count, idle_timeout=args.idle_timeout,
                        start_timeout=args.start_timeout,
                        on_frame=view.offer if view is not None else None)
    status = None
    if not args.quiet and (args.status == "always" or (args.status == "auto" and sys.stderr.isatty())):
        status = pipe.on_status = _Status(pipe.stats, source.stats, view, sys.stderr, sys.stderr.isatty())
    stop = threading.Event()
    caught: list[str] = []

    def on_signal(signum, _frame):  # only set a flag: the loop ends after the row it is on
        caught.append(signal.Signals(signum).name)
        stop.set()

    old = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, on_signal)
    if hasattr(signal, "SIGTERM"):
        old_term = signal.getsignal(signal.SIGTERM)
        signal.signal(signal.SIGTERM, on_signal)
    try:
        if not args.quiet:
            print(f"palpate live: {where} -> {out}" + (f" (view: {view.note})" if view and view.note else ""),
                  file=sys.stderr)
        if args.realtime:
            note = set_realtime()
            if note and not args.quiet:
                print_warning(note)
        st = pipe.run(stop)
    finally:
        if args.realtime:
            set_realtime(False)
        if status is not None:
            status.close()
        if view is not None:
            view.close()
        signal.signal(signal.SIGINT, old)
        if hasattr(signal, "SIGTERM"):
            signal.signal(signal.SIGTERM, old_term)
    if caught and st.stop_reason == "stopped":
        st.stop_reason = f"interrupted ({caught[0]})"
    ss = source.stats
    lat = st.latency_summary()
    if not args.quiet:
        rate = st.rows / st.elapsed if st.elapsed > 0 else 0.0
        print(f"stopped: {st.stop_reason}; {st.rows:,} rows in {st.elapsed:.2f} s ({rate:,.0f}/s), "
              f"{st.estimated:,} estimated, {st.failed} failed", file=sys.stderr)
        if lat["n"]:
            print(f"latency arrival -> written: median {lat['median']:,.0f} µs, p99 {lat['p99']:,.0f} µs, "
                  f"max {lat['max']:,.0f} µs", file=sys.stderr)
        print(f"packets: {ss.received:,} received, {ss.lost} lost, {ss.duplicates} duplicated, "
              f"{ss.reordered} late, {ss.malformed_packets} malformed; pressure lines {ss.pressure_lines:,}"
              f" ({ss.malformed_lines} malformed, {ss.foreign_lines} from a foreign sender ignored), "
              f"{ss.stale_pressure} stale", file=sys.stderr)
        if ss.foreign_lines:
            print_warning(f"{ss.foreign_lines:,} pressure lines came from a sender other than "
                          f"{pl.allowed[0]} and were ignored; if that sender is your pump "
                          "controller, name it with --pressure-from HOST")
        if view is not None:
            print(f"view: {view.shown} frames shown, {view.dropped} dropped"
                  + (f", recorded to {args.save}" if args.save else "")
                  + (f"; {view.note}" if view.note else ""), file=sys.stderr)
        if sink.written:
            print(f"wrote {out}", file=sys.stderr)
    if st.rows == 0 and st.stop_reason.startswith("no packet"):
        raise UserError(f"{st.stop_reason} from {where} (is the sensor streaming?); "
                        f"no sample received, so {out} was not written")
    if st.stop_reason.startswith("interrupted"):
        return EXIT_INTERRUPTED
    return EXIT_OK
