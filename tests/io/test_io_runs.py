"""Run-file reader: required/optional/passthrough columns and every bad-input case.

Each error must name the file, the line and data row, and the column.
"""

import numpy as np
import pytest

from palpate.io import REQUIRED_COLUMNS, RunFileError, read_run, write_run
from palpate.units import UnitError

HEADER = ",".join(REQUIRED_COLUMNS)


def good_row(t, p=(0, 0, 0), fz=0.3):
    return f"{t},{p[0]},{p[1]},{p[2]},0.01,-0.02,{fz},0.001,0.002,-0.003"


def make_run(tmp_path, lines, name="run.csv", header=HEADER):
    path = tmp_path / name
    path.write_text("\n".join([header, *lines]) + "\n")
    return path


def rows(n, start=0):
    return [good_row(round(0.02 * i, 10), (1000.0 * i, 0, 0)) for i in range(start, start + n)]


def expect_error(path, **kw):
    with pytest.raises(RunFileError) as exc:
        read_run(path, **kw)
    assert str(exc.value).startswith(f"{path}: "), exc.value  # always names the file
    return exc.value


# --------------------------------------------------------------------------- good files

def test_reads_required_columns(tmp_path):
    path = make_run(tmp_path, rows(5))
    run = read_run(path)
    assert len(run) == 5
    np.testing.assert_allclose(run.t, [0, 0.02, 0.04, 0.06, 0.08])
    np.testing.assert_allclose(run.pressures[:, 0], [0, 1000, 2000, 3000, 4000])
    np.testing.assert_allclose(run.base_wrench[0], [0.01, -0.02, 0.3, 0.001, 0.002, -0.003])
    assert run.tip_sensor is None and run.slider_y is None and run.sim_status is None
    assert not run.bad.any() and run.problems == ()
    np.testing.assert_array_equal(run.lines, [2, 3, 4, 5, 6])


def test_optional_and_passthrough_columns(tmp_path):
    header = "note," + HEADER + ",slider_y,tip_fx,tip_fy,tip_fz,tip_mx,tip_my,tip_mz,true_kz"
    lines = [f"'a b',{good_row(0)},0.0,1,2,3,4,5,6,",
             f"\"x,y\",{good_row(0.02)},0.00014,1,2,3,4,5,6,123.5"]
    run = read_run(make_run(tmp_path, lines, header=header))
    np.testing.assert_allclose(run.slider_y, [0.0, 0.00014])
    np.testing.assert_allclose(run.tip_sensor[1], [1, 2, 3, 4, 5, 6])
    # Unknown columns kept as text, untouched, in file order.
    assert list(run.extra) == ["note", "true_kz"]
    assert run.extra["note"] == ("'a b'", "x,y")
    assert run.extra["true_kz"] == ("", "123.5")
    assert list(run.passthrough())[:2] == ["note", "p1"]
    np.testing.assert_allclose(run.numeric("true_kz", empty=np.nan), [np.nan, 123.5])


def test_header_whitespace_bom_blank_lines_and_crlf(tmp_path):
    path = tmp_path / "run.csv"
    text = "\ufeff" + " , ".join(REQUIRED_COLUMNS) + "\r\n\r\n" + good_row(0) + "\r\n" + good_row(1) + "\r\n\r\n"
    path.write_bytes(text.encode("utf-8"))
    run = read_run(path)
    assert len(run) == 2
    np.testing.assert_array_equal(run.lines, [3, 4])


@pytest.mark.parametrize("unit, factor", [("Pa", 1.0), ("kPa", 1e3), ("atm", 101325.0), ("bar", 1e5)])
def test_pressure_unit(tmp_path, unit, factor):
    run = read_run(make_run(tmp_path, [good_row(0, (0.25, 0.42, 0.5))]), pressure_unit=unit)
    np.testing.assert_allclose(run.pressures[0], np.array([0.25, 0.42, 0.5]) * factor)
    assert run.pressure_unit == unit


def test_unknown_pressure_unit(tmp_path):
    with pytest.raises(UnitError):
        read_run(make_run(tmp_path, rows(2)), pressure_unit="furlong")


def test_write_read_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    n = 50
    t = np.cumsum(rng.uniform(0.01, 0.03, n))
    p = rng.normal(size=(n, 3)) * 3e4
    b = rng.normal(size=(n, 6))
    ts = rng.normal(size=(n, 6))
    path = write_run(tmp_path / "r.csv", t, p, b, tip_sensor=ts, slider_y=np.linspace(0, 1, n),
                     sim_status=np.zeros(n, int), extra={"tag": ["a"] * n}, pressure_unit="atm")
    run = read_run(path, pressure_unit="atm")
    # Shortest round-trip float text: exact apart from the unit division.
    np.testing.assert_array_equal(run.t, t)
    np.testing.assert_allclose(run.pressures, p, rtol=1e-15)
    np.testing.assert_array_equal(run.base_wrench, b)
    np.testing.assert_array_equal(run.tip_sensor, ts)
    assert run.extra["tag"] == ("a",) * n


def test_large_file_round_trips(tmp_path):
    # Reading speed is measured in benchmarks/, not here; this checks a large file reads back exactly.
    n = 100_000
    rng = np.random.default_rng(3)
    t = np.arange(n) * 0.02
    p, w = rng.normal(size=(n, 3)) * 1e4, rng.normal(size=(n, 6))
    path = write_run(tmp_path / "big.csv", t, p, w)
    run = read_run(path)
    assert len(run) == n
    np.testing.assert_array_equal(run.t, t)
    np.testing.assert_array_equal(run.pressures, p)
    np.testing.assert_array_equal(run.base_wrench, w)


# --------------------------------------------------------------------------- bad files

def test_missing_file(tmp_path):
    err = expect_error(tmp_path / "nope.csv")
    assert "nope.csv" in str(err) and "not found" in str(err)


def test_empty_file_and_no_rows(tmp_path):
    (tmp_path / "e.csv").write_text("")
    assert "empty file" in str(expect_error(tmp_path / "e.csv"))
    err = expect_error(make_run(tmp_path, [], name="h.csv"))
    assert "h.csv" in str(err) and "no data rows" in str(err)


@pytest.mark.parametrize("col", ["t", "p2", "base_mz"])
def test_missing_required_column(tmp_path, col):
    names = [c for c in REQUIRED_COLUMNS if c != col]
    path = make_run(tmp_path, ["0," * (len(names) - 1) + "0"], header=",".join(names))
    msg = str(expect_error(path))
    assert str(path) in msg
    assert f"missing required column {col!r}" in msg
    assert "line 1" in msg


def test_missing_column_hint(tmp_path):
    header = HEADER.replace("base_fy", "base_Fy")
    msg = str(expect_error(make_run(tmp_path, rows(1), header=header)))
    assert "'base_fy'" in msg and "case-sensitive" in msg


def test_partial_tip_sensor_columns(tmp_path):
    header = HEADER + ",tip_fx,tip_fy"
    msg = str(expect_error(make_run(tmp_path, [good_row(0) + ",1,2"], header=header)))
    assert "tip_fz" in msg and "tip_mz" in msg


def test_duplicate_column(tmp_path):
    msg = str(expect_error(make_run(tmp_path, [good_row(0) + ",1"], header=HEADER + ",p1")))
    assert "'p1' appears twice" in msg


@pytest.mark.parametrize(
    "cell, expected",
    [("abc", "expected a number, got 'abc'"),
     ("", "expected a number, got an empty cell"),
     ("1,5", None),  # becomes an extra field: a ragged row
     ("nan", "expected a finite number, got 'nan'"),
     ("-inf", "expected a finite number, got '-inf'"),
     ("1e400", "expected a finite number")],
)
def test_bad_cell_names_file_line_row_column(tmp_path, cell, expected):
    lines = rows(4)
    parts = lines[2].split(",")
    parts[5] = f'"{cell}"' if "," in cell else cell  # base_fy of data row 3, line 4
    if cell == "1,5":
        parts[5] = cell
    lines[2] = ",".join(parts)
    path = make_run(tmp_path, lines)
    err = expect_error(path)
    msg = str(err)
    assert msg.startswith(f"{path}: line 4 (data row 3)")
    assert err.line == 4 and err.row == 3
    if expected is None:
        assert "fields" in msg
    else:
        assert "column 'base_fy'" in msg and expected in msg and err.column == "base_fy"


def test_short_row_names_first_missing_column(tmp_path):
    lines = rows(3)
    lines[1] = "0.02,1,2,3"
    err = expect_error(make_run(tmp_path, lines))
    assert "line 3 (data row 2)" in str(err)
    assert err.column == "base_fx"
    assert "has 4 fields but the header has 10" in str(err)


@pytest.mark.parametrize("t_bad", ["0.02", "0.01"])  # equal to, and below, the previous time
def test_time_not_strictly_increasing(tmp_path, t_bad):
    lines = rows(4)
    lines[2] = good_row(t_bad)  # data row 3 after t = 0.02
    path = make_run(tmp_path, lines)
    err = expect_error(path)
    msg = str(err)
    assert str(path) in msg and "line 4 (data row 3), column 't'" in msg
    assert f"strictly increasing: got {t_bad} after 0.02 (line 3)" in msg


def test_message_counts_other_bad_rows(tmp_path):
    lines = rows(6)
    lines[1] = lines[1].replace("0.3", "x")
    lines[4] = lines[4].replace("0.3", "y")
    msg = str(expect_error(make_run(tmp_path, lines)))
    assert "data row 2" in msg and "1 more bad row" in msg and "pass skip_bad_rows=True" in msg


def test_first_problem_in_file_order(tmp_path):
    lines = rows(4)
    lines[1] = good_row(0.02).replace("0.3", "bad")  # row 2: base_fz
    lines[2] = good_row("oops")                      # row 3: t
    err = expect_error(make_run(tmp_path, lines))
    assert err.row == 2 and err.column == "base_fz"
    assert [(p.row, p.column) for p in err.problems] == [(2, "base_fz"), (3, "t")]


def test_bad_optional_column(tmp_path):
    header = HEADER + ",slider_y"
    lines = [good_row(0) + ",0", good_row(0.02) + ",??"]
    err = expect_error(make_run(tmp_path, lines, header=header))
    assert err.column == "slider_y" and err.row == 2


# --------------------------------------------------------------------------- skip_bad_rows

def test_skip_bad_rows_marks_and_keeps_going(tmp_path):
    lines = rows(8)
    lines[1] = lines[1].replace("0.3", "x")           # row 2: non-numeric
    lines[3] = good_row(0.06, fz="inf")               # row 4: non-finite
    lines[5] = good_row(0.02)                         # row 6: time goes back
    lines[6] = "0.12,1,2"                             # row 7: short row
    run = read_run(make_run(tmp_path, lines), skip_bad_rows=True)
    assert len(run) == 8
    np.testing.assert_array_equal(np.flatnonzero(run.bad) + 1, [2, 4, 6, 7])
    assert [(p.row, p.column) for p in run.problems] == [
        (2, "base_fz"), (4, "base_fz"), (6, "t"), (7, "p3")]
    assert np.isnan(run.base_wrench[run.bad]).all()
    assert np.isfinite(run.base_wrench[~run.bad]).all()
    # Time is kept where it could be read (output rows need it).
    assert run.t[5] == 0.02
    # The good rows after the time glitch are still checked against the last good time.
    assert run.t[7] == pytest.approx(0.14)


def test_sim_status_flagged_rows_may_hold_nan(tmp_path):
    header = HEADER + ",sim_status"
    lines = [good_row(0) + ",0", good_row(0.02, fz="nan") + ",6", good_row(0.04) + ",0"]
    run = read_run(make_run(tmp_path, lines, header=header))
    np.testing.assert_array_equal(run.sim_status, [0, 6, 0])
    np.testing.assert_array_equal(run.bad, [False, True, False])
    assert run.problems == ()


def test_sim_status_must_be_integer(tmp_path):
    header = HEADER + ",sim_status"
    err = expect_error(make_run(tmp_path, [good_row(0) + ",0.5"], header=header))
    assert err.column == "sim_status" and "integer" in str(err)


def test_numeric_accessor_errors(tmp_path):
    header = HEADER + ",true_fz"
    run = read_run(make_run(tmp_path, [good_row(0) + ",1", good_row(1) + ",x"], header=header))
    with pytest.raises(RunFileError, match=r"line 3 \(data row 2\), column 'true_fz'"):
        run.numeric("true_fz")
    with pytest.raises(RunFileError, match="no column 'true_px'"):
        run.numeric("true_px")
