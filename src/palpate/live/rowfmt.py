"""One row of a live estimate file as bytes, in compiled code (issue 20, item 5).

The floats are written by :func:`palpate.io.floatfmt.format_float` (the shortest digits that
read back to the same double, in the layout of the offline CSV writer), the integers and the
two latency columns [µs, one decimal] by the small kernels here. :func:`format_live_row`
writes the columns of :data:`palpate.live.pipeline.LIVE_COLUMNS` into a byte buffer the
caller keeps, so the loop makes no Python object per value (the f-string with ``!r`` it
replaces cost about 48 µs a row, a third of the loop).
"""

from __future__ import annotations

import numpy as np

from ..io._jit import kernel
from ..io.floatfmt import MAX_FLOAT_CHARS, format_float

__all__ = ["format_live_row", "ROW_CAPACITY", "name_bytes"]

#: bytes one row can take: 19 floats, 4 integers, 2 latencies, the status name (≤ 200) and commas
ROW_CAPACITY = 19 * MAX_FLOAT_CHARS + 4 * 21 + 2 * 24 + 200 + 32


def name_bytes(name: str) -> np.ndarray:
    """The status name as (k,) uint8 (ASCII; a comma or newline would break the row)."""
    b = name.encode("ascii", "replace")
    if b"," in b or b"\n" in b or len(b) > 200:
        raise ValueError(f"status name {name!r}: at most 200 characters, no comma or newline")
    return np.frombuffer(b, dtype=np.uint8).copy()


@kernel
def _float(x, scratch, buf, pos):
    scratch[0] = x
    pos = format_float(x, scratch.view(np.uint64)[0], buf, pos)
    buf[pos] = 44  # ,
    return pos + 1


@kernel
def _digits(v, buf, pos):
    """The decimal digits of the integer v ≥ 0 at ``pos``; returns the position after them."""
    n = 1
    w = v
    while w >= 10:
        w //= 10
        n += 1
    for k in range(n - 1, -1, -1):
        buf[pos + k] = 48 + v % 10
        v //= 10
    return pos + n


@kernel
def _int(v, buf, pos):
    if v < 0:
        buf[pos] = 45  # -
        pos += 1
        v = -v
    pos = _digits(v, buf, pos)
    buf[pos] = 44
    return pos + 1


@kernel
def _tenths(tenths, buf, pos):
    """The integer count of tenths as ``d.d`` (``12.3`` for 123, ``-0.5`` for -5), then a comma."""
    if tenths < 0:
        buf[pos] = 45
        pos += 1
        tenths = -tenths
    pos = _digits(tenths // 10, buf, pos)
    buf[pos] = 46  # .
    buf[pos + 1] = 48 + tenths % 10
    buf[pos + 2] = 44
    return pos + 3


@kernel
def _us_of_seconds(x, buf, pos):
    """``x`` [s] as microseconds with one decimal (rounded to the nearest 0.1 µs); nan, inf."""
    if x != x or np.isinf(x) or abs(x) > 1e9:
        scratch = np.empty(1)
        return _float(x * 1e6, scratch, buf, pos)
    return _tenths(np.int64(np.rint(x * 1e7)), buf, pos)


@kernel
def format_live_row(buf, t, contact, tip_wrench, code, name, sequence, latency_ns, flags, pressure_age,
                    pressures, base_wrench, scratch):
    """Write one live row into ``buf`` (uint8, at least :data:`ROW_CAPACITY`); returns its length.

    Parameters
    ----------
    t : sample time [s]; contact (3,) [m] and tip_wrench (6,) [N, N·m]: the estimate
    code : status code; name : its text as (k,) uint8 (:func:`name_bytes`)
    sequence : RDT sequence number; latency_ns : arrival → estimate ready [ns], written in
        µs with one decimal (rounded half up); flags : the row's flags
    pressure_age : age of the pressures [s], written in µs with one decimal
    pressures (3,) [Pa] and base_wrench (6,) [N, N·m]: the inputs as estimated
    scratch : (1,) float64 work space

    The columns are :data:`palpate.live.pipeline.LIVE_COLUMNS`, ending in a newline.
    """
    pos = _float(t, scratch, buf, 0)
    for k in range(3):
        pos = _float(contact[k], scratch, buf, pos)
    for k in range(6):
        pos = _float(tip_wrench[k], scratch, buf, pos)
    pos = _int(code, buf, pos)
    for k in range(name.shape[0]):
        buf[pos + k] = name[k]
    buf[pos + name.shape[0]] = 44
    pos += name.shape[0] + 1
    pos = _int(sequence, buf, pos)
    if latency_ns >= 0:
        pos = _tenths((latency_ns + 50) // 100, buf, pos)
    else:
        pos = _tenths(-((-latency_ns + 50) // 100), buf, pos)
    pos = _int(flags, buf, pos)
    pos = _us_of_seconds(pressure_age, buf, pos)
    for k in range(3):
        pos = _float(pressures[k], scratch, buf, pos)
    for k in range(6):
        pos = _float(base_wrench[k], scratch, buf, pos)
    buf[pos - 1] = 10  # the last comma becomes the newline
    return pos
