"""The compiled live row (palpate.live.rowfmt): the columns of LIVE_COLUMNS, every float the
offline writer's shortest text (read back bit for bit), integers and latencies exact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.io.floatfmt import format_floats
from palpate.live.pipeline import LIVE_COLUMNS
from palpate.live.rowfmt import ROW_CAPACITY, format_live_row, name_bytes

SPECIAL = [0.0, -0.0, math.nan, math.inf, -math.inf, 1.0, -1.5e-7, 1e10, 123456789.0, 5e-324,
           1.7976931348623157e308, -2.3215762496638583e-06, 101325.0]


def _row(t, c, f, code, name, seq, lat, flags, age, p, w) -> str:
    buf = np.full(ROW_CAPACITY, 255, dtype=np.uint8)
    n = format_live_row(buf, t, np.asarray(c, float), np.asarray(f, float), code, name_bytes(name), seq, lat,
                        flags, age, np.asarray(p, float), np.asarray(w, float), np.empty(1))
    assert n <= ROW_CAPACITY
    return buf[:n].tobytes().decode("ascii")


def _expected(t, c, f, code, name, seq, lat_tenths, flags, age_txt, p, w) -> str:
    fl = format_floats([t, *c, *f])
    tail = format_floats([*p, *w])
    return (",".join([*fl, str(code), name, str(seq), f"{lat_tenths // 10}.{lat_tenths % 10}", str(flags),
                      age_txt, *tail]) + "\n")


def test_columns_and_texts_of_a_row():
    rng = np.random.default_rng(3)
    for _ in range(200):
        v = rng.choice(SPECIAL + list(rng.standard_normal(20) * 10.0 ** rng.integers(-8, 8, 20)), 19)
        t, c, f, p, w = v[0], v[1:4], v[4:10], v[10:13], v[13:19]
        code, seq, flags = int(rng.integers(0, 300)), int(rng.integers(0, 2**32)), int(rng.integers(0, 64))
        lat = int(rng.integers(0, 10**9))
        age_tenths = int(rng.integers(0, 10**7))
        got = _row(t, c, f, code, "ok", seq, lat, flags, age_tenths / 1e7, p, w)
        assert len(got.rstrip("\n").split(",")) == len(LIVE_COLUMNS)
        want = _expected(t, c, f, code, "ok", seq, (lat + 50) // 100, flags,
                         f"{age_tenths // 10}.{age_tenths % 10}", p, w)
        assert got == want


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=19, max_size=19))
def test_floats_read_back_bit_for_bit(v):
    got = _row(v[0], v[1:4], v[4:10], 0, "ok", 1, 0, 0, 0.0, v[10:13], v[13:19]).rstrip("\n").split(",")
    back = [float(x) for x in got[:10] + got[-9:]]
    for a, b in zip(back, v, strict=True):
        assert (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))


@pytest.mark.parametrize(("lat_ns", "text"), [(0, "0.0"), (49, "0.0"), (50, "0.1"), (149, "0.1"),
                                               (123_456, "123.5"), (1_000_000_000, "1000000.0")])
def test_latency_in_tenths_of_a_microsecond(lat_ns, text):
    assert _row(0.0, [0] * 3, [0] * 6, 0, "ok", 1, lat_ns, 0, 0.0, [0] * 3, [0] * 6).split(",")[13] == text


@pytest.mark.parametrize(("age_s", "text"), [(0.0, "0.0"), (1.25e-4, "125.0"), (0.00123456, "1234.6"),
                                             (math.nan, "nan"), (math.inf, "inf")])
def test_pressure_age_in_microseconds(age_s, text):
    assert _row(0.0, [0] * 3, [0] * 6, 0, "ok", 1, 0, 0, age_s, [0] * 3, [0] * 6).split(",")[15] == text


def test_a_status_name_that_would_break_the_row_is_refused():
    with pytest.raises(ValueError, match="comma"):
        name_bytes("a,b")
