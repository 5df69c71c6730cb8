"""estimate_file block by block (estimation/stream.py, io/blocks.py): the same bytes, bounded memory.

The streamed output must be byte for byte the whole-file output (same estimate_run, same
columns, the header once), for one block and for many; a file that is not plain (a bad
cell, another column) must reach the whole-file path and its exact error.
"""

from __future__ import annotations

import numpy as np
import pytest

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
    real = stream.estimate_run
    monkeypatch.setattr(stream, "estimate_run", lambda run_, *a, **k: seen.append(len(run_.t)) or real(run_, *a, **k))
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
