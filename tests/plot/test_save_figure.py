"""Every figure format of ``--format`` is written, whole and atomically (palpate.plot)."""

import pytest

from palpate.plot.figures import save_figure

MAGIC = {"png": b"\x89PNG\r\n\x1a\n", "svg": b"<?xml", "pdf": b"%PDF"}


@pytest.mark.parametrize("formats", [("png",), ("svg", "pdf"), ("png", "svg", "pdf")])
def test_each_format_is_a_real_file_of_its_kind(tmp_path, formats):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 1.5))
    fig.add_subplot().plot([0, 1, 2], [0, 1, 0])
    paths = save_figure(fig, tmp_path / "figs" / "fig1", formats, dpi=50)
    assert [p.suffix for p in paths] == [f".{f}" for f in formats]
    for p, f in zip(paths, formats):
        assert p.read_bytes().startswith(MAGIC[f]), p
    assert not list(tmp_path.rglob("*.tmp"))
