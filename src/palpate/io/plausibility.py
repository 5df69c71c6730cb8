"""Plausibility of a run against the robot's working range: the checks that catch a wrong unit.

A run read in the wrong unit still estimates without error, to a wrong answer:

- a file in atm, bar or kPa read as Pa has every pressure far below what moves the
  module, where the chambers barely act, so the contact point comes out tens of mm off;
- a file in Pa read as atm has pressures of 1e9 Pa and more, where the chambers balloon,
  so most rows come back ``no_stretch_root`` (docs/model.md §3, the stretch λ has no root);
- a base reading far beyond any load the module can carry (a force in mN read as N) ends
  in ``no_stretch_root`` too, and is named with its row and column.

The robot's working range (:class:`WorkingRange`) comes from its own config: the module's
axial stiffness E·A_m against the chambers' pressure area (docs/model.md §3–§4).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..config import RobotConfig

__all__ = ["PlausibilityWarning", "PressureUnitWarning", "warn_base_wrench", "check_pressure_units",
           "check_base_wrench", "WorkingRange", "working_range",
           "TINY_PRESSURE_PA", "MOSTLY", "ACTING_STRAIN"]

#: every |p| below this [Pa] looks like atm or bar read as Pa (the paper's runs go to 1 atm),
#: when no robot is given to say what its chambers need
TINY_PRESSURE_PA = 10.0
#: this fraction of rows ``no_stretch_root`` or more looks like Pa read as atm or bar
MOSTLY = 0.5
#: the pressures act when they would stretch the module by this much (1 %)
ACTING_STRAIN = 0.01
#: pressures up to this many times the stiffness pressure are within the robot's range
BALLOON_FACTOR = 10.0


@dataclass(frozen=True)
class WorkingRange:
    """What a robot's own config says its inputs can be (docs/model.md §3–§4).

    Attributes
    ----------
    stiffness_pressure : float
        E·A_m / (6 A_p) [Pa]: the chamber pressure whose axial force alone would double
        the module's length. Pressures that act are a few % of it and more; ``inf``
        without chambers.
    acting_pressure : float
        :data:`ACTING_STRAIN` × ``stiffness_pressure`` [Pa]: the largest pressure of a
        pressurised run is above this.
    max_force : float
        E·A_m [N]: a base force beyond it would stretch the module to twice its length.
    max_moment : float
        ``max_force`` × the straight length sensor → contact [N·m].
    """

    stiffness_pressure: float
    acting_pressure: float
    max_force: float
    max_moment: float


def working_range(robot: RobotConfig) -> WorkingRange:
    """The :class:`WorkingRange` of a robot from its module and chambers."""
    mod, ch = robot.module, robot.chambers
    area = math.pi * (mod.outer_radius**2 - mod.inner_radius**2)
    a_p = 0.0
    if ch is not None:
        a_p = math.pi * ch.radius**2
        area -= 6 * a_p
    ea = mod.youngs_modulus * area
    p_s = ea / (6 * a_p) if a_p > 0 else math.inf
    return WorkingRange(p_s, ACTING_STRAIN * p_s, ea, ea * max(robot.straight_length, mod.length))


class PlausibilityWarning(UserWarning):
    """A run's inputs lie outside what the robot's config says they can be."""


class PressureUnitWarning(PlausibilityWarning):
    """The pressures of a run look like they are in another unit than the one given."""


def check_pressure_units(pressures: np.ndarray, status_names: Sequence[str] | None = None, *,
                         unit: str = "Pa", source: str = "run", robot: RobotConfig | None = None) -> list[str]:
    """Say why the pressures look like a wrong unit; return one message per problem.

    Parameters
    ----------
    pressures : (N, 3) gauge pressures as read, converted to Pa
    status_names : (N,) estimator status names of the same rows (``"ok"``,
        ``"no_stretch_root"``, ...), or None
    unit : the unit the file was read in (for the message)
    source : what to name in the message (the file)
    robot : the robot the run is estimated with: its :func:`working_range` sets what a
        pressure that acts is (without it, :data:`TINY_PRESSURE_PA`) and tells a
        pressure unit from a config that cannot hold the run

    Returns
    -------
    list of str, empty when nothing looks wrong
    """
    p = np.asarray(pressures, dtype=float).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    rng = working_range(robot) if robot is not None and robot.chambers is not None else None
    floor = rng.acting_pressure if rng is not None else TINY_PRESSURE_PA
    notes: list[str] = []
    top = float(np.max(np.abs(p))) if p.size else float("nan")
    if p.size and 0 < top < floor:
        why = (f"below {floor:.3g} Pa, the pressure that stretches this robot's module by "
               f"{100 * ACTING_STRAIN:g} %" if rng is not None else f"below {floor:g} Pa")
        notes.append(
            f"{source}: every pressure is {why} (largest {top:.3g} Pa, read as {unit}); the "
            "chambers barely act at such pressures, so the estimates are probably wrong. Was "
            "the file in kPa, bar or atm? Give its pressure unit (an unpressurised run may "
            "ignore this)")
    if status_names is not None and len(status_names):
        names = np.asarray(status_names)  # an array as it is; a list becomes one
        n_root = int(np.count_nonzero(names == "no_stretch_root"))
        if n_root >= MOSTLY * len(names) and n_root > 0:
            if rng is not None and top <= BALLOON_FACTOR * rng.stiffness_pressure:
                notes.append(
                    f"{source}: {n_root} of {len(names)} rows came back no_stretch_root, at "
                    f"pressures within this robot's range (largest {top:.3g} Pa, read as {unit}): "
                    "not a pressure unit. Check the base readings (their unit) and the robot "
                    "config (a modulus in kPa written as Pa, say)")
            else:
                notes.append(
                    f"{source}: {n_root} of {len(names)} rows came back no_stretch_root (the "
                    f"chambers balloon; largest pressure {top:.3g} Pa, read as {unit}). A file "
                    "in Pa read as atm or bar looks like this: check its pressure unit")
    return notes


def check_base_wrench(base_wrench: np.ndarray, robot: RobotConfig, *, source: str = "run",
                      rows: np.ndarray | None = None, lines: np.ndarray | None = None) -> list[str]:
    """Name the base readings beyond any load the robot can carry (:func:`working_range`).

    Parameters
    ----------
    base_wrench : (N, 6) base readings [F_b (N), M_b (N·m)] as read
    robot : the robot config
    source : the file, for the message
    rows, lines : (N,) 1-based data rows and file lines of the readings (default 1..N, none)

    Returns
    -------
    list of str: one message naming the first implausible cell (value, row, line, column)
    and how many rows hold one, or empty
    """
    from .columns import BASE_COLUMNS

    w = np.asarray(base_wrench, dtype=float).reshape(-1, 6)
    rng = working_range(robot)
    limit = np.array([rng.max_force] * 3 + [rng.max_moment] * 3)
    with np.errstate(invalid="ignore"):
        over = np.abs(w) > limit
    bad_rows = np.flatnonzero(over.any(axis=1))
    if bad_rows.size == 0:
        return []
    i = int(bad_rows[0])
    k = int(np.flatnonzero(over[i])[0])
    row = int(rows[i]) if rows is not None else i + 1
    where = f"line {int(lines[i])} (data row {row})" if lines is not None else f"data row {row}"
    unit, what = ("N", "force") if k < 3 else ("N·m", "moment")
    more = f"; {bad_rows.size} rows hold such readings" if bad_rows.size > 1 else ""
    return [f"{source}: {where}, column {BASE_COLUMNS[k]!r}: {w[i, k]:.4g} {unit} is beyond any {what} this "
            f"robot can carry (|{what}| ≤ {limit[k]:.3g} {unit}, which would stretch its module to twice "
            f"its length){more}; check the sensor's unit and scale"]


def warn_pressure_units(pressures: np.ndarray, status_names: Sequence[str] | None = None, *,
                        unit: str = "Pa", source: str = "run", robot: RobotConfig | None = None,
                        stacklevel: int = 2) -> list[str]:
    """:func:`check_pressure_units`, each message also issued as a :class:`PressureUnitWarning`."""
    notes = check_pressure_units(pressures, status_names, unit=unit, source=source, robot=robot)
    for note in notes:
        warnings.warn(note, PressureUnitWarning, stacklevel=stacklevel + 1)
    return notes


def warn_base_wrench(base_wrench: np.ndarray, robot: RobotConfig, *, source: str = "run",
                     rows: np.ndarray | None = None, lines: np.ndarray | None = None,
                     stacklevel: int = 2) -> list[str]:
    """:func:`check_base_wrench`, each message also issued as a :class:`PlausibilityWarning`."""
    notes = check_base_wrench(base_wrench, robot, source=source, rows=rows, lines=lines)
    for note in notes:
        warnings.warn(note, PlausibilityWarning, stacklevel=stacklevel + 1)
    return notes
