"""Estimator output CSV, shape .npz, atomic no-clobber writing (palpate.io)."""

import os

import numpy as np
import pytest

from palpate.io import (
    ESTIMATE_COLUMNS,
    OutputExistsError,
    OutputWriteError,
    RunFileError,
    atomic,
    read_estimate,
    read_shape,
    write_estimate,
    write_shape,
    write_table,
)


def sample(n=7, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.02
    c = rng.normal(size=(n, 3)) * 0.01
    w = rng.normal(size=(n, 6))
    st = np.zeros(n, int)
    st[2] = 2
    c[2] = w[2] = np.nan
    return t, c, w, st


def test_columns_and_round_trip(tmp_path):
    t, c, w, st = sample()
    frame = np.broadcast_to(np.eye(3), (7, 3, 3)).copy()
    frame[1] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    path = write_estimate(tmp_path / "e.csv", t, c, w, st, status_names=["ok"] * 7,
                          tip_frame=frame, extra={"slider_y": ["0.1"] * 7, "status": ["9"] * 7})
    header = path.read_text().splitlines()[0].split(",")
    assert tuple(header[:11]) == ESTIMATE_COLUMNS
    assert header[11:13] == ["status_name", "r11"]
    assert header[-2:] == ["slider_y", "input_status"]  # a clashing name is prefixed
    back = read_estimate(path)
    np.testing.assert_array_equal(back.t, t)
    np.testing.assert_array_equal(back.contact, c)  # NaN == NaN position-wise
    np.testing.assert_array_equal(back.tip_wrench, w)
    np.testing.assert_array_equal(back.status, st)
    np.testing.assert_array_equal(back.tip_frame, frame)
    assert back.extra["input_status"] == ("9",) * 7


def test_no_overwrite_without_force(tmp_path):
    t, c, w, st = sample()
    out = tmp_path / "e.csv"
    out.write_text("precious\n")
    with pytest.raises(OutputExistsError) as exc:
        write_estimate(out, t, c, w, st)
    assert str(out) in str(exc.value) and "pass force=True" in str(exc.value)  # Python wording
    assert out.read_text() == "precious\n"
    assert os.listdir(tmp_path) == ["e.csv"]  # no temporary left behind
    write_estimate(out, t, c, w, st, force=True)
    assert out.read_text().startswith("t,px,")


def test_race_is_caught_at_commit(tmp_path, monkeypatch):
    # The target appears while the output is being written: still not overwritten.
    out = tmp_path / "late.csv"
    real = atomic.check_writable

    def check_then_someone_writes(path, force=False):
        p = real(path, force)
        out.write_text("theirs\n")
        return p

    monkeypatch.setattr(atomic, "check_writable", check_then_someone_writes)
    with pytest.raises(OutputExistsError):
        write_table(out, {"a": np.arange(3.0)})
    assert out.read_text() == "theirs\n"
    assert os.listdir(tmp_path) == ["late.csv"]


def test_failed_write_leaves_nothing(tmp_path):
    class Boom:
        def __iter__(self):
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        write_table(tmp_path / "x.csv", {"a": np.arange(3.0), "b": Boom()})
    assert os.listdir(tmp_path) == []


def test_unequal_columns_rejected(tmp_path):
    with pytest.raises(ValueError, match="column 'b' has 2 values, expected 3"):
        write_table(tmp_path / "x.csv", {"a": np.arange(3.0), "b": ["1", "2"]})
    assert not (tmp_path / "x.csv").exists()


def test_creates_parent_directories(tmp_path):
    out = tmp_path / "a" / "b" / "x.csv"
    write_table(out, {"a": np.arange(2.0)})
    assert out.read_text() == "a\n0\n1\n"  # shortest text that reads back exactly


def test_output_is_a_directory(tmp_path):
    with pytest.raises(IsADirectoryError):
        write_table(tmp_path, {"a": np.arange(2.0)}, force=True)


def test_read_estimate_errors(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text(",".join(ESTIMATE_COLUMNS[:-1]) + "\n" + ",".join(["0"] * 10) + "\n")
    with pytest.raises(RunFileError, match="missing required column 'status'"):
        read_estimate(p)
    p.write_text(",".join(ESTIMATE_COLUMNS) + "\n" + ",".join(["0"] * 10) + ",ok\n")
    with pytest.raises(RunFileError, match=r"line 2 \(data row 1\), column 'status'"):
        read_estimate(p)


def test_shape_file(tmp_path):
    s = np.linspace(0, 0.05, 5)
    shape = np.random.default_rng(0).normal(size=(4, 5, 3))
    path = write_shape(tmp_path / "s.npz", s, shape, t=np.arange(4.0), status=np.zeros(4, int))
    data = read_shape(path)
    np.testing.assert_array_equal(data["s"], s)
    np.testing.assert_array_equal(data["shape"], shape)
    assert data["t"].shape == (4,) and data["status"].dtype.kind == "i"
    with pytest.raises(OutputExistsError):
        write_shape(path, s, shape)
    with pytest.raises(ValueError, match=r"\(N, 5, 3\)"):
        write_shape(tmp_path / "bad.npz", s, shape[:, :4], force=True)
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(RunFileError, match="junk.npz"):
        read_shape(tmp_path / "junk.npz")


def test_written_file_permissions_follow_umask(tmp_path):
    out = write_table(tmp_path / "p.csv", {"a": np.arange(1.0)})
    umask = os.umask(0)
    os.umask(umask)
    assert (out.stat().st_mode & 0o777) == (0o666 & ~umask)


@pytest.mark.parametrize("where", ["under_a_file", "proc"])
def test_unwritable_place_names_the_users_path(tmp_path, where):
    """The error names the file the user asked for, never the writer's temporary file."""
    if where == "proc":
        if not os.path.isdir("/proc/self"):
            pytest.skip("no /proc on this system")
        target = "/proc/x.csv"
    else:
        (tmp_path / "a_file").write_text("x")
        target = str(tmp_path / "a_file" / "x.csv")
    t, c, w, st = sample()
    with pytest.raises(OSError) as err:
        write_estimate(target, t, c, w, st)
    assert isinstance(err.value, OutputWriteError)
    msg = str(err.value)
    assert msg.startswith(f"{target}: cannot write the output file") and ".tmp" not in msg
