"""``palpate sim-plant``: the twin's fixed phantom served as a live plant on loopback (docs/control.md §8)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from .cli.argtypes import ROBOT_HELP, int_at_least, positive_float
from .cli.errors import EXIT_OK, UserError
from .live import add_sensor_options, calibration, endpoint

NAME = "sim-plant"
HELP = "serve the twin (fixed phantom, pump model) as a live plant: pressure commands in, RDT out"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Serve the twin without the slider (the appendage on a fixed phantom, the pump "
        "model) as a live plant: take pressure commands as UDP lines 't,p1,p2,p3' [Pa] on "
        "--command-port (only from --command-from; others are counted and dropped), step "
        "the plant at --rate in real time, and stream the base readings as RDT records "
        "(like a Net F/T: after a start request on --netft-port) and the measured "
        "pressures as lines to --pressure-to. Optionally writes the twin's run file (truth "
        "included) at the end.")
    parser.add_argument("--robot", default="stiff-flop", metavar="ROBOT", help=ROBOT_HELP)
    parser.add_argument("--phantom", default="phantom", help="phantom config (default: the built-in)")
    parser.add_argument("--seed", type=int_at_least(0, "non-negative"), default=0, help="sensor draws")
    parser.add_argument("--no-noise", dest="noise", action="store_false", help="ideal sensors")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default %(default)s)")
    parser.add_argument("--netft-port", type=int_at_least(0), default=49152, metavar="P",
                        help="UDP port of the RDT requests (default %(default)s)")
    parser.add_argument("--command-port", type=int_at_least(0), default=49154, metavar="P",
                        help="UDP port of the pressure commands (default %(default)s)")
    parser.add_argument("--command-from", default="127.0.0.1", metavar="HOST[:PORT]",
                        help="the only sender whose commands are applied (default %(default)s)")
    parser.add_argument("--pressure-to", type=endpoint(None), required=True, metavar="HOST:PORT",
                        help="send the measured-pressure lines here (the controller's --pressure-udp)")
    parser.add_argument("--rate", type=positive_float, default=500.0, metavar="HZ",
                        help="plant steps (and records) per second (default %(default)g)")
    parser.add_argument("--step-rate", type=positive_float, default=200.0, metavar="HZ",
                        help="at most this many plant steps (equilibrium solves) per second; records "
                             "between two repeat the latest reading (default %(default)g)")
    parser.add_argument("--duration", type=positive_float, default=60.0, metavar="S",
                        help="stop streaming after S seconds (default %(default)g)")
    parser.add_argument("--wait", type=positive_float, default=60.0, metavar="S",
                        help="give up if no start request came within S seconds (default %(default)g)")
    parser.add_argument("--silent-after", type=positive_float, default=None, metavar="S",
                        help="stop sending after S seconds of streaming, still taking commands "
                             "(the lost-packet case of the controller's watchdog)")
    parser.add_argument("--realtime", action="store_true",
                        help="step and send at real-time priority (SCHED_FIFO 10, Linux; needs CAP_SYS_NICE), "
                             "so other load on the machine does not delay the records past the "
                             "controller's watchdog (the steps stay capped by --step-rate)")
    parser.add_argument("-o", "--output", default=None, metavar="RUN.csv",
                        help="write the twin's run file (today's columns, truth and commands) at the end")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    add_sensor_options(parser)
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")


def _warm_up(plant, pump, steps: int = 60) -> None:
    """Step a throwaway plant into contact and back, so that the compiled kernels are
    loaded before the first client (measured: the first contact solves of a fresh process
    took tens of ms, and the controller's 20 ms watchdog vented)."""
    import numpy as np

    top = 0.5 * pump.max_pressure
    for k in range(steps):
        plant.step(np.full(3, top * min(k, steps - k) / (steps / 2)), 0.01)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..config import PumpConfig, load_robot
    from ..io.errors import OutputExistsError
    from ..io.table import write_table
    from ..live.plant_server import PlantServer
    from ..sim import load_phantom
    from ..sim.plant import FixedPhantomPlant

    out = Path(args.output) if args.output else None
    if out is not None and out.exists() and not args.overwrite:
        raise OutputExistsError(out)
    robot = load_robot(args.robot)
    phantom = load_phantom(args.phantom)
    pump = robot.pump if robot.pump is not None else PumpConfig()
    _warm_up(FixedPhantomPlant(robot, phantom, noise=False), pump)
    plant = FixedPhantomPlant(robot, phantom, seed=args.seed, noise=args.noise)
    try:
        server = PlantServer(plant, [pump.vent_pressure] * 3, host=args.host, port=args.netft_port,
                             command_port=args.command_port, command_from=args.command_from,
                             pressure_to=args.pressure_to, calibration=calibration(args),
                             rate=args.rate, step_rate=args.step_rate, silent_after=args.silent_after,
                             realtime=args.realtime)
    except (OSError, ValueError) as err:
        raise UserError(str(err)) from None
    stop = threading.Event()
    old = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with server:
            if not args.quiet:
                print(f"palpate sim-plant: Net F/T on {server.address[0]}:{server.address[1]}, commands on "
                      f"{server.command_address[0]}:{server.command_address[1]} (from {args.command_from} "
                      f"only), pressures to {args.pressure_to[0]}:{args.pressure_to[1]}, {args.rate:g} Hz",
                      file=sys.stderr, flush=True)
            if args.realtime:  # the plant's steps too (capped by --step-rate): they feed the sensor
                from .live import set_realtime

                set_realtime()
            rep = server.serve(stop, wait=args.wait, max_time=args.duration)
    finally:
        if args.realtime:
            from .live import set_realtime

            set_realtime(False)
        for sig, h in old.items():
            signal.signal(sig, h)
    cs = rep.command_stats
    if out is not None and rep.steps:
        write_table(out, plant.columns(), force=True)
    if not args.quiet:
        print(f"sim-plant: {rep.stop_reason}; {rep.steps} steps, {rep.records} records, "
              f"{rep.pressure_lines} pressure lines, {rep.lost_equilibria} lost equilibria, "
              f"{rep.late_steps} late steps (largest step {rep.dt_max * 1e3:.1f} ms); commands: "
              f"{cs.pressure_lines} taken, {cs.foreign_lines} from a foreign sender dropped, "
              f"{cs.malformed_lines} malformed" + (f"; wrote {out}" if out is not None and rep.steps else ""),
              file=sys.stderr)
        if args.realtime and not rep.realtime:
            print("sim-plant: warning: --realtime: real-time priority not granted; sending at normal "
                  "priority", file=sys.stderr)
        if cs.foreign_lines:
            print(f"sim-plant: warning: {cs.first_problems[0] if cs.first_problems else ''}", file=sys.stderr)
    if not rep.started:
        raise UserError(f"no RDT start request came within {args.wait:g} s on "
                        f"{server.address[0]}:{server.address[1]}")
    return EXIT_OK
