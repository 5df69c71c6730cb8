"""Run files: the CSV log of one probing run (``docs/file-formats.md``).

A run file has a header row and one row per sample. Required columns::

    t, p1, p2, p3, base_fx, base_fy, base_fz, base_mx, base_my, base_mz

(s, gauge pressure of chamber pairs 1..3, base reading: force in N and moment in N·m,
base frame, moment about the sensor origin). Optional, recognised columns:
``tip_fx … tip_mz`` (tip-sensor reading, in the tip-sensor frame, N and N·m),
``slider_y`` (phantom displacement, m), ``sim_status`` (integer, 0 = valid sample) and
``control_phase`` (integer, a force-controlled sweep's phase, docs/control.md §4).
Every other column is kept as text, in order, untouched.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np

from ..units import canonical_pressure_unit, pressure_factor
from .columns import (
    BASE_COLUMNS,
    CONTROL_PHASE_COLUMN,
    OPTIONAL_COLUMNS,
    PRESSURE_COLUMNS,
    PROBE_COLUMNS,
    REQUIRED_COLUMNS,
    RIGID_REQUIRED_COLUMNS,
    SIM_STATUS_COLUMN,
    SLIDER_COLUMN,
    TIME_COLUMN,
    TIP_COLUMNS,
    TRUTH_COLUMNS,
)
from .errors import RowProblem, RunFileError
from .table import RawTable, missing_column_message, parse_numeric, read_raw_table, write_table

__all__ = [
    "TIME_COLUMN",
    "PRESSURE_COLUMNS",
    "BASE_COLUMNS",
    "TIP_COLUMNS",
    "REQUIRED_COLUMNS",
    "OPTIONAL_COLUMNS",
    "RunData",
    "RunInfo",
    "read_run",
    "run_from_columns",
    "write_run",
]



@dataclass(frozen=True)
class RunInfo:
    """What the experiment's manifest says of a run (docs/file-formats.md).

    Attributes
    ----------
    name
        Run file name (used in messages), e.g. ``"I-r1-x0.csv"``.
    probe
        ``"continuum"`` or ``"rigid"`` (selects the run-file layout).
    scenario
        Actuation scenario, e.g. ``"I"`` (``"IV"``: the rigid probe).
    repeat
        Repeat number, from 1.
    pass_x
        Lateral offset of the pass [m]: ``x_t = c_x + pass_x``.
    line_x
        The phantom line ``x_t`` [m] the pass follows (the lane), or None: then the
        run's median ``x_t`` groups it with the runs of the same line.
    indentation
        The rigid probe's set indentation [m], or None.
    source
        The file the run was read from (None: in memory, e.g. the twin's).
    """

    name: str = ""
    probe: Literal["continuum", "rigid"] = "continuum"
    scenario: str = ""
    repeat: int = 1
    pass_x: float = 0.0
    line_x: float | None = None
    indentation: float | None = None
    source: Path | None = None


@dataclass(frozen=True)
class RunData:
    """One probing run: the one record of a run, from a file or from the twin.

    All arrays have one entry per sample (data row). SI units; base frame unless said.

    Attributes
    ----------
    t : (N,) float
        Time [s], strictly increasing over the rows that are not ``bad``.
    pressures : (N, 3) float or None
        Gauge pressures of chamber pairs 1..3 [Pa] (converted from the file's unit);
        None for a rigid-probe run.
    base_wrench : (N, 6) float or None
        Base reading ``[F_b (N), M_b (N·m)]``, base frame, moment about the sensor origin;
        None for a rigid-probe run.
    tip_sensor : (N, 6) float or None
        Tip-sensor reading ``[f (N), tau (N·m)]`` in the tip-sensor frame, about its
        origin (docs/model.md §7; the rigid probe: base axes), when present.
    slider_y : (N,) float or None
        Phantom displacement ``s_y`` [m], when present.
    sim_status : (N,) int or None
        The simulator's per-sample flag (0 = valid), when present.
    probe_position : (N, 3) float or None
        The rigid probe's contact point [m], base frame (``probe_x … probe_z``).
    control_phase : (N,) int or None
        A force-controlled sweep's phase per sample (docs/control.md §4; 4 =
        :data:`~palpate.io.columns.TRACK_PHASE`, tracking), when present.
    truth : name -> (N,) float
        The twin's ground truth (:data:`~palpate.io.columns.TRUTH_COLUMNS` present).
    info
        What the manifest says of the run (:class:`RunInfo`).
    path
        The file it came from, or None.
    header
        All column names, in file order.
    extra
        Every other column, name -> the cells as text, untouched, in file order.
    lines : (N,) int
        1-based line number of each data row in the file.
    bad : (N,) bool
        Rows that could not be used: a bad cell (with ``skip_bad_rows=True``), or
        ``sim_status != 0``. Their numeric values are NaN except ``t`` where it was read.
        Built without it, ``bad`` is ``sim_status != 0`` (and ``lines`` 2, 3, …);
        :func:`dataclasses.replace` keeps the ``bad`` it is given.
    problems
        What was wrong with each bad row (:class:`RowProblem`; one per bad cell).
    pressure_unit
        Unit the pressure columns were written in (converted to Pa here).
    notes
        The reader's remarks that are not errors (empty spreadsheet rows skipped).
    """

    t: np.ndarray
    pressures: np.ndarray | None
    base_wrench: np.ndarray | None
    tip_sensor: np.ndarray | None = None
    slider_y: np.ndarray | None = None
    sim_status: np.ndarray | None = None
    probe_position: np.ndarray | None = None
    control_phase: np.ndarray | None = None
    truth: Mapping[str, np.ndarray] = field(default_factory=dict)
    info: RunInfo = field(default_factory=RunInfo)
    path: Path | None = None
    header: tuple[str, ...] = ()
    extra: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    lines: np.ndarray | None = None
    bad: np.ndarray | None = None
    problems: tuple[RowProblem, ...] = ()
    pressure_unit: str = "Pa"
    _table: RawTable | None = field(default=None, repr=False)
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.t)
        if self.bad is None:
            bad = np.zeros(n, dtype=bool)
            if self.sim_status is not None:
                bad |= np.asarray(self.sim_status) != 0
            object.__setattr__(self, "bad", bad)
        if self.lines is None:
            object.__setattr__(self, "lines", np.arange(2, n + 2))

    @property
    def name(self) -> str:
        """The run's name: the manifest's file name, else the file's, else ``""``."""
        return self.info.name or (self.path.name if self.path is not None else "")

    def __len__(self) -> int:
        return len(self.t)

    @property
    def n_samples(self) -> int:
        """Number of data rows N (including bad ones)."""
        return len(self.t)

    @property
    def valid(self) -> np.ndarray:
        """(N,) bool, rows that can be estimated (``~bad``)."""
        return ~self.bad

    def passthrough(self) -> dict[str, tuple[str, ...]]:
        """All columns other than ``t``, as the original text, in file order.

        This is what ``keep_columns`` copies into an estimator output.
        """
        tab = self._raw()
        return {name: tab.columns[name] for name in self.header if name != TIME_COLUMN}

    def _raw(self) -> RawTable:
        if self._table is None:
            raise ValueError("this RunData was not read from a file; it has no raw cells")
        return self._table

    def numeric(self, name: str, *, empty: float | None = None) -> np.ndarray:
        """Any column as floats, e.g. the simulator's ``true_*`` ground truth.

        Parameters
        ----------
        name
            Column name.
        empty
            Value for empty cells; ``None`` makes an empty cell an error.

        Returns
        -------
        (N,) float
            Non-finite values (``nan``, ``inf``) are returned as they are.

        Raises
        ------
        RunFileError
            No such column, or a cell that is not a number (names file, line, row, column).
        """
        tab = self._raw()
        if name not in tab.columns:
            raise RunFileError(
                f"{tab.source()}: no column {name!r}; columns are {', '.join(tab.header)}", tab.path)
        problems: list[RowProblem] = []
        check = None
        if empty is not None:
            check = np.array([c.strip() != "" for c in tab.columns[name]], dtype=bool)
        values, _ = parse_numeric(tab, name, finite=False, check=check, problems=problems)
        if problems:
            raise RunFileError(problems[0].describe(tab.source()), tab.path, problems)
        if empty is not None:
            values[~check] = empty
        return values


def read_run(path: str | Path, *, skip_bad_rows: bool = False,
             pressure_unit: str = "Pa", info: RunInfo | None = None) -> RunData:
    """Read and validate a run file.

    Parameters
    ----------
    path
        The CSV file.
    skip_bad_rows
        ``False``: the first bad cell raises :class:`RunFileError`. ``True``: bad rows are
        kept, marked in :attr:`RunData.bad` and described in :attr:`RunData.problems`.
    pressure_unit
        Unit of the ``p1, p2, p3`` columns (see :data:`palpate.units.PRESSURE_UNITS`);
        the returned pressures are in Pa.
    info
        What the manifest says of the run; its ``probe`` selects the layout: a
        ``"rigid"`` run has ``t``, ``probe_x … probe_z`` and ``tip_fx … tip_mz`` instead
        of the pressures and the base reading. Default: a continuum run named after
        the file.

    Returns
    -------
    RunData

    Raises
    ------
    RunFileError
        Missing file or required column, or (without ``skip_bad_rows``) a non-numeric
        cell, a non-finite value, a row with the wrong number of fields, or time that
        does not strictly increase. The message names the file, the line number and
        1-based data row, the column, and what was expected.
    palpate.units.UnitError
        Unknown ``pressure_unit``.
    """
    unit = canonical_pressure_unit(pressure_unit)
    rigid = info is not None and info.probe == "rigid"
    required = RIGID_REQUIRED_COLUMNS if rigid else REQUIRED_COLUMNS
    tab = read_raw_table(path, what="run file", expected=required)
    src = tab.source()

    for name in required:
        if name not in tab.columns:
            raise RunFileError(missing_column_message(tab, name, required), tab.path)
    present_tip = [c for c in TIP_COLUMNS if c in tab.columns]
    if present_tip and len(present_tip) != len(TIP_COLUMNS):
        missing = [c for c in TIP_COLUMNS if c not in tab.columns]
        raise RunFileError(
            f"{src}: header (line {tab.header_line}): the tip-sensor columns come as a set of "
            f"six ({', '.join(TIP_COLUMNS)}); missing {', '.join(missing)}", tab.path)
    if tab.n_rows == 0:
        raise RunFileError(f"{src}: no data rows after the header (line {tab.header_line})", tab.path)

    n = tab.n_rows
    problems: list[RowProblem] = list(tab.ragged)
    ragged = np.zeros(n, dtype=bool)
    for pr in tab.ragged:
        ragged[pr.row - 1] = True
    not_ragged = ~ragged

    # A row the simulator flagged as invalid may legitimately hold NaN; only its time
    # is checked (the output row needs it).
    sim_status = None
    flagged = np.zeros(n, dtype=bool)
    if SIM_STATUS_COLUMN in tab.columns:
        vals, bad_s = parse_numeric(tab, SIM_STATUS_COLUMN, integer=True, check=not_ragged,
                                    problems=problems)
        sim_status = np.where(bad_s | ~np.isfinite(vals), -1, np.nan_to_num(vals)).astype(np.int64)
        flagged = (sim_status != 0) & ~bad_s & not_ragged
    check = not_ragged & ~flagged

    t, bad_t = parse_numeric(tab, TIME_COLUMN, check=not_ragged, problems=problems)
    _check_time(tab, t, bad_t | ragged, problems)

    def block(names: tuple[str, ...]) -> np.ndarray:
        out = np.empty((n, len(names)))
        for k, name in enumerate(names):
            out[:, k], _ = parse_numeric(tab, name, check=check, problems=problems)
        return out

    pressures = None if rigid else block(PRESSURE_COLUMNS) * pressure_factor(unit)
    base = None if rigid else block(BASE_COLUMNS)
    tip = block(TIP_COLUMNS) if present_tip else None
    slider = block((SLIDER_COLUMN,))[:, 0] if SLIDER_COLUMN in tab.columns else None
    probe = block(PROBE_COLUMNS) if rigid else None
    phase = None
    if CONTROL_PHASE_COLUMN in tab.columns:
        vals, bad_c = parse_numeric(tab, CONTROL_PHASE_COLUMN, integer=True, check=not_ragged,
                                    problems=problems)
        phase = np.where(bad_c | ~np.isfinite(vals), -1, np.nan_to_num(vals)).astype(np.int64)
    # the twin's ground truth: NaN (or an empty cell) where it has none (out of contact);
    # a cell that is not a number is NaN too, and said in the notes (it is no input)
    truth, truth_problems = {}, []
    for name in TRUTH_COLUMNS:
        if name in tab.columns:
            filled = np.array([c.strip() != "" for c in tab.columns[name]], dtype=bool)
            truth[name], _ = parse_numeric(tab, name, finite=False, check=not_ragged & filled,
                                           problems=truth_problems)
            truth[name][~filled] = np.nan

    bad = ragged | flagged
    for pr in problems:
        bad[pr.row - 1] = True
    if problems:
        # Report in file order: row first, then column position.
        order = {name: i for i, name in enumerate(tab.header)}
        problems.sort(key=lambda p: (p.row, order.get(p.column, len(order)) if p.column else -1))
        if not skip_bad_rows:
            n_bad = int(np.count_nonzero(bad & ~flagged))
            more = (f" ({n_bad - 1} more bad row{'s' if n_bad > 2 else ''}; "
                    "pass skip_bad_rows=True to mark bad rows and carry on)"
                    if n_bad > 1 else
                    " (pass skip_bad_rows=True to mark bad rows and carry on)")
            raise RunFileError(problems[0].describe(src) + more, tab.path, problems)

    for arr in (pressures, base, tip, slider, probe):
        if arr is not None:
            arr[bad] = np.nan
    known = set(REQUIRED_COLUMNS) | set(OPTIONAL_COLUMNS)
    extra = {name: tab.columns[name] for name in tab.header if name not in known}
    if info is None:
        info = RunInfo(name=tab.path.name if tab.path is not None else "")
    return RunData(
        t=t, pressures=pressures, base_wrench=base, tip_sensor=tip, slider_y=slider,
        sim_status=sim_status, probe_position=probe, control_phase=phase, truth=truth,
        info=replace(info, source=tab.path), path=tab.path, header=tuple(tab.header),
        extra=extra, lines=tab.lines, bad=bad, problems=tuple(problems), pressure_unit=unit,
        _table=tab, notes=tuple(tab.notes) + tuple(
            f"{pr.describe(src)}; ground truth read as NaN" for pr in truth_problems),
    )


def run_from_columns(columns: Mapping[str, np.ndarray], info: RunInfo) -> RunData:
    """The run record of a run held as named columns (the twin's, docs/interfaces.md).

    Parameters
    ----------
    columns
        Column name -> (N,) array, the names and units of a run file (pressures in Pa).
    info
        What the manifest says of the run.

    Returns
    -------
    RunData
        ``bad`` marks the samples with ``sim_status != 0``; nothing is copied.
    """
    def block(names: tuple[str, ...]) -> np.ndarray | None:
        if not all(n in columns for n in names):
            return None
        return np.stack([np.asarray(columns[n], float) for n in names], axis=1)

    sim_status = None
    if SIM_STATUS_COLUMN in columns:
        raw = np.asarray(columns[SIM_STATUS_COLUMN], float)
        sim_status = np.where(np.isfinite(raw), raw, -1).astype(np.int64)
    slider = columns.get(SLIDER_COLUMN)
    phase = columns.get(CONTROL_PHASE_COLUMN)
    return RunData(
        t=np.asarray(columns[TIME_COLUMN], float), pressures=block(PRESSURE_COLUMNS),
        base_wrench=block(BASE_COLUMNS), tip_sensor=block(TIP_COLUMNS),
        slider_y=None if slider is None else np.asarray(slider, float), sim_status=sim_status,
        probe_position=block(PROBE_COLUMNS),
        control_phase=None if phase is None else np.asarray(phase).astype(np.int64),
        truth={n: np.asarray(columns[n], float) for n in TRUTH_COLUMNS if n in columns},
        info=info, header=tuple(columns))


def _check_time(tab: RawTable, t: np.ndarray, skip: np.ndarray, problems: list[RowProblem]) -> None:
    """Record rows whose time is not greater than the last good time before them."""
    ok = ~skip
    tt = t[ok]
    if tt.size < 2 or np.all(np.diff(tt) > 0):
        return
    cells = tab.columns[TIME_COLUMN]
    last = -np.inf
    last_i = 0
    for i in np.flatnonzero(ok):
        if t[i] > last:
            last, last_i = t[i], i
        else:
            problems.append(RowProblem(
                int(tab.lines[i]), int(i) + 1, TIME_COLUMN,
                f"time must be strictly increasing: got {cells[i].strip()} after "
                f"{cells[last_i].strip()} (line {int(tab.lines[last_i])})"))


def write_run(path: str | Path, t, pressures, base_wrench, *, tip_sensor=None, slider_y=None,
              sim_status=None, extra: Mapping[str, object] | None = None,
              pressure_unit: str = "Pa", force: bool = False) -> Path:
    """Write a run file (the inverse of :func:`read_run`), atomically.

    Parameters
    ----------
    path
        Output CSV.
    t : (N,) float
        Time [s].
    pressures : (N, 3) float
        Gauge pressures [Pa]; written in ``pressure_unit``.
    base_wrench : (N, 6) float
        Base reading [N, N·m], base frame, about the sensor origin.
    tip_sensor : (N, 6) float, optional
        Tip-sensor reading in its own frame.
    slider_y : (N,) float, optional
        Phantom displacement [m].
    sim_status : (N,) int, optional
        0 = valid sample.
    extra
        More columns (name -> (N,) array or sequence of strings), written after these.
    pressure_unit
        Unit for the pressure columns.
    force
        Replace an existing file.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.
    """
    t = np.asarray(t, dtype=float)
    n = t.shape[0]
    p = np.asarray(pressures, dtype=float).reshape(n, 3) / pressure_factor(pressure_unit)
    b = np.asarray(base_wrench, dtype=float).reshape(n, 6)
    cols: dict[str, object] = {TIME_COLUMN: t}
    cols.update({c: p[:, k] for k, c in enumerate(PRESSURE_COLUMNS)})
    cols.update({c: b[:, k] for k, c in enumerate(BASE_COLUMNS)})
    if tip_sensor is not None:
        ts = np.asarray(tip_sensor, dtype=float).reshape(n, 6)
        cols.update({c: ts[:, k] for k, c in enumerate(TIP_COLUMNS)})
    if slider_y is not None:
        cols[SLIDER_COLUMN] = np.asarray(slider_y, dtype=float).reshape(n)
    if sim_status is not None:
        cols[SIM_STATUS_COLUMN] = np.asarray(sim_status, dtype=np.int64).reshape(n)
    for name, col in (extra or {}).items():
        if name in cols:
            raise ValueError(f"extra column {name!r} clashes with a run-file column")
        cols[name] = np.asarray(col) if not isinstance(col, (list, tuple)) else col
    return write_table(path, cols, force=force)
