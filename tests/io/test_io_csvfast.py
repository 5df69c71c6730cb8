"""The compiled CSV writer (io/floatfmt.py, io/csvfast.py) writes pyarrow's bytes, exactly.

Reference: pyarrow's own CSV writer on the same columns (the path palpate used before,
still the fallback). Floats: every text reads back to the same double and is the text
pyarrow writes, on random bit patterns (all exponents, subnormals, NaN payloads) and on
the values a file holds.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.io import arrow, csvfast
from palpate.io.arrow import labels_column, write_arrow_table
from palpate.io.csvfast import BLOCK_ROWS, plan_rows
from palpate.io.floatfmt import MAX_FLOAT_CHARS, format_floats

SPECIAL = [-2.3215762496638583e-06, -1.2345678901234567e-308,
           0.0, -0.0, 1.0, -1.0, 1e-7, 1e-6, 9.999999999999999e-7, 1e10, 9999999999.0, 1e22, 1e23,
           5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, np.nan, np.inf, -np.inf, 0.1, 0.3,
           2.0**53, 2.0**63, 2.0**64, 123456789012345680.0, 0.30000000000000004, 1234567.0]


def _pyarrow_text(x: np.ndarray) -> list[str]:
    import pyarrow as pa
    import pyarrow.csv as pcsv

    sink = pa.BufferOutputStream()
    pcsv.write_csv(pa.table({"x": pa.array(x)}), sink, pcsv.WriteOptions(include_header=False))
    return sink.getvalue().to_pybytes().decode().split("\n")[:-1]


def _values(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    bits = rng.integers(0, 2**64 - 1, size=n, dtype=np.uint64, endpoint=True)
    return np.concatenate([bits.view(np.float64), rng.normal(size=n) * 1e-3,
                           rng.uniform(-1, 1, n) * 10.0 ** rng.integers(-12, 14, n),
                           np.round(rng.normal(size=n) * 1e4) / 100, np.array(SPECIAL)])


def test_float_texts_are_pyarrows():
    x = _values(3, 100_000)
    mine = format_floats(x)
    assert mine == _pyarrow_text(x)
    assert max(map(len, mine)) <= MAX_FLOAT_CHARS
    for v in SPECIAL:  # one at a time: a text longer than its room would run off the buffer
        assert format_floats(np.array([v])) == _pyarrow_text(np.array([v]))
    finite = np.isfinite(x)
    back = np.array([float(s) for s in mine])
    assert np.array_equal(back[finite], x[finite])  # round trip, bit for bit (also -0)
    assert np.array_equal(np.signbit(back[finite]), np.signbit(x[finite]))


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_float_text_round_trips(v):
    (text,) = format_floats(np.array([v]))
    assert float(text) == v and text == _pyarrow_text(np.array([v]))[0]


def _both(columns: dict, monkeypatch) -> tuple[bytes, bytes]:
    fast = io.BytesIO()
    with monkeypatch.context() as m:
        m.setattr(csvfast, "MIN_ROWS", 1)  # the compiled writer also for the small tables here
        write_arrow_table(fast, columns, parquet=False)
    with monkeypatch.context() as m:
        m.setattr(arrow, "_write_csv_compiled", lambda *a: False)
        slow = io.BytesIO()
        write_arrow_table(slow, columns, parquet=False)
    return fast.getvalue(), slow.getvalue()


def test_estimate_like_table_is_byte_identical(monkeypatch):
    rng = np.random.default_rng(5)
    n = BLOCK_ROWS + 1234  # more than one block
    status = rng.choice([0, 0, 0, 1, 3], n)
    cols = {"t": np.arange(n) / 1000.0}
    for k, name in enumerate(["px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz"]):
        cols[name] = rng.normal(size=n) * 10.0 ** -(k % 4)
    cols["px"][status != 0] = np.nan
    cols["status"] = status.astype(np.int64)
    cols["status_name"] = labels_column(status, {0: "ok", 1: "no_stretch_root", 3: "step_underflow"})
    cols["count"] = rng.integers(-2**63, 2**63 - 1, n, endpoint=True)
    cols["flag"] = rng.random(n) > 0.5
    cols["u8"] = rng.integers(0, 255, n).astype(np.uint8)
    cols["label"] = [("left", "right", "")[i % 3] for i in range(n)]
    assert plan_rows(list(cols.values())) is not None  # the compiled path is the one tested
    fast, slow = _both(cols, monkeypatch)
    assert fast == slow


@pytest.mark.parametrize("text", ["a,b", 'say "x"', "two\nlines"])
def test_strings_that_need_quotes_go_to_pyarrow(monkeypatch, text):
    cols = {"x": np.array([1.5, 2.0]), "note": [text, "plain"]}
    assert plan_rows(list(cols.values())) is None
    fast, slow = _both(cols, monkeypatch)
    assert fast == slow and b'"' in fast


def test_empty_table_is_the_header(monkeypatch):
    cols = {"t": np.empty(0), "status": np.empty(0, dtype=np.int64)}
    fast, slow = _both(cols, monkeypatch)
    assert fast == slow == b"t,status\n"


def test_small_tables_are_left_to_pyarrow(monkeypatch):
    """Below MIN_ROWS the compiled writer is not used (no compile wait for a small file)."""
    called = []
    monkeypatch.setattr(csvfast, "write_plan", lambda *a: called.append(1))
    write_arrow_table(io.BytesIO(), {"x": np.zeros(csvfast.MIN_ROWS - 1)}, parquet=False)
    assert not called
    write_arrow_table(io.BytesIO(), {"x": np.zeros(csvfast.MIN_ROWS)}, parquet=False)
    assert called


@settings(max_examples=30, deadline=None)
@given(codes=st.lists(st.integers(0, 3), min_size=1, max_size=300), seed=st.integers(0, 2**16))
def test_labels_given_as_their_dictionary_are_pyarrows_bytes(codes, seed):
    """csvfast.Labels (codes + names, no pyarrow array) writes the rows pyarrow writes for the
    strings (a table this small goes to pyarrow's own writer)."""
    names = ["ok", "no_stretch_root", "bad_input", "x y"]
    c = np.array(codes, dtype=np.int64)
    x = np.random.default_rng(seed).normal(size=len(c))
    want = io.BytesIO()
    write_arrow_table(want, {"x": x, "s": labels_column(c, dict(enumerate(names)))}, parquet=False, header=False)
    plan = plan_rows([x, csvfast.Labels(c, names)])
    got = bytes(csvfast.format_rows(plan, 0, len(c)))
    assert got == want.getvalue()
    with pytest.raises(ValueError, match="label codes"):
        plan_rows([x, csvfast.Labels(c + 4, names)])
