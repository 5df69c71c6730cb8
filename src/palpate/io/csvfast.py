"""CSV rows of numeric and label columns formatted in compiled code, byte for byte pyarrow's.

:func:`write_csv_rows` writes float64 columns (:mod:`palpate.io.floatfmt`: shortest
round-trip digits in pyarrow's layout), integer and bool columns (decimal) and string
columns with few distinct values (a status name, a copied label: written from their
dictionary, one Python string per distinct value), block by block, with no Python object
per row. It returns False, writing nothing, for what it does not do the same as pyarrow
(many distinct strings, strings that need quotes, nulls): the caller then uses pyarrow.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import kernel, nogil_kernel
from .floatfmt import MAX_FLOAT_CHARS, _n_digits, _put_digits, format_float
from .ordered_write import write_blocks_in_order

__all__ = ["write_csv_rows", "plan_rows", "write_plan", "format_rows", "Labels", "BLOCK_ROWS", "MIN_ROWS"]

#: rows formatted per block (the buffer is about BLOCK_ROWS * row width bytes)
BLOCK_ROWS = 65_536
#: fewer rows than this are left to pyarrow (palpate.io.arrow): there the compiled writer
#: saves milliseconds, and compiling it (first run, empty cache) would cost seconds
MIN_ROWS = 50_000
#: most distinct values of a string column written from its dictionary
MAX_LABELS = 4096
_FLOAT, _INT, _LABEL = 0, 1, 2
_STRUCTURAL = (",", '"', "\r", "\n")


class Labels(NamedTuple):
    """A string column given as its dictionary: row i is ``labels[codes[i]]`` (codes (N,)
    int64); written as pyarrow writes the strings (none may need quotes)."""

    codes: np.ndarray
    labels: list[str]


@kernel
def _format_int(v, buf, pos):
    if v < 0:
        buf[pos] = 45
        pos += 1
    u = np.uint64(-(v + 1)) + np.uint64(1) if v < 0 else np.uint64(v)
    return _put_digits(u, _n_digits(u), buf, pos, -1)


@nogil_kernel
def _format_rows(kinds, slots, F, FB, I, D, lab_bytes, lab_off, buf):
    """Rows of a block: column c is F[slots[c]] (float), I[slots[c]] (int) or the label
    D[slots[c]][row] of lab_bytes[lab_off[k]:lab_off[k+1]]; FB is F's bits (uint64 view).
    Returns the bytes written."""
    n = F.shape[1]
    ncol = kinds.shape[0]
    pos = 0
    for r in range(n):
        for c in range(ncol):
            if c > 0:
                buf[pos] = 44  # ,
                pos += 1
            kind = kinds[c]
            if kind == 0:
                pos = format_float(F[slots[c], r], FB[slots[c], r], buf, pos)
            elif kind == 1:
                pos = _format_int(I[slots[c], r], buf, pos)
            else:
                k = D[slots[c], r]
                for b in range(lab_off[k], lab_off[k + 1]):
                    buf[pos] = lab_bytes[b]
                    pos += 1
        buf[pos] = 10  # \n
        pos += 1
    return pos


def _labels(col):
    """(codes int64 (N,), labels list[str]) of a string column, or None."""
    import pyarrow as pa
    import pyarrow.compute as pc

    if isinstance(col, list | tuple):
        if not all(isinstance(v, str) for v in col):
            return None
        col = pa.array(col, type=pa.string())
    if not isinstance(col, pa.Array | pa.ChunkedArray):
        return None
    if not (pa.types.is_string(col.type) or pa.types.is_large_string(col.type)) or col.null_count:
        return None
    if isinstance(col, pa.ChunkedArray):
        col = col.combine_chunks()
    enc = pc.dictionary_encode(col)
    labels = enc.dictionary.to_pylist()
    if len(labels) > MAX_LABELS or any(ch in s for s in labels for ch in _STRUCTURAL):
        return None
    return np.asarray(enc.indices.to_numpy(zero_copy_only=False), dtype=np.int64), labels


def plan_rows(columns: list):
    """What :func:`write_plan` needs to write the rows of ``columns``, or None when this
    writer does not handle them (or there are no rows)."""
    kinds, slots, floats, ints, codes = [], [], [], [], []
    lab_bytes = bytearray()
    lab_off = [0]
    width = 0
    for col in columns:
        if isinstance(col, np.ndarray) and col.ndim == 1 and col.dtype.kind in "fiub":
            if col.dtype.kind == "f":
                kinds.append(_FLOAT)
                slots.append(len(floats))
                floats.append(col)
                width += MAX_FLOAT_CHARS
            else:  # as pyarrow is given them (palpate.io.arrow): int64
                kinds.append(_INT)
                slots.append(len(ints))
                ints.append(col.astype(np.int64, copy=False))
                width += 20
            continue
        if isinstance(col, Labels):
            if any(ch in s for s in col.labels for ch in _STRUCTURAL):
                return None
            lab = np.asarray(col.codes, dtype=np.int64).reshape(-1), list(col.labels)
            if lab[0].size and not (0 <= lab[0].min() and lab[0].max() < len(lab[1])):
                raise ValueError(f"label codes outside 0..{len(lab[1]) - 1}")
        else:
            lab = _labels(col)
        if lab is None:
            return None
        c, labels = lab
        enc = [s.encode("utf-8") for s in labels]
        kinds.append(_LABEL)
        slots.append(len(codes))
        codes.append(c + (len(lab_off) - 1))
        for b in enc:
            lab_bytes += b
            lab_off.append(len(lab_bytes))
        width += max((len(b) for b in enc), default=0)
    lengths = [len(c.codes) if isinstance(c, Labels) else len(c) for c in columns]
    n = lengths[0] if lengths else 0
    if n == 0 or any(k != n for k in lengths):
        return None
    return n, width, kinds, slots, floats, ints, codes, lab_bytes, lab_off


def write_plan(f, plan) -> None:
    """The rows of a :func:`plan_rows` plan to the binary file ``f``: blocks of BLOCK_ROWS
    formatted on all cores (the kernel runs without the GIL), written in order."""
    import os

    n = plan[0]
    starts = range(0, n, BLOCK_ROWS)
    write_blocks_in_order(f, lambda lo: format_rows(plan, lo, min(n, lo + BLOCK_ROWS)), starts,
                          min(os.cpu_count() or 1, len(starts)))


def format_rows(plan, lo: int, hi: int) -> memoryview:
    """Rows ``lo:hi`` of a :func:`plan_rows` plan as CSV bytes (no header), formatted in
    compiled code without the GIL: threads may format disjoint ranges at once, and the
    ranges written in order are :func:`write_plan`'s bytes."""
    n, width, kinds, slots, floats, ints, codes, lab_bytes, lab_off = plan
    kinds_a = np.array(kinds, dtype=np.int64)
    slots_a = np.array(slots, dtype=np.int64)
    lab_b = np.frombuffer(bytes(lab_bytes) or b"\0", dtype=np.uint8)
    lab_o = np.array(lab_off, dtype=np.int64)
    F = _block(floats, lo, hi, np.float64)
    buf = np.empty((hi - lo) * (width + len(kinds)), dtype=np.uint8)
    nb = _format_rows(kinds_a, slots_a, F, F.view(np.uint64), _block(ints, lo, hi, np.int64),
                      _block(codes, lo, hi, np.int64), lab_b, lab_o, buf)
    return memoryview(buf)[:nb]


def write_csv_rows(f, columns: list) -> bool:
    """Write the rows (no header) of equal-length ``columns`` to the binary file ``f``, as
    pyarrow's CSV writer would; False (nothing written) for columns it does not handle."""
    plan = plan_rows(columns)
    if plan is None:
        return False
    write_plan(f, plan)
    return True


def _block(cols, lo, hi, dtype):
    if not cols:
        return np.empty((0, hi - lo), dtype=dtype)
    out = np.empty((len(cols), hi - lo), dtype=dtype)
    for k, c in enumerate(cols):
        out[k] = c[lo:hi]
    return out
