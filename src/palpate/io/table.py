"""The one table reader and writer: CSV files with a header row, for every file format.

:func:`read_table` reads strings (the run and estimate readers check every cell and
report row, line and column; the run reader's ``skip_bad_rows`` marks bad rows instead,
which the imaging uses); :func:`write_table` writes named columns atomically. Rows
whose cells are all empty (spreadsheets add them, e.g. ``,,,,,,``) are skipped with a
note.
"""

from __future__ import annotations

import csv
import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .arrow import ArrowColumns, fast_csv, is_parquet, read_parquet, write_arrow_table
from .atomic import atomic_output
from .errors import RowProblem, RunFileError

__all__ = ["RawTable", "read_table", "read_raw_table", "check_input_file", "parse_numeric", "write_table"]


@dataclass
class RawTable:
    """A CSV file as strings: header, one tuple of cells per column, and line numbers.

    ``columns[name]`` holds one string per data row (rows shorter than the header are
    padded with ``""`` and listed in ``ragged``).
    """

    path: Path | None
    header: list[str]
    header_line: int
    columns: dict[str, tuple[str, ...]]
    lines: np.ndarray  # (N,) int, 1-based line number of each data row
    ragged: list[RowProblem]
    notes: list[str] = field(default_factory=list)  # e.g. empty rows skipped

    @property
    def n_rows(self) -> int:
        return len(self.lines)

    def source(self) -> str:
        return str(self.path) if self.path is not None else "<text>"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


_SEPARATORS = {";": "semicolon", "\t": "tab", "|": "pipe"}


def read_table(path: str | Path, *, what: str = "CSV file",
               expected: Sequence[str] | None = None) -> RawTable:
    """Read a CSV file with a header row into strings, without interpreting the cells.

    Blank lines, and rows whose cells are all empty, are skipped (the latter with a note
    in ``notes``). A UTF-8 byte-order mark is ignored.

    Parameters
    ----------
    path : the file
    what : what to call it in messages ("run file")
    expected : the columns the caller needs, named when the header row is missing

    Raises
    ------
    RunFileError
        Missing or unreadable file, no header (the first line holds numbers, or the file
        uses another separator than ``,``), duplicate column names.
    """
    return read_raw_table(path, what=what, expected=expected)


def check_input_file(path: str | Path, what: str = "CSV file") -> Path:
    """Fail at once if an input file is missing or a directory: a command calls this before
    it loads the compiled kernels, so a typo is reported in a fraction of a second.

    Raises
    ------
    RunFileError
        ``path`` does not exist or is a directory; the message names it and ``what``.
    """
    p = Path(path)
    if not p.exists():
        raise RunFileError(f"{p}: {what} not found", p)
    if p.is_dir():
        raise RunFileError(f"{p}: is a directory, expected a {what}", p)
    return p


def read_raw_table(path: str | Path, *, what: str = "CSV file",
                   expected: Sequence[str] | None = None) -> RawTable:
    """:func:`read_table` (the older name)."""
    p = check_input_file(path, what)
    if is_parquet(p):
        return _parquet_table(p, what)
    # pyarrow parses plain files in C; anything unusual (blank or empty rows, ragged
    # rows, header trouble) takes the exact reader below, which names lines and rows
    fast = fast_csv(p)
    if fast is not None and not all(_is_number(c) for c in fast[0] if c):
        header, cols = fast
        return RawTable(path=p, header=header, header_line=1, columns=cols,
                        lines=np.arange(2, cols.table.num_rows + 2, dtype=np.int64), ragged=[])
    try:
        with open(p, newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f)
            header: list[str] | None = None
            header_line = 0
            rows: list[list[str]] = []
            lines: list[int] = []
            empty: list[int] = []
            for rec in reader:
                if not rec or (len(rec) == 1 and not rec[0].strip()):
                    continue  # blank line
                if header is not None and not "".join(rec).strip():
                    empty.append(reader.line_num)  # a spreadsheet's ",,,,,," row
                    continue
                if header is None:
                    header = [c.strip() for c in rec]
                    header_line = reader.line_num
                    continue
                rows.append(rec)
                lines.append(reader.line_num)
    except UnicodeDecodeError as err:
        raise RunFileError(f"{p}: not a UTF-8 text file ({err.reason} at byte {err.start})", p) from None
    except csv.Error as err:
        raise RunFileError(f"{p}: not a valid CSV file: {err}", p) from None
    except OSError as err:
        raise RunFileError(f"{p}: cannot read {what}: {err.strerror}", p) from None

    if header is None:
        raise RunFileError(f"{p}: empty file, expected a header row with column names", p)
    want = (f"expected a header with {', '.join(expected)}" if expected
            else "expected a header row with column names")
    if all(_is_number(c) for c in header if c) and any(header):
        raise RunFileError(f"{p}: no header row: the first line (line {header_line}) holds "
                           f"numbers; {want}", p)
    if len(header) == 1:
        for sep, name in _SEPARATORS.items():
            if sep in header[0]:
                raise RunFileError(
                    f"{p}: header (line {header_line}) is one field, {header[0]!r}: the file "
                    f"looks {name}-separated; palpate reads comma-separated CSV (save or "
                    f"export it with ',' as the separator)", p)
    notes = []
    if empty:
        where = (f"line {empty[0]}" if len(empty) == 1
                 else f"lines {empty[0]}-{empty[-1]}" if empty[-1] - empty[0] == len(empty) - 1
                 else f"lines {', '.join(map(str, empty[:5]))}{', ...' if len(empty) > 5 else ''}")
        notes.append(f"{p}: skipped {len(empty)} row(s) whose cells are all empty ({where})")
    seen: dict[str, int] = {}
    for i, name in enumerate(header):
        if name in seen:
            raise RunFileError(
                f"{p}: header (line {header_line}): column {name!r} appears twice "
                f"(fields {seen[name] + 1} and {i + 1})", p)
        seen[name] = i

    ncol = len(header)
    ragged: list[RowProblem] = []
    for k, rec in enumerate(rows):
        if len(rec) != ncol:
            if len(rec) < ncol:
                col = header[len(rec)]
                msg = (f"row has {len(rec)} fields but the header has {ncol}; "
                       f"expected a value for {col!r} and the columns after it")
            else:
                col = None
                msg = f"row has {len(rec)} fields but the header has only {ncol}"
            ragged.append(RowProblem(lines[k], k + 1, col, msg))
            rows[k] = (rec + [""] * ncol)[:ncol]
    if rows:
        cols = list(zip(*rows))
    else:
        cols = [() for _ in header]
    return RawTable(
        path=p,
        header=header,
        header_line=header_line,
        columns=dict(zip(header, cols)),
        lines=np.asarray(lines, dtype=np.int64),
        ragged=ragged,
        notes=notes,
    )


def _parquet_table(p: Path, what: str) -> RawTable:
    """A Parquet file as a table; "line" in messages is the data row + 1, as in the CSV."""
    try:
        table = read_parquet(p)
    except Exception as err:  # noqa: BLE001 - pyarrow raises several kinds for a bad file
        raise RunFileError(f"{p}: not a readable Parquet {what} ({type(err).__name__}: {err})", p) from None
    header = [str(n) for n in table.column_names]
    if len(set(header)) != len(header):
        dup = next(n for n in header if header.count(n) > 1)
        raise RunFileError(f"{p}: column {dup!r} appears twice", p)
    return RawTable(path=p, header=header, header_line=1, columns=ArrowColumns(table),
                    lines=np.arange(2, table.num_rows + 2, dtype=np.int64), ragged=[])


def missing_column_message(table: RawTable, name: str, expected: Sequence[str]) -> str:
    """Message for a required column that the header lacks, with a close-match hint."""
    hint = ""
    close = difflib.get_close_matches(name, table.header, n=1, cutoff=0.6)
    lowered = {h.lower(): h for h in table.header}
    if name.lower() in lowered:
        hint = f" (found {lowered[name.lower()]!r}; names are case-sensitive)"
    elif close:
        hint = f" (did you mean {close[0]!r}?)"
    return (
        f"{table.source()}: header (line {table.header_line}): missing required column "
        f"{name!r}{hint}; expected columns {', '.join(expected)}; "
        f"found {', '.join(repr(h) for h in table.header)}"
    )


def parse_numeric(table: RawTable, name: str, *, check: np.ndarray | None = None,
                  finite: bool = True, integer: bool = False,
                  problems: list[RowProblem] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Convert one column to float, recording every bad cell.

    Parameters
    ----------
    table, name
        The table and the column.
    check
        (N,) bool, rows to validate; others are converted where possible and never
        reported (``None``: all rows).
    finite
        Report NaN and ±inf as bad.
    integer
        Report values that are not whole numbers as bad.
    problems
        List to append :class:`RowProblem` entries to.

    Returns
    -------
    values : (N,) float
        NaN where a cell could not be read.
    bad : (N,) bool
        Rows where this column was bad (only among ``check``).
    """
    cols = table.columns
    if isinstance(cols, ArrowColumns) and (typ := cols.non_numeric_type(name)) is not None:
        raise RunFileError(f"{table.source()}: column {name!r} is of type {typ}; expected numbers "
                           "(a float or integer column)", table.path)
    fast = cols.floats(name) if isinstance(cols, ArrowColumns) else None
    cells = None if fast is not None else cols[name]
    n = len(fast) if fast is not None else len(cells)
    bad = np.zeros(n, dtype=bool)
    try:
        # pyarrow or numpy parse the whole column in C; only fall back to a Python loop
        # to locate the offending cell(s). (A copy: callers write NaN into bad rows.)
        values = np.array(fast if fast is not None else cells, dtype=float) if n else np.zeros(0)
    except ValueError:
        values = np.empty(n)
        for i, c in enumerate(cells):
            try:
                values[i] = float(c)
            except ValueError:
                values[i] = np.nan
                bad[i] = True
    unreadable = bad.copy()
    if finite:
        bad |= ~np.isfinite(values)
    if integer:
        with np.errstate(invalid="ignore"):
            bad |= np.isfinite(values) & (values != np.round(values))
    if check is not None:
        bad &= check
    if problems is not None and bad.any():
        if cells is None:
            cells = cols[name]
        for i in np.flatnonzero(bad):
            cell = cells[i]
            if unreadable[i]:
                what = "an integer" if integer else "a number"
                msg = (f"expected {what}, got an empty cell" if not cell.strip()
                       else f"expected {what}, got {cell!r}")
            elif not np.isfinite(values[i]):
                msg = f"expected a finite number, got {cell.strip()!r}"
            else:
                msg = f"expected an integer, got {cell.strip()!r}"
            problems.append(RowProblem(int(table.lines[i]), int(i) + 1, name, msg))
    return values, bad


def write_table(path: str | Path, columns: Mapping[str, object], *, force: bool = False) -> Path:
    """Write named columns of equal length as a CSV (or, for ``.parquet``, Parquet) file, atomically.

    Parameters
    ----------
    path
        Output file.
    columns
        Name -> 1-D numpy array (floats written with full precision) or a sequence of
        strings (written untouched). Column order is kept.
    force
        Replace an existing file.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.
    ValueError
        Columns of different lengths.
    """
    columns = {name: col if hasattr(col, "__len__") else list(col) for name, col in columns.items()}
    n = None
    for name, col in columns.items():
        if isinstance(col, np.ndarray) and col.ndim != 1:
            raise ValueError(f"column {name!r}: expected a 1-D array, got shape {col.shape}")
        if n is None:
            n = len(col)
        elif len(col) != n:
            raise ValueError(f"column {name!r} has {len(col)} values, expected {n}")
    # pyarrow formats floats as the shortest text that reads back exactly (e.g. 1 for 1.0)
    with atomic_output(path, force=force, binary=True) as f:
        write_arrow_table(f, columns, parquet=is_parquet(path))
    return Path(path)
