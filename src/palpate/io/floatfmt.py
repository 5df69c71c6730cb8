"""Floats to CSV text in compiled code: the shortest digits that read back to the same double.

The digits are Ryu's (Adams 2018, "Ryū: fast float-to-string conversion", PLDI; the
algorithm of ``d2s.c`` of github.com/ulfjack/ryu, with its 128-bit tables computed here from
Python integers). The layout is pyarrow's (double-conversion's shortest mode as Arrow
configures it): plain decimal for decimal exponents -6 … 9 (``1``, ``0.000001``,
``1234567890``), otherwise ``d.ddde±x`` (``1e+10``, ``1.5e-7``); ``-0``, ``nan``, ``inf``,
``-inf``. So a file written here is byte for byte the one pyarrow writes, several times
faster and without one Python object per value (benchmarks/bench_csv_format.py).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from ._jit import kernel

__all__ = ["format_float", "format_floats", "MAX_FLOAT_CHARS"]

#: the longest text of one double: "-0.0000012345678901234567" (17 digits at exponent -6)
MAX_FLOAT_CHARS = 25

_POW5_INV_BITCOUNT = 125
_POW5_BITCOUNT = 125


def _tables():
    inv = np.empty((342, 2), dtype=np.uint64)
    for q in range(342):
        p5 = 5**q
        j = p5.bit_length() - 1 + _POW5_INV_BITCOUNT
        v = (1 << j) // p5 + 1
        inv[q, 0] = v & (2**64 - 1)
        inv[q, 1] = v >> 64
    split = np.empty((326, 2), dtype=np.uint64)
    for i in range(326):
        p5 = 5**i
        shift = p5.bit_length() - _POW5_BITCOUNT
        v = p5 >> shift if shift >= 0 else p5 << -shift
        split[i, 0] = v & (2**64 - 1)
        split[i, 1] = v >> 64
    return inv, split


POW5_INV_SPLIT, POW5_SPLIT = _tables()


@intrinsic
def _mul_shift64(typingctx, m, mul_lo, mul_hi, j):
    """((m * mul) >> j) for the 128-bit ``mul = mul_hi 2^64 + mul_lo`` and 64 <= j < 128
    (Ryu's mulShift64), in LLVM's 128-bit integers: the CPU's 64x64 -> 128 multiply."""
    sig = types.uint64(types.uint64, types.uint64, types.uint64, types.int64)

    def codegen(context, builder, signature, args):
        i128 = ir.IntType(128)
        m_, lo_, hi_, j_ = (builder.zext(a, i128) for a in args)
        b0 = builder.mul(m_, lo_)
        b2 = builder.mul(m_, hi_)
        s = builder.add(builder.lshr(b0, ir.Constant(i128, 64)), b2)
        return builder.trunc(builder.lshr(s, builder.sub(j_, ir.Constant(i128, 64))), ir.IntType(64))

    return sig, codegen


@kernel
def _pow5bits(e):
    return ((e * 1217359) >> 19) + 1


@kernel
def _pow5_factor(v):
    n = 0
    five = np.uint64(5)
    while v % five == np.uint64(0):
        v = v // five
        n += 1
    return n


@kernel
def _d2d(mant, expo):
    """Ryu: (digits, decimal exponent) of the shortest text of the double with IEEE
    mantissa bits ``mant`` and biased exponent ``expo`` (finite, positive)."""
    one = np.uint64(1)
    ten = np.uint64(10)
    if expo == 0:
        e2 = 1 - 1023 - 52 - 2
        m2 = mant
    else:
        e2 = expo - 1023 - 52 - 2
        m2 = (one << np.uint64(52)) | mant
    even = (m2 & one) == np.uint64(0)
    accept = even
    mv = np.uint64(4) * m2
    mm_shift = np.uint64(1) if (mant != np.uint64(0) or expo <= 1) else np.uint64(0)
    vm_tz = False
    vr_tz = False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)
        e10 = q
        k = _POW5_INV_BITCOUNT + _pow5bits(q) - 1
        i = -e2 + q + k
        lo = POW5_INV_SPLIT[q, 0]
        hi = POW5_INV_SPLIT[q, 1]
        vr = _mul_shift64(mv, lo, hi, i)
        vp = _mul_shift64(mv + np.uint64(2), lo, hi, i)
        vm = _mul_shift64(mv - one - mm_shift, lo, hi, i)
        if q <= 21:
            if mv % np.uint64(5) == np.uint64(0):
                vr_tz = _pow5_factor(mv) >= q
            elif accept:
                vm_tz = _pow5_factor(mv - one - mm_shift) >= q
            else:
                vp -= np.uint64(1 if _pow5_factor(mv + np.uint64(2)) >= q else 0)
    else:
        q = ((-e2 * 732923) >> 20) - (1 if -e2 > 1 else 0)
        e10 = q + e2
        i = -e2 - q
        k = _pow5bits(i) - _POW5_BITCOUNT
        j = q - k
        lo = POW5_SPLIT[i, 0]
        hi = POW5_SPLIT[i, 1]
        vr = _mul_shift64(mv, lo, hi, j)
        vp = _mul_shift64(mv + np.uint64(2), lo, hi, j)
        vm = _mul_shift64(mv - one - mm_shift, lo, hi, j)
        if q <= 1:
            vr_tz = True
            if accept:
                vm_tz = mm_shift == one
            else:
                vp -= one
        elif q < 63:
            vr_tz = (mv & ((one << np.uint64(q)) - one)) == np.uint64(0)
    removed = 0
    last = np.uint64(0)
    if vm_tz or vr_tz:
        while vp // ten > vm // ten:
            vm_tz = vm_tz and vm % ten == np.uint64(0)
            vr_tz = vr_tz and last == np.uint64(0)
            last = vr % ten
            vr = vr // ten
            vp = vp // ten
            vm = vm // ten
            removed += 1
        if vm_tz:
            while vm % ten == np.uint64(0):
                vr_tz = vr_tz and last == np.uint64(0)
                last = vr % ten
                vr = vr // ten
                vp = vp // ten
                vm = vm // ten
                removed += 1
        if vr_tz and last == np.uint64(5) and vr % np.uint64(2) == np.uint64(0):
            last = np.uint64(4)  # round to even
        up = (vr == vm and (not accept or not vm_tz)) or last >= np.uint64(5)
        out = vr + np.uint64(1 if up else 0)
    else:
        up = False
        hundred = np.uint64(100)
        if vp // hundred > vm // hundred:
            up = vr % hundred >= np.uint64(50)
            vr = vr // hundred
            vp = vp // hundred
            vm = vm // hundred
            removed += 2
        while vp // ten > vm // ten:
            up = vr % ten >= np.uint64(5)
            vr = vr // ten
            vp = vp // ten
            vm = vm // ten
            removed += 1
        out = vr + np.uint64(1 if (vr == vm or up) else 0)
    return out, e10 + removed


@kernel
def _n_digits(v):
    n = 1
    p = np.uint64(10)
    while n < 20 and v >= p:
        n += 1
        if n == 20:
            break
        p = p * np.uint64(10)
    return n


@kernel
def _put_digits(v, n, buf, pos, dot):
    """The n decimal digits of v at ``pos``, a '.' after the digit of index ``dot`` (-1: none)."""
    ten = np.uint64(10)
    for k in range(n - 1, -1, -1):
        buf[pos + k + (1 if 0 <= dot < k else 0)] = np.uint8(48 + np.int64(v % ten))
        v = v // ten
    if 0 <= dot < n - 1:
        buf[pos + dot + 1] = 46  # .
        return pos + n + 1
    return pos + n


@kernel
def format_float(x, bits, buf, pos):
    """Write the text of ``x`` (its IEEE bits ``bits``, uint64) into the uint8 array ``buf``
    at ``pos`` (room for MAX_FLOAT_CHARS); returns the position after it."""
    if x != x:
        buf[pos] = 110  # n
        buf[pos + 1] = 97  # a
        buf[pos + 2] = 110
        return pos + 3
    if (bits >> np.uint64(63)) != np.uint64(0):
        buf[pos] = 45  # -
        pos += 1
    if np.isinf(x):
        buf[pos] = 105  # i
        buf[pos + 1] = 110  # n
        buf[pos + 2] = 102  # f
        return pos + 3
    mant = bits & ((np.uint64(1) << np.uint64(52)) - np.uint64(1))
    expo = np.int64((bits >> np.uint64(52)) & np.uint64(0x7FF))
    if expo == 0 and mant == np.uint64(0):
        buf[pos] = 48
        return pos + 1
    digits, e10 = _d2d(mant, expo)
    n = _n_digits(digits)
    sci = e10 + n - 1  # decimal exponent of the first digit
    if 0 <= sci < 10:
        if n > sci:
            return _put_digits(digits, n, buf, pos, sci)
        pos = _put_digits(digits, n, buf, pos, -1)
        for _ in range(sci + 1 - n):
            buf[pos] = 48
            pos += 1
        return pos
    if -6 <= sci < 0:
        buf[pos] = 48
        buf[pos + 1] = 46
        pos += 2
        for _ in range(-sci - 1):
            buf[pos] = 48
            pos += 1
        return _put_digits(digits, n, buf, pos, -1)
    pos = _put_digits(digits, n, buf, pos, 0)
    buf[pos] = 101  # e
    buf[pos + 1] = 43 if sci > 0 else 45  # + or -
    pos += 2
    a = sci if sci > 0 else -sci
    if a >= 100:
        buf[pos] = 48 + a // 100
        pos += 1
    if a >= 10:
        buf[pos] = 48 + (a // 10) % 10
        pos += 1
    buf[pos] = 48 + a % 10
    return pos + 1


@kernel
def _format_column(x, bits, buf, ends):
    pos = 0
    for i in range(x.shape[0]):
        pos = format_float(x[i], bits[i], buf, pos)
        ends[i] = pos


def format_floats(x) -> list[str]:
    """The texts of the floats ``x`` (N,), as a list of str (for tests and small uses)."""
    x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
    buf = np.empty(max(1, x.size) * MAX_FLOAT_CHARS, dtype=np.uint8)
    ends = np.empty(x.size, dtype=np.int64)
    _format_column(x, x.view(np.uint64), buf, ends)
    out = []
    start = 0
    for e in ends.tolist():
        out.append(buf[start:e].tobytes().decode("ascii"))
        start = e
    return out
