"""Files larger than memory: numeric CSV columns read block by block, CSV output written block by block.

:class:`BlockReader` cuts the data lines of a CSV file into blocks at line ends, in read
buffers that are used again; :func:`parse_block` parses one block of a plain CSV file (one
header line, numbers in every cell, no quotes) with pyarrow, without the GIL;
:func:`numeric_blocks` is the two in a loop. Memory is a few blocks whatever the file's
length. :class:`NotPlain` is raised at the first thing the exact readers of
:mod:`palpate.io.table` would treat specially (an empty or non-numeric cell, a ragged
row, a blank line, a byte-order mark, other columns); the caller then uses the
whole-file reader, which names the line. :class:`CsvBlockWriter` writes one header and
then rows block after block, atomically: the same bytes as one :func:`write_table` call.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from .arrow import write_arrow_table
from .atomic import atomic_output

__all__ = ["NotPlain", "numeric_blocks", "plain_header", "raw_blocks", "BlockReader", "parse_block", "CsvBlockWriter",
           "BLOCK_BYTES"]

#: bytes of the file parsed per block (about 100,000 rows of a run file)
BLOCK_BYTES = 16 << 20


class NotPlain(Exception):
    """The file needs the whole-file reader (see :func:`numeric_blocks`)."""


def _header(path: Path) -> list[str]:
    with open(path, "rb") as f:
        first = f.readline()
    if first.startswith(b"\xef\xbb\xbf") or b'"' in first or not first.endswith(b"\n"):
        raise NotPlain("header")
    try:
        text = first.decode("utf-8").rstrip("\r\n")
    except UnicodeDecodeError:
        raise NotPlain("header encoding") from None
    return text.split(",")


def numeric_blocks(path: str | Path, names: Sequence[str], *,
                   block_bytes: int = BLOCK_BYTES) -> Iterator[dict[str, np.ndarray]]:
    """Blocks of the float64 columns ``names`` of a plain CSV file whose header is exactly
    ``names`` (in any order), in file order: dicts name -> (rows of the block,) array.

    Raises
    ------
    NotPlain
        As soon as the file is not plain (before or between blocks; a caller that wrote
        output from earlier blocks discards it).
    """
    header = plain_header(path, names)
    for chunk in raw_blocks(path, block_bytes=block_bytes):
        out = parse_block(chunk, header, names)
        if out[names[0]].size:
            yield out


def plain_header(path: str | Path, names: Sequence[str]) -> list[str]:
    """The header of a plain CSV file whose columns are exactly ``names`` (in any order);
    raises :class:`NotPlain` otherwise."""
    header = _header(Path(path))
    if sorted(header) != sorted(names) or len(set(header)) != len(header):
        raise NotPlain("columns")
    return header


def raw_blocks(path: str | Path, *, block_bytes: int = BLOCK_BYTES) -> Iterator[bytes]:
    """The blocks of :class:`BlockReader` as bytes (each a copy: for a caller that keeps them)."""
    with BlockReader(path, block_bytes=block_bytes) as reader:
        while (view := reader.read()) is not None:
            chunk = bytes(view)
            reader.release(view)
            yield chunk


class BlockReader:
    """The data lines of a CSV file (after its header line) in blocks of about
    ``block_bytes``, each cut at a line end (the last one given one), read into buffers that
    are used again once :meth:`release` gives them back: memory is the blocks not yet
    released whatever the file's length, and no block costs fresh pages (a first touch of
    8 MB costs more than reading it). Blocks are cut by hand and parsed one at a time
    (:func:`parse_block`): pyarrow's streaming reader reads ahead without bound while the
    consumer (the estimation) is slower.

    ``with BlockReader(path) as r: while (view := r.read()) is not None: …; r.release(view)``
    """

    #: spare room of a buffer for the part line carried over from the block before
    SPARE = 1 << 16

    def __init__(self, path: str | Path, *, block_bytes: int = BLOCK_BYTES):
        self.block_bytes = int(block_bytes)
        self._f = open(path, "rb")
        self._f.readline()
        self._rest = b""
        self._eof = False
        self._free: list[bytearray] = []

    def __enter__(self) -> BlockReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._f.close()
        self._free.clear()

    def _buffer(self, size: int) -> bytearray:
        for k, buf in enumerate(self._free):
            if len(buf) >= size:
                return self._free.pop(k)
        return bytearray(size + self.SPARE)

    def _fill(self, view: memoryview) -> int:
        got = 0
        while got < len(view):
            k = self._f.readinto(view[got:])
            if not k:
                break
            got += k
        return got

    def read(self) -> memoryview | None:
        """The next block (a view of one of the buffers), or None after the last."""
        while not self._eof:
            k = len(self._rest)
            # no bigger than what is left of the file (a block size past a small file's length
            # would cost its pages for nothing: bytearray zero-fills); at least a byte, to see
            # the end or lines written since
            left = os.fstat(self._f.fileno()).st_size - self._f.tell()
            need = k + max(1, min(self.block_bytes, left))
            buf = self._buffer(need + 1)
            buf[:k] = self._rest
            got = self._fill(memoryview(buf)[k:need])
            end = k + got
            if got == 0:
                self._eof = True
                self._rest = b""
                if end == 0:
                    self._free.append(buf)
                    return None
                if buf[end - 1] != 10:
                    buf[end] = 10  # the last line, given its end
                    end += 1
                return memoryview(buf)[:end]
            cut = buf.rfind(b"\n", 0, end) + 1
            if cut == 0:  # no line end yet: carry it all into a bigger block
                self._rest = bytes(buf[:end])
                self._free.append(buf)
                continue
            self._rest = bytes(buf[cut:end])
            return memoryview(buf)[:cut]
        return None

    def release(self, view: memoryview) -> None:
        """Give the buffer of a block from :meth:`read` back (the block is not used after)."""
        buf = view.obj
        view.release()
        if isinstance(buf, bytearray):
            self._free.append(buf)


def parse_block(chunk: bytes, header: Sequence[str], names: Sequence[str], *,
                threads: bool = True) -> dict[str, np.ndarray]:
    """The float64 columns ``names`` of a block of whole data lines (:func:`raw_blocks`) of
    a file with columns ``header``: name -> (rows,) array. pyarrow parses it without the
    GIL (``threads``: on its own thread pool too).

    Raises
    ------
    NotPlain
        A cell that is empty or not a number, a ragged row, a blank line.
    """
    import pyarrow as pa
    import pyarrow.csv as pcsv

    read = pcsv.ReadOptions(column_names=list(header), use_threads=threads)
    parse = pcsv.ParseOptions(newlines_in_values=False, ignore_empty_lines=False)
    convert = pcsv.ConvertOptions(column_types=dict.fromkeys(header, pa.float64()),
                                  strings_can_be_null=False, quoted_strings_can_be_null=False)
    try:
        table = pcsv.read_csv(pa.BufferReader(chunk), read_options=read, parse_options=parse,
                              convert_options=convert)
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError) as err:
        raise NotPlain(str(err)) from None
    out = {}
    for name in names:
        col = table.column(name)
        if col.null_count:
            raise NotPlain("empty cell")
        out[name] = np.asarray(col.to_numpy(), dtype=np.float64)
    return out


class CsvBlockWriter:
    """``with CsvBlockWriter(path, force=...) as w: w.write(columns)`` for each block: one
    header (the first block's names), then the rows; the file appears when the block ends
    without an error, never over an existing file unless ``force``."""

    def __init__(self, path: str | Path, *, force: bool = False):
        self.path = Path(path)
        self.force = force
        self.names: list[str] | None = None
        self.rows = 0
        self._stack = ExitStack()

    def __enter__(self) -> CsvBlockWriter:
        self._f = self._stack.enter_context(atomic_output(self.path, force=self.force, binary=True))
        return self

    def __exit__(self, *exc) -> bool:
        return self._stack.__exit__(*exc)

    def write(self, columns: dict[str, object]) -> None:
        """Rows of one block, name -> (n,) column, the same names in the same order each time."""
        names = list(columns)
        first = self.names is None
        if first:
            self.names = names
        elif names != self.names:
            raise ValueError(f"block columns {names} differ from the first block's {self.names}")
        write_arrow_table(self._f, columns, parquet=False, header=first)
        self.rows += len(columns[names[0]]) if names else 0
