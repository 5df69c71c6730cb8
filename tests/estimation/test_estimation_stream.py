"""estimate_file block by block (estimation/stream.py, io/blocks.py): the same bytes, bounded memory.

The streamed output must be byte for byte the whole-file output (same estimate_run, same
columns, the header once), for one block and for many; a file that is not plain (a bad
cell, another column) must reach the whole-file path and its exact error.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from palpate.estimation import batch, stream
from palpate.io import blocks
from palpate.io.errors import RunFileError

HEADER = "t,p1,p2,p3,base_fx,base_fy,base_fz,base_mx,base_my,base_mz"


def _run_file(path, n=3000, seed=4, extra_cell=None):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 1000.0
    p = rng.uniform(-0.05, 0.5, (n, 3)) * 101325.0
    w = np.column_stack([rng.normal(0, 0.1, (n, 2)), 0.35 + rng.normal(0, 0.2, n),
                         rng.normal(0, 0.005, (n, 3))])
    rows = [",".join(repr(float(v)) for v in row) for row in np.column_stack([t, p, w])]
    if extra_cell is not None:
        k, text = extra_cell
        cells = rows[k].split(",")
        cells[3] = text
        rows[k] = ",".join(cells)
    path.write_text(HEADER + "\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("tip_frame", [False, True])
@pytest.mark.parametrize("block_bytes", [1 << 30, 40_000])
def test_streamed_output_is_the_whole_file_output(tmp_path, monkeypatch, tip_frame, block_bytes):
    run = _run_file(tmp_path / "run.csv")
    whole = batch.estimate_file(run, tmp_path / "whole.csv", tip_frame=tip_frame)
    seen = []
    monkeypatch.setattr(stream, "STREAM_MIN_BYTES", 0)
    monkeypatch.setattr(stream, "BLOCK_BYTES", block_bytes)
    real = stream.parse_block

    def parse(*a, **k):
        out = real(*a, **k)
        seen.append(len(out["t"]))
        return out

    monkeypatch.setattr(stream, "parse_block", parse)
    streamed = batch.estimate_file(run, tmp_path / "streamed.csv", tip_frame=tip_frame)
    assert seen and sum(seen) == 3000  # it did stream
    if block_bytes < 1 << 20:
        assert len(seen) >= 5 and max(seen) < 1000  # in several blocks
    assert (tmp_path / "streamed.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()
    assert streamed.status_counts == whole.status_counts
    assert streamed.n_samples == whole.n_samples == 3000


@pytest.mark.parametrize("bad", ["abc", "", "nan"])
def test_a_bad_cell_reaches_the_exact_reader(tmp_path, monkeypatch, bad):
    run = _run_file(tmp_path / "run.csv", extra_cell=(2500, bad))
    with pytest.raises(RunFileError) as plain:
        batch.estimate_file(run, tmp_path / "a.csv")
    monkeypatch.setattr(stream, "STREAM_MIN_BYTES", 0)
    monkeypatch.setattr(stream, "BLOCK_BYTES", 40_000)
    with pytest.raises(RunFileError) as streamed:
        batch.estimate_file(run, tmp_path / "b.csv")
    assert str(streamed.value) == str(plain.value) and "line 2502" in str(plain.value)
    assert not (tmp_path / "b.csv").exists()  # the stream's partial output never appears


def test_time_going_back_across_blocks_is_not_streamed(tmp_path, monkeypatch):
    run = _run_file(tmp_path / "run.csv")
    lines = run.read_text().splitlines()
    cells = lines[2800].split(",")
    cells[0] = "0.0005"  # earlier than rows before it, in a later block
    lines[2800] = ",".join(cells)
    run.write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(stream, "STREAM_MIN_BYTES", 0)
    monkeypatch.setattr(stream, "BLOCK_BYTES", 40_000)
    with pytest.raises(RunFileError, match="line 2801"):
        batch.estimate_file(run, tmp_path / "b.csv")


def test_numeric_blocks_refuse_other_columns(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text(HEADER + ",note\n" + ",".join(["1"] * 10) + ",a\n")
    with pytest.raises(blocks.NotPlain):
        next(blocks.numeric_blocks(p, HEADER.split(",")))


def test_block_writer_writes_one_header_and_nothing_on_error(tmp_path):
    out = tmp_path / "o.csv"
    with blocks.CsvBlockWriter(out) as w:
        w.write({"a": np.array([1.0, 2.5]), "b": np.array([1, 2])})
        w.write({"a": np.array([3.0]), "b": np.array([3])})
    assert out.read_text() == "a,b\n1,1\n2.5,2\n3,3\n"
    bad = tmp_path / "bad.csv"
    with pytest.raises(ValueError), blocks.CsvBlockWriter(bad) as w:
        w.write({"a": np.array([1.0])})
        w.write({"c": np.array([1.0])})
    assert not bad.exists()


def _whole(run, out, **kw):
    """The whole-file path's output bytes and summary (streaming off)."""
    import pytest as _pt

    with _pt.MonkeyPatch.context() as m:
        m.setattr(stream, "STREAM_MIN_BYTES", 1 << 62)
        s = batch.estimate_file(run, out, force=True, **kw)
    return out.read_bytes(), s


@pytest.mark.filterwarnings("ignore::palpate.io.plausibility.PlausibilityWarning")
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n=st.integers(1, 1500), block=st.integers(200, 60_000), workers=st.integers(1, 3),
       seed=st.integers(0, 2**16), tip=st.booleans(), unit=st.sampled_from(["Pa", "kPa"]))
def test_the_pipeline_writes_the_whole_file_bytes(tmp_path, n, block, workers, seed, tip, unit):
    """Any length, block size and thread count: the bytes, counts and notes of the whole-file path."""
    run = _run_file(tmp_path / f"run{seed}.csv", n=n, seed=seed)
    want, whole = _whole(run, tmp_path / "whole.csv", tip_frame=tip, pressure_unit=unit)
    got = stream.estimate_file_blocks(run, tmp_path / "s.csv", batch.resolve_robot("stiff-flop"), rtol=None,
                                      atol=None, pressure_unit=unit, tip_frame=tip, force=True,
                                      block_bytes=block, workers=workers)
    assert got is not None
    assert (tmp_path / "s.csv").read_bytes() == want
    assert got.status_counts == whole.status_counts and got.n_samples == n
    assert list(got.warnings) == list(whole.warnings)


@pytest.mark.filterwarnings("ignore::palpate.io.plausibility.PlausibilityWarning")
def test_the_notes_are_the_whole_runs(tmp_path):
    """A base reading beyond the robot's range in a late block and pressures far too small
    for it (kPa read as Pa): one note each, with the whole run's counts and first line."""
    rng = np.random.default_rng(9)
    n = 3000
    t = np.arange(n) / 1000.0
    p = rng.uniform(0.0, 0.5, (n, 3))  # tiny: below what moves the module
    w = np.column_stack([rng.normal(0, 0.1, (n, 2)), 0.35 + rng.normal(0, 0.2, n), rng.normal(0, 0.005, (n, 3))])
    w[2400, 2] = 1e5  # beyond any force
    w[2900, 4] = 1e4  # beyond any moment
    rows = [",".join(repr(float(v)) for v in row) for row in np.column_stack([t, p, w])]
    run = tmp_path / "run.csv"
    run.write_text(HEADER + "\n" + "\n".join(rows) + "\n")
    want, whole = _whole(run, tmp_path / "whole.csv")
    got = stream.estimate_file_blocks(run, tmp_path / "s.csv", batch.resolve_robot("stiff-flop"), rtol=None,
                                      atol=None, pressure_unit="Pa", tip_frame=False, force=True,
                                      block_bytes=20_000, workers=2)
    assert list(got.warnings) == list(whole.warnings)
    notes = [n.message for n in got.warnings]
    assert len(notes) == 2
    assert "line 2402 (data row 2401)" in notes[1] and "2 rows hold such readings" in notes[1]
    assert "every pressure is below" in notes[0]
    assert (tmp_path / "s.csv").read_bytes() == want


def test_blocks_in_flight_are_bounded(tmp_path, monkeypatch):
    """Memory by construction: never more than max_blocks_in_flight blocks read and not yet
    written, however long the file (here 60 blocks), and no more read buffers than that."""
    run = _run_file(tmp_path / "run.csv", n=3000)
    state = {"read": 0, "written": 0, "most": 0, "buffers": 0}
    real_write = stream._Run._write

    class Reader(blocks.BlockReader):
        def read(self):
            view = super().read()
            if view is not None:
                state["read"] += 1
                state["most"] = max(state["most"], state["read"] - state["written"])
            return view

        def _buffer(self, size):
            fresh = not any(len(b) >= size for b in self._free)
            state["buffers"] += fresh
            return super()._buffer(size)

    def write_(self, b):
        real_write(self, b)
        state["written"] += 1

    monkeypatch.setattr(stream, "BlockReader", Reader)
    monkeypatch.setattr(stream._Run, "_write", write_)
    got = stream.estimate_file_blocks(run, tmp_path / "s.csv", batch.resolve_robot("stiff-flop"), rtol=None,
                                      atol=None, pressure_unit="Pa", tip_frame=False, force=True,
                                      block_bytes=10_000, workers=2)
    assert got.n_samples == 3000 and state["read"] == state["written"] >= 50
    assert state["most"] <= stream.max_blocks_in_flight(2)
    assert state["buffers"] <= stream.max_blocks_in_flight(2) + 1
