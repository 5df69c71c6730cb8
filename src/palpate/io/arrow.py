"""The pyarrow backend of the table files: fast CSV parse and write, and Parquet.

Readers here never produce the user-facing error messages themselves: when pyarrow
cannot parse a CSV file (a ragged row, a bad encoding, a duplicate name) or cannot
convert a column to numbers (an empty or non-numeric cell), the caller falls back to
the exact, line-numbered reader of the table module, which names file, line, data row
and column. Numbers that pyarrow does convert are those Python's ``float`` reads
(both round correctly), so the fast path gives the same values.

Floats are written as the shortest text that reads back to the same double (pyarrow's
formatting, e.g. ``1`` for 1.0 and ``1.5e-7``), so a write/read round trip is exact.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

__all__ = ["is_parquet", "ArrowColumns", "fast_csv", "read_parquet", "to_float",
           "labels_column", "write_arrow_table", "csv_header"]

_STRUCTURAL = r'[,"\r\n]'
#: rows per block of a CSV written on several threads (each block formatted apart, in order)
CSV_BLOCK_ROWS = 65_536


class ArrowColumns(Mapping):
    """Columns of a pyarrow table as a read-only mapping name -> tuple of cell strings.

    The strings are made only for the columns asked for (most callers only want numbers:
    :meth:`floats` converts in C without them).
    """

    def __init__(self, table):
        self.table = table
        self._names = list(table.column_names)
        self._text: dict[str, tuple[str, ...]] = {}
        self._float: dict[str, np.ndarray | None] = {}

    def __getitem__(self, name: str) -> tuple[str, ...]:
        if name not in self._text:
            if name not in self._names:
                raise KeyError(name)
            col = self.table.column(name)
            import pyarrow as pa

            if pa.types.is_string(col.type) or pa.types.is_large_string(col.type):
                self._text[name] = tuple(col.to_pylist())
            elif pa.types.is_floating(col.type):
                self._text[name] = tuple(repr(v) if v is not None else "" for v in col.to_pylist())
            else:
                self._text[name] = tuple("" if v is None else str(v) for v in col.to_pylist())
        return self._text[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def non_numeric_type(self, name: str) -> str | None:
        """The column's type if it can hold no number (bool, timestamp, list …), else None.

        Text columns are parsed cell by cell; a boolean column would cast silently to
        0 and 1, so it is named here instead."""
        import pyarrow as pa

        typ = self.table.column(name).type
        t = pa.types
        if (t.is_integer(typ) or t.is_floating(typ) or t.is_decimal(typ) or t.is_string(typ)
                or t.is_large_string(typ) or t.is_null(typ)):
            return None
        return str(typ)

    def floats(self, name: str) -> np.ndarray | None:
        """The column as float64, or None if a cell is empty or not a number (or the column's
        type holds no numbers: a boolean is not read as 0 / 1)."""
        if name not in self._float:
            self._float[name] = (None if self.non_numeric_type(name) is not None
                                 else to_float(self.table.column(name)))
        return self._float[name]


def fast_csv(path: Path) -> tuple[list[str], ArrowColumns] | None:
    """Header (names stripped) and string columns of a plain CSV file, read by pyarrow, or
    None when the file needs the exact reader: a blank or all-empty row, a ragged row, a
    header problem, quoted newlines, bytes that are not UTF-8. The header is line 1 and
    data row k is line k + 1."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    try:
        data = path.read_bytes()
    except OSError:
        return None
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    nl = data.find(b"\n")
    first = data[: nl if nl >= 0 else len(data)]
    if not first.strip():
        return None
    try:
        names = next(csv.reader([first.decode("utf-8").rstrip("\r")]))
    except (UnicodeDecodeError, csv.Error, StopIteration):
        return None
    stripped = [n.strip() for n in names]
    if len(set(stripped)) != len(stripped) or len(stripped) < 2:
        return None
    try:
        table = pcsv.read_csv(
            pa.BufferReader(data),
            read_options=pcsv.ReadOptions(column_names=stripped, skip_rows=1),
            parse_options=pcsv.ParseOptions(newlines_in_values=False, ignore_empty_lines=False),
            convert_options=pcsv.ConvertOptions(column_types=dict.fromkeys(stripped, pa.string()),
                                                strings_can_be_null=False, quoted_strings_can_be_null=False))
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError):
        return None
    if _has_blank_row(table):
        return None
    return stripped, ArrowColumns(table)


def _has_blank_row(table) -> bool:
    """A blank line or a row of empty cells (pyarrow keeps both as rows of "")."""
    import pyarrow.compute as pc

    if table.num_rows == 0:
        return False
    first = pc.equal(pc.utf8_trim_whitespace(table.column(0)), "")
    if not pc.any(first).as_py():
        return False
    rows = np.flatnonzero(first.to_numpy(zero_copy_only=False))
    cols = [table.column(k) for k in range(1, table.num_columns)]
    return any(all(not c[int(i)].as_py().strip() for c in cols) for i in rows)


def is_parquet(path: str | Path) -> bool:
    """True for a ``.parquet`` / ``.pq`` file name (the format is chosen by the extension)."""
    return Path(path).suffix.lower() in (".parquet", ".pq")


def read_parquet(path: Path):
    """A Parquet file as a ``pyarrow.Table``; raises ``OSError``/``ArrowInvalid`` if unreadable."""
    import pyarrow.parquet as pq

    return pq.read_table(path)


def to_float(column) -> np.ndarray | None:
    """A pyarrow column (string or numeric) as float64, or None if any cell does not convert."""
    import pyarrow as pa
    import pyarrow.compute as pc

    try:
        if column.null_count:
            return None
        out = pc.cast(column, pa.float64())
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError):
        return None
    return np.asarray(out.to_numpy(zero_copy_only=False), dtype=np.float64)


def labels_column(codes: np.ndarray, labels: Mapping[int, str]):
    """A string column ``labels[codes[i]]``, built in C (a dictionary array cast to strings):
    one Python string per distinct code, not one per row."""
    import pyarrow as pa

    codes = np.asarray(codes).reshape(-1).astype(np.int64, copy=False)
    keys = np.array(sorted(labels), dtype=np.int64)
    index = np.searchsorted(keys, codes)
    if codes.size and (index.max() >= keys.size or np.any(keys[np.minimum(index, keys.size - 1)] != codes)):
        missing = sorted(set(np.unique(codes).tolist()) - set(keys.tolist()))
        raise ValueError(f"no label for code(s) {missing[:5]}")
    names = pa.array([labels[int(k)] for k in keys], type=pa.string())
    return pa.DictionaryArray.from_arrays(pa.array(index.astype(np.int32)), names).cast(pa.string())


def _arrow_column(name: str, values):
    import pyarrow as pa

    if isinstance(values, np.ndarray):
        if values.ndim != 1:
            raise ValueError(f"column {name!r}: expected a 1-D array, got shape {values.shape}")
        if values.dtype.kind == "f":
            return pa.array(values.astype(np.float64, copy=False))
        if values.dtype.kind in "iu":
            return pa.array(values.astype(np.int64, copy=False))
        if values.dtype.kind == "b":
            return pa.array(values.astype(np.int64))
        return pa.array([str(v) for v in values.tolist()], type=pa.string())
    if isinstance(values, pa.ChunkedArray | pa.Array):
        return values
    return pa.array([v if isinstance(v, str) else str(v) for v in values], type=pa.string())


def _check_lengths(names, arrays) -> None:
    lengths = {len(a) for a in arrays}
    if len(lengths) > 1:
        sizes = ", ".join(f"{n}: {len(a)}" for n, a in zip(names, arrays))
        raise ValueError(f"columns have different lengths ({sizes})")


def _write_csv_compiled(f, header: bytes, arrays) -> bool:
    """Header and rows through the compiled formatter (:mod:`palpate.io.csvfast`, the same
    bytes), or False with nothing written when it does not handle the columns."""
    from .csvfast import MIN_ROWS, plan_rows, write_plan

    if not arrays or len(arrays[0]) < MIN_ROWS:
        return False
    plan = plan_rows(arrays)
    if plan is None:
        return False
    f.write(header)
    write_plan(f, plan)
    return True


def csv_header(names) -> bytes:
    """The header line of a CSV file with columns ``names``, as the writers here write it."""
    head = io.StringIO()
    csv.writer(head, lineterminator="\n").writerow(list(names))
    return head.getvalue().encode("utf-8")


def write_arrow_table(f, columns: Mapping[str, object], *, parquet: bool, header: bool = True) -> None:
    """Write named columns (numpy arrays, pyarrow arrays or sequences of str) to the binary
    file ``f`` as CSV (header row unless ``header`` is false, shortest round-trip floats)
    or Parquet. CSV rows written block by block with ``header=False`` after one header are
    the bytes of one call."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pcsv

    names = list(columns)
    if not parquet:
        _check_lengths(names, [columns[n] for n in names])
        if _write_csv_compiled(f, csv_header(names) if header else b"", [columns[n] for n in names]):
            return
    arrays = [_arrow_column(n, columns[n]) for n in names]
    _check_lengths(names, arrays)
    table = pa.table(dict(zip(names, arrays)))
    if parquet:
        import pyarrow.parquet as pq

        pq.write_table(table, f)
        return
    if header:
        f.write(csv_header(names))
    if table.num_rows == 0:
        return
    needs_quotes = any(pa.types.is_string(a.type) and pc.any(pc.match_substring_regex(a, _STRUCTURAL)).as_py()
                       for a in table.columns)
    options = pcsv.WriteOptions(include_header=False, quoting_style="needed" if needs_quotes else "none")
    _write_csv_blocks(table, f, options)


def _write_csv_blocks(table, f, options) -> None:
    """CSV rows of ``table`` to ``f``. Formatting floats is most of the time and pyarrow
    does it on one thread: large tables are cut into blocks formatted on all cores
    (pyarrow releases the GIL) and written in order, the same bytes as one call."""
    import os

    import pyarrow as pa
    import pyarrow.csv as pcsv

    n = table.num_rows
    threads = min(os.cpu_count() or 1, -(-n // CSV_BLOCK_ROWS))
    if threads < 2:
        pcsv.write_csv(table, f, options)
        return
    from .ordered_write import write_blocks_in_order

    def block(start: int):
        sink = pa.BufferOutputStream()
        pcsv.write_csv(table.slice(start, CSV_BLOCK_ROWS), sink, options)
        return sink.getvalue()

    write_blocks_in_order(f, block, range(0, n, CSV_BLOCK_ROWS), threads)
