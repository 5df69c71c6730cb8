"""The argument types of every command: each raises ``ArgumentTypeError`` naming what it expected."""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable, Sequence

from ...units import PRESSURE_UNITS, UnitError, canonical_pressure_unit

__all__ = ["positive_float", "non_negative_float", "probability", "rtol", "finite_float", "int_at_least",
           "pressure_unit",
           "protect_negative_numbers", "UNITS", "ROBOT_HELP", "add_reality_option"]

UNITS = ", ".join(PRESSURE_UNITS)
ROBOT_HELP = "robot config: a TOML file or the name of a built-in config (default: %(default)s)"


def _float_where(text: str, ok, expected: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if not (math.isfinite(v) and ok(v)):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return v


def positive_float(text: str) -> float:
    return _float_where(text, lambda v: v > 0, "a positive number")


def non_negative_float(text: str) -> float:
    return _float_where(text, lambda v: v >= 0, "a number >= 0")


def probability(text: str) -> float:
    """A probability in [0, 1) (1 would drop or repeat everything)."""
    return _float_where(text, lambda v: 0 <= v < 1, "a probability in [0, 1)")


def rtol(text: str) -> float:
    v = positive_float(text)
    if v >= 1:
        raise argparse.ArgumentTypeError(f"expected a relative tolerance in (0, 1), got {text!r}")
    return v


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text.strip()!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text.strip()!r}")
    return v


def int_at_least(lo: int, what: str | None = None) -> Callable[[str], int]:
    """An integer >= ``lo``; ``what`` ("positive") names it in the error message."""
    expected = f"a {what} integer" if what else f"an integer >= {lo}"

    def conv(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return v
    return conv


def pressure_unit(text: str) -> str:
    try:
        return canonical_pressure_unit(text)
    except UnitError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


# argparse takes "-1e-3" or "-0.1atm" for an option (its negative-number test only knows
# "-1" and "-0.5"). A leading space makes it a value; float() and parse_pressure() strip it.
_NEGATIVE_VALUE = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*[A-Za-z]*[A-Za-z0-9]*$")


def protect_negative_numbers(argv: Sequence[str]) -> list[str]:
    return [" " + a if _NEGATIVE_VALUE.match(a) else a for a in argv]


def add_reality_option(p: argparse.ArgumentParser) -> None:
    """``--reality NAME|FILE.toml`` (simulate, study, demo; docs/simulator.md §7)."""
    p.add_argument("--reality", default=None, metavar="NAME|FILE.toml",
                   help="how the twin's true appendage and sensors differ from the robot config "
                   "the estimator is given: none, tmtdyn (as wrong as the calibrated TMTDyn rig) "
                   "or a TOML file with a [reality] table (default: the phantom config's, none)")
