"""``palpate control``: the hybrid force/position controller on a live Net F/T + pump (docs/control.md §8).

The controller of ``palpate sweep`` (:mod:`palpate.control`) on live input: RDT records
and measured-pressure lines in (pressure lines only from ``--pressure-from``), pressure
commands out as ``t,p1,p2,p3`` lines to the one pump address ``--pressure-out``, with
the watchdog that vents when the sensor is silent for 20 ms. Writes a run file row by
row (the live writer; today's continuum columns, the commands and set-points) and a
JSON summary.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from .cli.argtypes import ROBOT_HELP, int_at_least, positive_float, pressure_unit
from .cli.errors import EXIT_INTERRUPTED, EXIT_OK, UserError, print_warning
from .live import add_sensor_options, calibration, endpoint

NAME = "control"
HELP = "run the palpation controller live: Net F/T + pressure lines in, pump commands out"

#: the run file: today's inputs, the live ones, the pump commands, set-points and estimate
CONTROL_COLUMNS = ("t", "p1", "p2", "p3", "base_fx", "base_fy", "base_fz", "base_mx", "base_my", "base_mz",
                   "rdt_sequence", "flags", "cmd_p1", "cmd_p2", "cmd_p3", "set_x", "set_y", "set_fn",
                   "control_phase", "control_flags", "est_px", "est_py", "est_pz", "est_fn", "step_us")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Palpate with the hybrid controller on a live rig (or 'palpate sim-plant'): base "
        "readings from a Net F/T (RDT) and measured pressures as UDP lines 't,p1,p2,p3' in, "
        "pressure commands as lines to the pump out. Taring, approach, force-held lanes, "
        "lift-off; vents on over-force, over-pressure or 20 ms of sensor silence. Writes a "
        "run file row by row and a JSON summary. See docs/control.md.")
    parser.add_argument("--robot", default="stiff-flop", metavar="ROBOT", help=ROBOT_HELP)
    parser.add_argument("--netft", type=endpoint(49152), required=True, metavar="HOST[:PORT]",
                        help="Net F/T sensor address (RDT port, default 49152)")
    parser.add_argument("--pressure-udp", type=endpoint(None), required=True, metavar="HOST:PORT",
                        help="bind here for the measured-pressure lines")
    parser.add_argument("--pressure-from", default=None, metavar="HOST[:PORT]",
                        help="take pressure lines only from this sender (default: the sensor's host); "
                             "others are counted, flagged and never used")
    parser.add_argument("--pressure-out", type=endpoint(None), required=True, metavar="HOST:PORT",
                        help="the pump controller: the only address commands are sent to")
    parser.add_argument("--force", dest="forces", nargs="+", type=positive_float, default=[0.3], metavar="N",
                        help="normal-force set-points [N]; each lane is swept at each (default 0.3)")
    parser.add_argument("--lanes", type=int_at_least(1, "positive"), default=1, help="lanes (default 1)")
    parser.add_argument("--lane-spacing", type=positive_float, default=0.003, metavar="M",
                        help="[m] between lanes (default 0.003)")
    parser.add_argument("--half-length", type=positive_float, default=0.004, metavar="M",
                        help="[m] each lane runs from -M to +M along y, base frame (default 0.004)")
    parser.add_argument("--surface-z", type=positive_float, default=0.094, metavar="M",
                        help="[m] expected surface height, base-frame z (default 0.094: sim-plant's)")
    parser.add_argument("-o", "--output", required=True, metavar="RUN.csv", help="run file, written row by row")
    parser.add_argument("--summary", default=None, metavar="JSON",
                        help="summary file (default: the run file with .json)")
    parser.add_argument("--duration", type=positive_float, default=60.0, metavar="S",
                        help="stop (venting) after S seconds (default %(default)g)")
    parser.add_argument("--start-timeout", type=positive_float, default=10.0, metavar="S",
                        help="give up when no sample came within S seconds (default %(default)g)")
    parser.add_argument("--pressure-unit", type=pressure_unit, default="Pa", metavar="UNIT",
                        help="unit of the pressure lines in (commands are sent in Pa; default %(default)s)")
    add_sensor_options(parser)
    parser.add_argument("--pressure-tare", action="store_true",
                        help="zero the pressure transmitters at the vent while taring (their per-run offsets)")
    parser.add_argument("--realtime", action="store_true",
                        help="run the loop at real-time priority (SCHED_FIFO 10, Linux; needs CAP_SYS_NICE) "
                             "so other load on the machine does not delay it")
    parser.add_argument("--overwrite", action="store_true", help="replace existing output files")
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")


def _fmt(v) -> str:
    return "" if not math.isfinite(v) else repr(float(v))


def control_live(args: argparse.Namespace, stop: threading.Event | None = None) -> dict:
    """The job of ``palpate control`` (parsed ``args``); returns the summary's dict."""
    from ..config import PumpConfig, load_robot
    from ..control.controller import HybridController, Phase
    from ..control.settings import ControlSettings, SweepPlan
    from ..io.atomic import write_atomic
    from ..io.errors import OutputExistsError
    from ..live.control_link import CommandSender, run_control
    from ..live.pipeline import CsvSink
    from ..live.sources import NetFTSource, PressureListener
    from .sweep import _lanes

    out = Path(args.output)
    summ = Path(args.summary) if args.summary else out.with_suffix(".json")
    for f in (out, summ):
        if f.exists() and not args.overwrite:
            raise OutputExistsError(f)
    robot = load_robot(args.robot)
    pump = robot.pump if robot.pump is not None else PumpConfig()
    _, plan0 = _lanes(args.lanes, args.lane_spacing, args.half_length, tuple(args.forces))
    plan = SweepPlan(plan0.lanes, args.surface_z)
    settings = ControlSettings(pressure_tare=args.pressure_tare)
    try:  # a calibrated --robot's set-up tables map every raw sample (docs/control.md §2)
        ctl = HybridController(robot, plan, settings)
    except ValueError as err:
        raise UserError(f"{args.robot}: {err}") from None
    ctl.model.update(np.full(3, pump.vent_pressure), np.zeros(6), 0.0, np.array([0.0, 0.0, 1.0]),
                     np.zeros(3), np.zeros(3))  # load the compiled kernel now, not on the first packet
    host, port = args.pressure_udp
    try:
        pl = PressureListener(host, port, unit=args.pressure_unit,
                              allowed_from=args.pressure_from or args.netft[0])
    except OSError as err:
        raise UserError(str(err)) from None
    source = NetFTSource(*args.netft, pressure=pl, calibration=calibration(args))
    rows = {"phase": [], "set_fn": [], "fn": [], "step_ns": []}
    try:
        sender = CommandSender(args.pressure_out)
    except OSError as err:
        source.close()
        raise UserError(str(err)) from None
    sink = CsvSink(out, CONTROL_COLUMNS, force=args.overwrite)

    def on_row(s, o, ns):
        if o is None:
            tail = ["", "", ""] + [""] * 3 + [str(int(ctl.phase)), "0"] + [""] * 4
        else:
            fn = o.target[2] if o.target_kind == 3 else math.nan
            tail = ([repr(float(c)) for c in o.command] + [_fmt(o.target[0]), _fmt(o.target[1]), _fmt(fn)]
                    + [str(int(o.phase)), str(int(o.flags))] + [_fmt(c) for c in o.contact] + [_fmt(o.force)])
            rows["phase"].append(int(o.phase))
            rows["set_fn"].append(fn)
            rows["fn"].append(o.force)
        line = ",".join([repr(s.t), *map(repr, s.pressures.tolist()), *map(repr, s.base_wrench.tolist()),
                         str(s.sequence), str(s.flags), *tail, f"{ns / 1e3:.1f}" if ns else ""])
        sink.write(line + "\n")

    def done() -> bool:
        return ctl.phase in (Phase.DONE, Phase.VENTED)

    note = ""
    try:
        if args.realtime:
            from .live import set_realtime

            note = set_realtime()
        source.open()
        st = run_control(source, ctl, sender, done=done, on_row=on_row, period=1e-3,
                         max_time=args.duration, start_timeout=args.start_timeout, stop=stop)
        if not done():  # out of time or stopped: vent before leaving
            ctl.phase = Phase.VENTED
            ctl.command = np.full(3, pump.vent_pressure)
            for _ in range(3):
                sender.send(st.elapsed, ctl.command)
    finally:
        if args.realtime:
            from .live import set_realtime

            set_realtime(False)
        sender_stats = (sender.sent, sender.errors)
        sender.close()
        source.close()
        sink.close()
    if st.stop_reason == "no sample":
        raise UserError(f"no sample came from the Net F/T at {args.netft[0]}:{args.netft[1]} within "
                        f"{args.start_timeout:g} s (waited {st.elapsed:.2f} s; is it streaming, and are the "
                        "pressure lines coming?)"
                        + (f"; {out} holds the {sink.rows} rows that came without pressures" if sink.rows
                           else "; nothing was written"))
    ss = source.stats
    ph = np.asarray(rows["phase"], dtype=int)
    track = ph == int(Phase.TRACK)
    fn, set_fn = np.asarray(rows["fn"], float), np.asarray(rows["set_fn"], float)
    err = (fn[track] - set_fn[track]) / set_fn[track]
    ns = np.asarray(st.step_ns, dtype=float)
    fin = lambda v: None if v is None or not np.isfinite(v) else round(float(v), 4)  # noqa: E731
    doc = {
        "stop_reason": st.stop_reason,
        "finished": bool(ctl.phase == Phase.DONE),
        "vented": bool(ctl.phase == Phase.VENTED),
        "flags": int(ctl.flags_latched),
        "watchdog_silence_ms": fin(st.vent_silence * 1e3),
        "reached_contact": bool(np.any((ph == int(Phase.SETTLE)) | track)),
        "tracking_samples": int(track.sum()),
        # against the controller's own estimate (a live rig has no truth)
        "estimated_force_rms_error_pct": fin(100 * np.sqrt(np.mean(err**2))) if err.size else None,
        "estimated_force_mean_N": fin(np.mean(fn[track])) if track.any() else None,
        "force_command_N": [float(f) for f in args.forces],
        "control_step_us": {"median": fin(np.median(ns) / 1e3) if ns.size else None,
                            "p99": fin(np.percentile(ns, 99) / 1e3) if ns.size else None},
        "samples": st.samples, "updates": st.updates, "skipped": st.skipped,
        "sample_rate_hz": fin(st.samples / st.elapsed) if st.elapsed > 0 else None,
        "lost": ss.lost, "duplicates": ss.duplicates, "late": ss.reordered,
        "pressure_lines": ss.pressure_lines, "foreign_pressure_lines": ss.foreign_lines,
        "malformed_pressure_lines": ss.malformed_lines, "stale_pressure": ss.stale_pressure,
        "commands_sent": sender_stats[0], "command_send_errors": sender_stats[1],
        "pump": f"{args.pressure_out[0]}:{args.pressure_out[1]}",
        "pressure_from": pl.allowed[0] if pl.allowed else None,
        "elapsed_s": round(st.elapsed, 3),
        "realtime": bool(args.realtime and not note),
        "realtime_note": note or None,
        "run_file": out.name,
    }
    write_atomic(summ, json.dumps(doc, indent=2) + "\n")
    doc["_summary_path"] = str(summ)
    return doc


def run(args: argparse.Namespace) -> int:
    stop = threading.Event()
    caught: list[str] = []

    def on_signal(signum, _frame):
        caught.append(signal.Signals(signum).name)
        stop.set()

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        doc = control_live(args, stop)
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
    if not args.quiet:
        how = "finished" if doc["finished"] else ("VENTED" if doc["vented"] else doc["stop_reason"])
        print(f"control: {how} ({doc['stop_reason']}); {doc['samples']} samples at "
              f"{doc['sample_rate_hz']} Hz, {doc['commands_sent']} commands to {doc['pump']}; tracking "
              f"{doc['tracking_samples']} samples, estimated force {doc['estimated_force_mean_N']} N mean "
              f"({doc['estimated_force_rms_error_pct']} % RMS off the set-point); control step "
              f"{doc['control_step_us']['median']} µs median, {doc['control_step_us']['p99']} µs p99; "
              f"wrote {args.output} and {doc['_summary_path']}", file=sys.stderr)
        if doc["realtime_note"]:
            print_warning(doc["realtime_note"])
        if doc["watchdog_silence_ms"] is not None:
            print_warning(f"the watchdog vented after {doc['watchdog_silence_ms']} ms of sensor silence")
        if doc["foreign_pressure_lines"]:
            print_warning(f"{doc['foreign_pressure_lines']} pressure lines from a sender other than "
                          f"{doc['pressure_from']} were ignored (name the pump with --pressure-from HOST)")
    return EXIT_INTERRUPTED if caught else EXIT_OK
