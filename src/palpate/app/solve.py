"""``palpate solve``: what the base sensor reads for given pressures and tip load (shooting)."""

from __future__ import annotations

import argparse
import json
import math

from ..units import parse_pressure
from .cli.argtypes import ROBOT_HELP, UNITS, finite_float, pressure_unit
from .cli.errors import EXIT_NOT_CONVERGED, EXIT_OK

__all__ = ["NAME", "HELP", "configure", "run"]

NAME = "solve"
HELP = "what the base sensor reads for given pressures and tip load (shooting)"
DESCRIPTION = (
    "Solve the boundary-value problem: given the chamber pressures and the tip load "
    "[F_t, M_t] that the environment applies at the contact point (base frame, moment "
    "about the contact point), find the base reading [F_b (N), M_b (N·m)] (base frame, "
    "about the sensor origin), the contact point [m] and the tip frame. "
    "Exits with 3 if the solver does not converge.")


def _fmt(values, digits: int = 6) -> str:
    return "  ".join(f"{float(v): .{digits}g}" for v in values)


def _json_number(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None  # JSON has no NaN


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="stiff-flop", metavar="ROBOT", help=ROBOT_HELP)
    p.add_argument("--pressure", nargs=3, required=True, metavar=("P1", "P2", "P3"),
                   help="gauge pressures of chamber pairs 1..3, in --pressure-unit, or each "
                        "with its own unit, e.g. 0.5atm 20kPa 0")
    p.add_argument("--pressure-unit", type=pressure_unit, default="Pa", metavar="UNIT",
                   help=f"unit of pressures given without one: {UNITS} (default %(default)s)")
    p.add_argument("--tip-force", nargs=3, type=finite_float, required=True,
                   metavar=("FX", "FY", "FZ"),
                   help="tip force F_t [N], base frame, applied by the environment")
    p.add_argument("--tip-moment", nargs=3, type=finite_float, default=[0.0, 0.0, 0.0],
                   metavar=("MX", "MY", "MZ"),
                   help="tip moment M_t [N·m], base frame, about the contact point (default 0 0 0)")
    p.add_argument("--json", action="store_true",
                   help="print JSON: base_force [N], base_moment [N·m], contact [m], "
                        "tip_frame (3x3, columns d1 d2 d3), converged, and more")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..config import load_robot

    robot = load_robot(args.robot)
    pressures = np.array([parse_pressure(x, args.pressure_unit) for x in args.pressure])
    tip = np.array([*args.tip_force, *args.tip_moment], dtype=float)

    from .. import rod

    res = rod.solve(robot, pressures, tip_wrench=tip)  # one case: scalars, no sample axis
    base, contact, frame = res.base_wrench, res.contact, res.tip_frame
    converged, residual, iterations, status = res.converged, res.residual, res.iterations, int(res.status)
    status_name = rod.Status.describe(status)
    sensor = np.asarray(rod.tip_sensor_reading(
        robot, contact[None], frame[None], tip[None]), dtype=float).reshape(-1, 6)[0]

    if args.json:
        out = {
            "base_force": [_json_number(v) for v in base[:3]],
            "base_moment": [_json_number(v) for v in base[3:]],
            "contact": [_json_number(v) for v in contact],
            "tip_frame": [[_json_number(v) for v in row] for row in frame],
            "converged": converged,
            "residual": _json_number(residual),
            "iterations": iterations,
            "status": status,
            "status_name": status_name,
            "pressures_pa": [float(v) for v in pressures],
            "tip_force": [float(v) for v in tip[:3]],
            "tip_moment": [float(v) for v in tip[3:]],
        }
        out["tip_sensor"] = [_json_number(v) for v in sensor]
        print(json.dumps(out, indent=2))
    else:
        print(f"pressures [Pa]:          {_fmt(pressures)}")
        print("tip load (base frame, about the contact point):")
        print(f"  force  F_t [N]:        {_fmt(tip[:3])}")
        print(f"  moment M_t [N·m]:      {_fmt(tip[3:])}")
        print("base reading (base frame, about the sensor origin):")
        print(f"  force  F_b [N]:        {_fmt(base[:3])}")
        print(f"  moment M_b [N·m]:      {_fmt(base[3:])}")
        print(f"contact point c [m]:     {_fmt(contact)}")
        print(f"tip tangent d3:          {_fmt(frame[:, 2])}")
        print(f"tip sensor f [N]:        {_fmt(sensor[:3])}")
        print(f"tip sensor tau [N·m]:    {_fmt(sensor[3:])}")
        print(f"converged: {'yes' if converged else 'NO'} (status {status_name}, residual "
              f"{residual:.3g}, {iterations} iterations)")
    return EXIT_OK if converged else EXIT_NOT_CONVERGED
