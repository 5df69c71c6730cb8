"""``palpate import-bag``: a ROS 2 bag (base wrench + pressures) → a run file (CSV or Parquet)."""

from __future__ import annotations

import argparse

from .cli.argtypes import pressure_unit
from .cli.errors import UserError

NAME = "import-bag"
HELP = "convert a ROS 2 bag (WrenchStamped + pressures) to a run file (CSV or Parquet)"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Read a ROS 2 bag with rosbags (no ROS install): the base sensor from a "
        "geometry_msgs/msg/WrenchStamped topic, the chamber pressures from a "
        "std_msgs/msg/Float64MultiArray topic [p1, p2, p3] or three std_msgs/msg/Float64 "
        "topics. Each wrench message becomes a row, paired with the latest pressures "
        "received before it. Writes a run file (CSV, or Parquet for a .parquet name) with "
        "an extra column pressure_age [s].")
    parser.add_argument("bag", metavar="BAG", help="bag directory (with metadata.yaml)")
    parser.add_argument("-o", "--output", required=True, metavar="RUN.csv|RUN.parquet",
                        help="run file to write (never replaced without --force)")
    parser.add_argument("--wrench-topic", default="/netft/data", metavar="TOPIC",
                        help="WrenchStamped topic of the base sensor (default %(default)s)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--pressure-topic", default=None, metavar="TOPIC",
                       help="Float64MultiArray topic [p1, p2, p3] (default /pressures)")
    group.add_argument("--pressure-topics", nargs=3, default=None, metavar=("P1", "P2", "P3"),
                       help="three Float64 topics instead")
    parser.add_argument("--pressure-unit", type=pressure_unit, default="Pa", metavar="UNIT",
                        help="unit of the pressure values in the bag, gauge (default %(default)s)")
    parser.add_argument("--time", choices=("header", "receive"), default="header",
                        help="sample time: wrench header stamps or bag receive time (default %(default)s)")
    parser.add_argument("--force", action="store_true", help="replace an existing output file")
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def run(args: argparse.Namespace) -> int:
    from ..io.atomic import check_writable
    from ..io.rosbag import BagError, read_bag
    from ..io.runs import write_run

    check_writable(args.output, args.force)
    topic = args.pressure_topic or (None if args.pressure_topics else "/pressures")
    try:
        bag = read_bag(args.bag, wrench_topic=args.wrench_topic, pressure_topic=topic,
                       pressure_topics=tuple(args.pressure_topics) if args.pressure_topics else None,
                       pressure_unit=args.pressure_unit, time=args.time)
    except BagError as err:
        raise UserError(str(err)) from None
    run = bag.record
    write_run(args.output, run.t, run.pressures, run.base_wrench, extra={"pressure_age": bag.pressure_age},
              force=args.force)
    if not args.quiet:
        print(f"{args.bag}: {len(bag.t)} samples over {bag.t[-1]:.3f} s written to {args.output}"
              + (f"; {bag.skipped_before_pressure} wrench message(s) before the first pressures not written"
                 if bag.skipped_before_pressure else ""))
    return 0
