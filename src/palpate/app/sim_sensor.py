"""``palpate sim-sensor``: serve a run as a fake ATI Net F/T plus a pressure stream on loopback."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading

from .cli.argtypes import non_negative_float, pressure_unit, probability
from .cli.errors import UserError
from .live import add_sensor_options, calibration, endpoint, read_played_run

NAME = "sim-sensor"
HELP = "serve a run as a fake Net F/T (RDT over UDP) plus pressure lines, for tests and demos"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Serve a run file (a twin run from 'palpate simulate' or a recording) as a fake ATI "
        "Net F/T: wait for the RDT start request on --netft-port, then stream the base "
        "readings as RDT records at the run's pace, each preceded by a pressure line "
        "'t,p1,p2,p3' [Pa] sent to --pressure-to. Optional loss, duplication, reordering "
        "and jitter.")
    parser.add_argument("--run", required=True, metavar="RUN", help="run file to serve")
    parser.add_argument("--netft-port", type=int, default=49152, metavar="P",
                        help="UDP port to listen on for RDT requests (default %(default)s)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default %(default)s)")
    parser.add_argument("--pressure-to", type=endpoint(None), default=None, metavar="HOST:PORT",
                        help="send pressure lines here")
    parser.add_argument("--loss", type=probability, default=0.0, metavar="P", help="drop probability per record")
    parser.add_argument("--duplicate", type=probability, default=0.0, metavar="P",
                        help="probability of sending a record twice")
    parser.add_argument("--reorder", type=probability, default=0.0, metavar="P",
                        help="probability of holding a record back until after the next one")
    parser.add_argument("--jitter-ms", type=non_negative_float, default=0.0, metavar="J",
                        help="random extra delay per send, uniform in [0, J] ms")
    parser.add_argument("--seed", type=int, default=None, help="random seed of the impairments")
    parser.add_argument("--speed", type=non_negative_float, default=1.0, metavar="X",
                        help="pace: 1 = the run's own times, 0 = as fast as possible (default %(default)g)")
    parser.add_argument("--rate", type=float, default=None, metavar="HZ",
                        help="send at this fixed rate instead of the run's times")
    parser.add_argument("--loop", action="store_true", help="start over at the end of the run")
    parser.add_argument("--wait", type=float, default=60.0, metavar="S",
                        help="give up if no start request came within S seconds (default %(default)g)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop streaming after S seconds")
    parser.add_argument("--pressure-unit", type=pressure_unit, default="Pa", metavar="UNIT",
                        help="unit of the run's pressure columns (lines are sent in Pa)")
    add_sensor_options(parser)
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")


def run(args: argparse.Namespace) -> int:
    from ..live.simulator import Impairments, SensorSimulator

    if args.rate is not None and not (math.isfinite(args.rate) and args.rate > 0):
        raise UserError(f"--rate must be a positive number of Hz, got {args.rate}")
    run_data = read_played_run(args.run, args.pressure_unit)
    imp = Impairments(loss=args.loss, duplicate=args.duplicate, reorder=args.reorder,
                      jitter=args.jitter_ms / 1e3, seed=args.seed)
    try:
        sim = SensorSimulator(run_data.t, run_data.pressures, run_data.base_wrench, host=args.host,
                              port=args.netft_port, pressure_to=args.pressure_to,
                              calibration=calibration(args), impairments=imp, speed=args.speed,
                              loop=args.loop, rate=args.rate)
    except OSError as err:
        raise UserError(str(err)) from None
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    if not args.quiet:
        print(f"palpate sim-sensor: {args.run} ({len(run_data.t)} samples) as a Net F/T on "
              f"{sim.address[0]}:{sim.address[1]}"
              + (f", pressures to {args.pressure_to[0]}:{args.pressure_to[1]}" if args.pressure_to else ""),
              file=sys.stderr, flush=True)
    with sim:
        rep = sim.serve(stop, wait=args.wait, max_time=args.duration)
    if not args.quiet:
        if not rep.started:
            print("sim-sensor: no start request came", file=sys.stderr)
        print(f"sim-sensor: sent {rep.records} records ({len(rep.dropped)} dropped, {len(rep.duplicated)} "
              f"duplicated, {rep.expected_reordered} reordered), {rep.pressure_lines} pressure lines; "
              f"{rep.stop_requests} stop request(s)", file=sys.stderr)
    return 0 if rep.started else 1
