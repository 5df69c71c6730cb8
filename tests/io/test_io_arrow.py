"""The pyarrow backend: exact CSV round trips, Parquet by extension, the fast and the
exact reader agree, and bad files still get row- and column-named errors."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.io import RunFileError, read_estimate, read_run, write_estimate, write_run, write_table
from palpate.io.arrow import fast_csv
from palpate.io.table import read_raw_table

SPECIAL = [0.0, -0.0, 1.0, 0.1, 1 / 3, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 1e22, 1e-7,
           123456789012345678.0, -2.5e-300]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=50))
def test_csv_float_round_trip_is_exact(tmp_path_factory, xs):
    p = tmp_path_factory.mktemp("rt") / "x.csv"
    a = np.array(xs)
    write_table(p, {"a": a, "b": np.arange(len(a))})
    tab = read_raw_table(p)
    back = np.array([float(c) for c in tab.columns["a"]])
    np.testing.assert_array_equal(back, a)
    num = ~np.isnan(a)  # the sign of a NaN carries no value
    assert np.array_equal(np.signbit(back[num]), np.signbit(a[num]))


def test_special_values_round_trip(tmp_path):
    a = np.array(SPECIAL + [np.nan, np.inf, -np.inf])
    write_table(tmp_path / "x.csv", {"a": a, "s": [f"r{i}" for i in range(len(a))]})
    back = np.array([float(c) for c in read_raw_table(tmp_path / "x.csv").columns["a"]])
    np.testing.assert_array_equal(back, a)
    assert np.signbit(back[1])


@pytest.mark.parametrize("ext", [".csv", ".parquet"])
def test_run_and_estimate_round_trip(tmp_path, ext):
    rng = np.random.default_rng(3)
    n = 50
    t = np.cumsum(rng.uniform(1e-3, 2e-2, n))
    P = rng.normal(size=(n, 3)) * 1e4
    W = rng.normal(size=(n, 6))
    write_run(tmp_path / f"run{ext}", t, P, W, extra={"note": [f"a,b {i}" for i in range(n)]})
    run = read_run(tmp_path / f"run{ext}")
    np.testing.assert_array_equal(run.t, t)
    np.testing.assert_array_equal(run.pressures, P)
    np.testing.assert_array_equal(run.base_wrench, W)
    assert run.extra["note"][3] == "a,b 3"
    c, w = rng.normal(size=(n, 3)), rng.normal(size=(n, 6))
    c[2] = np.nan
    st_ = np.zeros(n, dtype=int)
    st_[2] = 5
    write_estimate(tmp_path / f"est{ext}", t, c, w, st_, status_names=["ok"] * n)
    e = read_estimate(tmp_path / f"est{ext}")
    np.testing.assert_array_equal(e.contact, c)
    np.testing.assert_array_equal(e.tip_wrench, w)
    np.testing.assert_array_equal(e.status, st_)


def test_parquet_written_is_parquet(tmp_path):
    import pyarrow.parquet as pq

    write_run(tmp_path / "r.parquet", np.arange(3.0), np.zeros((3, 3)), np.ones((3, 6)))
    tab = pq.read_table(tmp_path / "r.parquet")
    assert tab.column_names[:4] == ["t", "p1", "p2", "p3"] and tab.num_rows == 3


def test_bad_parquet_is_a_run_file_error(tmp_path):
    (tmp_path / "r.parquet").write_bytes(b"not parquet")
    with pytest.raises(RunFileError, match="not a readable Parquet"):
        read_run(tmp_path / "r.parquet")


def test_parquet_bad_cell_names_row_and_column(tmp_path):
    write_run(tmp_path / "r.parquet", np.arange(4.0), np.zeros((4, 3)), np.ones((4, 6)))
    import pyarrow as pa
    import pyarrow.parquet as pq

    tab = pq.read_table(tmp_path / "r.parquet")
    col = tab.column("p2").to_numpy().copy()
    col[2] = np.nan
    pq.write_table(tab.set_column(2, "p2", pa.array(col)), tmp_path / "r.parquet")
    with pytest.raises(RunFileError, match=r"data row 3\), column 'p2': expected a finite number"):
        read_run(tmp_path / "r.parquet")


@pytest.mark.parametrize("skip", [False, True])
def test_parquet_boolean_pressure_is_refused_with_its_type(tmp_path, skip):
    """Issue 16 case 6: a boolean p1 cast silently to 0 / 1 Pa."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    write_run(tmp_path / "r.parquet", np.arange(4.0), np.full((4, 3), 3e4), np.ones((4, 6)))
    tab = pq.read_table(tmp_path / "r.parquet")
    i = tab.column_names.index("p1")
    pq.write_table(tab.set_column(i, "p1", pa.array([True, False, True, True])), tmp_path / "r.parquet")
    with pytest.raises(RunFileError, match=r"r\.parquet: column 'p1' is of type bool; expected numbers"):
        read_run(tmp_path / "r.parquet", skip_bad_rows=skip)


@pytest.mark.parametrize("text, fast", [
    ("t,p1\n0,1\n1,2\n", True),
    ("t,p1\n0,1\n\n1,2\n", False),       # blank line: the exact reader counts lines
    ("t,p1\n0,1\n,\n", False),           # an all-empty spreadsheet row
    ("t,p1\n0,1,2\n", False),            # ragged
    ("t,t\n0,1\n", False),               # duplicate name
    ("0,1\n2,3\n", True),                # numeric header: fast_csv reads it, table refuses it
])
def test_fast_path_only_for_plain_files(tmp_path, text, fast):
    p = tmp_path / "x.csv"
    p.write_text(text)
    assert (fast_csv(p) is not None) == fast


def test_fast_and_exact_readers_agree_on_errors(tmp_path):
    """A bad cell is reported with the same line, row and column by both paths."""
    body = "t,p1,p2,p3,base_fx,base_fy,base_fz,base_mx,base_my,base_mz\n"
    rows = [f"{i * 0.01},1,2,3,0,0,0.3,0,0,0" for i in range(5)]
    rows[3] = "0.03,1,x,3,0,0,0.3,0,0,0"
    (tmp_path / "fast.csv").write_text(body + "\n".join(rows) + "\n")
    (tmp_path / "exact.csv").write_text("\n" + body + "\n".join(rows) + "\n")  # blank first line
    with pytest.raises(RunFileError) as e1:
        read_run(tmp_path / "fast.csv")
    with pytest.raises(RunFileError) as e2:
        read_run(tmp_path / "exact.csv")
    assert (e1.value.row, e1.value.column) == (e2.value.row, e2.value.column) == (4, "p2")
    assert e1.value.line == 5 and e2.value.line == 6
    assert "expected a number, got 'x'" in str(e1.value)


@pytest.mark.parametrize("n", [999, 1000, 1001, 2500])
def test_csv_in_blocks_is_byte_identical_to_one_write(tmp_path, monkeypatch, n):
    # large tables are formatted in blocks on several threads; the bytes must not change
    import io

    import pyarrow as pa
    import pyarrow.csv as pcsv

    import palpate.io.arrow as arrow

    monkeypatch.setattr(arrow, "CSV_BLOCK_ROWS", 1000)
    monkeypatch.setattr("os.cpu_count", lambda: 3)  # several threads even on a one-core machine
    rng = np.random.default_rng(n)
    cols = {"t": rng.normal(size=n), "k": rng.integers(-5, 5, n),
            "s": np.array(["ok", "a,b", 'q"x'])[rng.integers(0, 3, n)]}
    buf = io.BytesIO()
    arrow.write_arrow_table(buf, cols, parquet=False)
    table = pa.table({k: arrow._arrow_column(k, v) for k, v in cols.items()})
    one = pa.BufferOutputStream()
    pcsv.write_csv(table, one, pcsv.WriteOptions(include_header=False, quoting_style="needed"))
    assert buf.getvalue() == b"t,k,s\n" + one.getvalue().to_pybytes()
    assert buf.getvalue().count(b"\n") == n + 1


def test_labels_column_names_each_row_and_rejects_unknown_codes():
    from palpate.io.arrow import labels_column

    codes = np.array([2, 0, 0, 5, 2])
    col = labels_column(codes, {0: "ok", 2: "no_stretch_root", 5: "bad_input"})
    assert col.to_pylist() == ["no_stretch_root", "ok", "ok", "bad_input", "no_stretch_root"]
    with pytest.raises(ValueError, match=r"\[3\]"):
        labels_column(np.array([0, 3]), {0: "ok", 2: "x"})
    with pytest.raises(ValueError, match=r"\[9\]"):
        labels_column(np.array([9]), {0: "ok"})
