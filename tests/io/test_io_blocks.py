"""BlockReader (io/blocks.py): the data lines of a file in blocks cut at line ends, in buffers used again."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.io.blocks import BlockReader, raw_blocks

lines = st.lists(st.text(alphabet="0123456789.,-e", min_size=0, max_size=300), min_size=0, max_size=60)


@settings(max_examples=80, deadline=None)
@given(body=lines, block=st.integers(1, 2000), last_newline=st.booleans(), keep=st.integers(0, 3))
def test_blocks_are_the_data_lines_cut_at_line_ends(tmp_path_factory, body, block, last_newline, keep):
    """Whatever the block size (smaller than a line too) and however many blocks are held
    before their release: the blocks put together are the file after its header, each ends
    a line, and buffers are only made when none is free."""
    text = "\n".join(body) + ("\n" if last_newline and body else "")
    p = tmp_path_factory.mktemp("b") / "f.csv"
    p.write_bytes(b"h1,h2\n" + text.encode())
    got, held = [], []
    with BlockReader(p, block_bytes=block) as r:
        made = 0
        while True:
            free = len(r._free)
            view = r.read()
            made += free == 0 and view is not None
            if view is None:
                break
            assert bytes(view).endswith(b"\n")
            got.append(bytes(view))
            held.append(view)
            if len(held) > keep:
                r.release(held.pop(0))
        assert made <= keep + 2  # buffers in use at once, plus the one being filled
    want = text.encode()
    if want and not want.endswith(b"\n"):
        want += b"\n"
    assert b"".join(got) == want
    assert b"".join(raw_blocks(p, block_bytes=block)) == want
