"""What a hand-made or spreadsheet CSV gets wrong, and the message each gets."""

import pytest

from palpate.io import REQUIRED_COLUMNS, RunFileError, read_run

HEADER = ",".join(REQUIRED_COLUMNS)
ROW = "0.0,1000,0,500,0.01,0.02,0.3,0.001,0.002,0.003"


def _write(tmp_path, text, name="run.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_missing_header_row_says_so_and_names_the_columns(tmp_path):
    p = _write(tmp_path, f"{ROW}\n{ROW.replace('0.0,', '0.02,', 1)}\n")
    with pytest.raises(RunFileError) as exc:
        read_run(p)
    msg = str(exc.value)
    assert "no header row" in msg and "holds numbers" in msg
    assert "expected a header with t, p1, p2, p3, base_fx" in msg
    assert "appears twice" not in msg  # the old, misleading reading of "0.0" as a name


@pytest.mark.parametrize("sep, name", [(";", "semicolon"), ("\t", "tab")])
def test_other_separator_gets_a_hint(tmp_path, sep, name):
    p = _write(tmp_path, HEADER.replace(",", sep) + "\n" + ROW.replace(",", sep) + "\n")
    with pytest.raises(RunFileError) as exc:
        read_run(p)
    msg = str(exc.value)
    assert f"{name}-separated" in msg and "','" in msg


def test_trailing_spreadsheet_rows_are_skipped_with_a_note(tmp_path):
    empty = "," * (len(REQUIRED_COLUMNS) - 1)
    p = _write(tmp_path, f"{HEADER}\n{ROW}\n{ROW.replace('0.0,', '0.02,', 1)}\n{empty}\n{empty}\n")
    run = read_run(p)
    assert run.n_samples == 2 and run.valid.all()
    assert len(run.notes) == 1 and "skipped 2 row(s)" in run.notes[0] and "lines 4-5" in run.notes[0]
    # the imaging reads runs the same way (one reader), with bad rows marked
    lenient = read_run(p, skip_bad_rows=True)
    assert lenient.n_samples == 2 and lenient.notes == run.notes


def test_a_row_with_some_empty_cells_is_still_an_error(tmp_path):
    p = _write(tmp_path, f"{HEADER}\n{ROW}\n0.02,,,,,,,,,\n")
    with pytest.raises(RunFileError) as exc:
        read_run(p)
    assert "data row 2" in str(exc.value) and "empty cell" in str(exc.value)


