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
           "check_base_wrench", "WorkingRange", "working_range", "PressureTally", "tally_pressures",
           "pressure_notes", "WrenchTally", "tally_base_wrench", "base_wrench_notes", "warn_notes",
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


@dataclass(frozen=True)
class PressureTally:
    """What :func:`check_pressure_units` looks at, added up block by block (``a + b``): a
    run estimated in blocks gets the notes of the whole run.

    Attributes
    ----------
    top : largest |p| [Pa] over the rows whose three pressures are finite (NaN: none)
    rows : rows with an estimator status
    no_root : of them, rows that came back ``no_stretch_root``
    """

    top: float = math.nan
    rows: int = 0
    no_root: int = 0

    def __add__(self, other: PressureTally) -> PressureTally:
        top = self.top if math.isnan(other.top) else other.top if math.isnan(self.top) else max(self.top, other.top)
        return PressureTally(top, self.rows + other.rows, self.no_root + other.no_root)


def tally_pressures(pressures: np.ndarray, status_names: Sequence[str] | None = None, *,
                    no_root: int | None = None) -> PressureTally:
    """The :class:`PressureTally` of (N, 3) pressures [Pa] and their rows' status names (or,
    for N rows, the count ``no_root`` of ``no_stretch_root`` among them)."""
    p = np.asarray(pressures, dtype=float).reshape(-1, 3)
    finite = np.isfinite(p).all(axis=1)
    p = p if finite.all() else p[finite]
    top = float(np.max(np.abs(p))) if p.size else math.nan
    if no_root is not None:
        return PressureTally(top, int(finite.size), int(no_root))
    if status_names is None or not len(status_names):
        return PressureTally(top)
    names = np.asarray(status_names)  # an array as it is; a list becomes one
    return PressureTally(top, len(names), int(np.count_nonzero(names == "no_stretch_root")))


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
    return pressure_notes(tally_pressures(pressures, status_names), unit=unit, source=source, robot=robot)


def pressure_notes(tally: PressureTally, *, unit: str = "Pa", source: str = "run",
                   robot: RobotConfig | None = None) -> list[str]:
    """:func:`check_pressure_units` from a :class:`PressureTally` (same arguments)."""
    rng = working_range(robot) if robot is not None and robot.chambers is not None else None
    floor = rng.acting_pressure if rng is not None else TINY_PRESSURE_PA
    notes: list[str] = []
    top = tally.top
    if 0 < top < floor:
        why = (f"below {floor:.3g} Pa, the pressure that stretches this robot's module by "
               f"{100 * ACTING_STRAIN:g} %" if rng is not None else f"below {floor:g} Pa")
        notes.append(
            f"{source}: every pressure is {why} (largest {top:.3g} Pa, read as {unit}); the "
            "chambers barely act at such pressures, so the estimates are probably wrong. Was "
            "the file in kPa, bar or atm? Give its pressure unit (an unpressurised run may "
            "ignore this)")
    if tally.rows:
        n_root = tally.no_root
        if n_root >= MOSTLY * tally.rows and n_root > 0:
            if rng is not None and top <= BALLOON_FACTOR * rng.stiffness_pressure:
                notes.append(
                    f"{source}: {n_root} of {tally.rows} rows came back no_stretch_root, at "
                    f"pressures within this robot's range (largest {top:.3g} Pa, read as {unit}): "
                    "not a pressure unit. Check the base readings (their unit) and the robot "
                    "config (a modulus in kPa written as Pa, say)")
            else:
                notes.append(
                    f"{source}: {n_root} of {tally.rows} rows came back no_stretch_root (the "
                    f"chambers balloon; largest pressure {top:.3g} Pa, read as {unit}). A file "
                    "in Pa read as atm or bar looks like this: check its pressure unit")
    return notes


@dataclass(frozen=True)
class WrenchTally:
    """What :func:`check_base_wrench` looks at, added up block by block (``a + b``, ``a``
    the earlier rows).

    Attributes
    ----------
    rows : rows holding a reading beyond the robot's range
    first : (data row, file line or None, column index 0–5, value) of the first such cell, or None
    """

    rows: int = 0
    first: tuple[int, int | None, int, float] | None = None

    def __add__(self, other: WrenchTally) -> WrenchTally:
        return WrenchTally(self.rows + other.rows, self.first if self.first is not None else other.first)


def tally_base_wrench(base_wrench: np.ndarray, robot: RobotConfig, *, rows: np.ndarray | None = None,
                      lines: np.ndarray | None = None) -> WrenchTally:
    """The :class:`WrenchTally` of (N, 6) base readings (arguments as :func:`check_base_wrench`)."""
    w = np.asarray(base_wrench, dtype=float).reshape(-1, 6)
    rng = working_range(robot)
    limit = np.array([rng.max_force] * 3 + [rng.max_moment] * 3)
    with np.errstate(invalid="ignore"):
        over = np.abs(w) > limit
    bad_rows = np.flatnonzero(over.any(axis=1))
    if bad_rows.size == 0:
        return WrenchTally()
    i = int(bad_rows[0])
    k = int(np.flatnonzero(over[i])[0])
    row = int(rows[i]) if rows is not None else i + 1
    return WrenchTally(int(bad_rows.size), (row, int(lines[i]) if lines is not None else None, k, float(w[i, k])))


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
    return base_wrench_notes(tally_base_wrench(base_wrench, robot, rows=rows, lines=lines), robot, source=source)


def base_wrench_notes(tally: WrenchTally, robot: RobotConfig, *, source: str = "run") -> list[str]:
    """:func:`check_base_wrench` from a :class:`WrenchTally`."""
    from .columns import BASE_COLUMNS

    if tally.first is None:
        return []
    row, line, k, value = tally.first
    rng = working_range(robot)
    limit = rng.max_force if k < 3 else rng.max_moment
    where = f"line {line} (data row {row})" if line is not None else f"data row {row}"
    unit, what = ("N", "force") if k < 3 else ("N·m", "moment")
    more = f"; {tally.rows} rows hold such readings" if tally.rows > 1 else ""
    return [f"{source}: {where}, column {BASE_COLUMNS[k]!r}: {value:.4g} {unit} is beyond any {what} this "
            f"robot can carry (|{what}| ≤ {limit:.3g} {unit}, which would stretch its module to twice "
            f"its length){more}; check the sensor's unit and scale"]


def warn_pressure_units(pressures: np.ndarray, status_names: Sequence[str] | None = None, *,
                        unit: str = "Pa", source: str = "run", robot: RobotConfig | None = None,
                        stacklevel: int = 2) -> list[str]:
    """:func:`check_pressure_units`, each message also issued as a :class:`PressureUnitWarning`."""
    return warn_notes(check_pressure_units(pressures, status_names, unit=unit, source=source, robot=robot),
                      PressureUnitWarning, stacklevel + 1)


def warn_base_wrench(base_wrench: np.ndarray, robot: RobotConfig, *, source: str = "run",
                     rows: np.ndarray | None = None, lines: np.ndarray | None = None,
                     stacklevel: int = 2) -> list[str]:
    """:func:`check_base_wrench`, each message also issued as a :class:`PlausibilityWarning`."""
    return warn_notes(check_base_wrench(base_wrench, robot, source=source, rows=rows, lines=lines),
                      PlausibilityWarning, stacklevel + 1)


def warn_notes(notes: list[str], category: type[PlausibilityWarning] = PlausibilityWarning,
               stacklevel: int = 2) -> list[str]:
    """Issue each of ``notes`` (from :func:`pressure_notes`, :func:`base_wrench_notes`) as a
    warning of ``category``; returns them."""
    for note in notes:
        warnings.warn(note, category, stacklevel=stacklevel + 1)
    return notes
