"""``palpate simulate-rig``: a twin calibration recording (Load1-like) for ``palpate calibrate``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .cli.argtypes import int_at_least

NAME = "simulate-rig"
HELP = "record the twin rig under a drawn --reality like TMTDyn's Load1, for palpate calibrate; with its truth"
DESCRIPTION = (
    "Make a calibration recording of the twin rig (docs/simulator.md §7.6): a rest at zero "
    "pressure, pressure steps held in free air and four pushes on the tip, recorded by the "
    "base F/T sensor, a tip F/T sensor and a tracker on the tip, all tared at rest, under the "
    "rig drawn from --reality for --seed (the same rig as 'palpate simulate --reality R --seed "
    "S'). Writes DIR/rig.csv in the recording format 'palpate calibrate' reads "
    "(docs/file-formats.md, 'Recordings') and DIR/truth.json: what was drawn. Never overwrites "
    "without --force.")


def configure(p: argparse.ArgumentParser) -> None:
    p.description = DESCRIPTION
    p.add_argument("--out", "-o", required=True, metavar="DIR", help="output directory (created)")
    p.add_argument("--reality", default="tmtdyn", metavar="NAME|FILE.toml",
                   help="how the true rig differs from --robot: none, tmtdyn or a TOML file with a [reality] "
                        "table (default %(default)s)")
    p.add_argument("--seed", type=int_at_least(0, "non-negative"), default=0, metavar="S",
                   help="the draw (default %(default)s)")
    p.add_argument("--robot", default="stiff-flop", metavar="ROBOT.toml",
                   help="the nominal robot config (default %(default)s)")
    p.add_argument("--phantom", default="phantom", metavar="PHANTOM.toml",
                   help="the twin's sensors ([sensors]) from this phantom config (default %(default)s)")
    p.add_argument("--no-noise", dest="noise", action="store_false", help="ideal sensors and tracker")
    p.add_argument("--force", action="store_true", help="overwrite rig.csv and truth.json")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")


def run(args: argparse.Namespace) -> int:
    from ..config import load_robot
    from ..io.atomic import check_writable, write_atomic
    from ..io.columns import BASE_COLUMNS, PRESSURE_COLUMNS, TIME_COLUMN, TIP_COLUMNS
    from ..io.recording import TRACKER_QUAT_COLUMNS, TRACKER_TIP_COLUMNS
    from ..io.table import write_table
    from ..sim import load_phantom
    from ..sim.reality import load_reality
    from ..sim.rig_recording import rig_recording
    from .cli.errors import UserError

    out = Path(args.out)
    csv, truth_path = out / "rig.csv", out / "truth.json"
    for p in (csv, truth_path):
        check_writable(p, args.force)
    robot = load_robot(args.robot)
    phantom = load_phantom(args.phantom)
    try:
        rec, truth = rig_recording(robot, load_reality(args.reality), phantom.sensors, args.seed, noise=args.noise)
    except ValueError as err:
        raise UserError(str(err)) from None
    cols = {TIME_COLUMN: rec.t}
    for names, arr in ((PRESSURE_COLUMNS, rec.pressures), (BASE_COLUMNS, rec.base), (TIP_COLUMNS, rec.tip),
                       (TRACKER_TIP_COLUMNS, rec.tracker_tip), (TRACKER_QUAT_COLUMNS, rec.tracker_quat)):
        cols.update({n: arr[:, k] for k, n in enumerate(names)})
    out.mkdir(parents=True, exist_ok=True)
    write_table(csv, cols, force=args.force)
    doc = {"recording": csv.name, "robot": args.robot, "phantom": args.phantom, "noise": args.noise,
           **truth.to_dict()}
    write_atomic(truth_path, json.dumps(doc, indent=1) + "\n", force=args.force)
    if not args.quiet:
        print(f"wrote {csv} ({len(rec)} samples, {rec.t[-1]:.1f} s) and {truth_path}; calibrate it with\n"
              f"  palpate calibrate {csv} --robot {args.robot} --fit-also stiffening moment_scale base_gain "
              f"--input-noise -o calibrated.toml")
    return 0
