"""Blocks formatted on several threads, written in order: the one loop behind the CSV
writers (:mod:`palpate.io.csvfast`, :mod:`palpate.io.arrow`)."""

from __future__ import annotations

from collections.abc import Callable, Iterable

__all__ = ["write_blocks_in_order"]


def write_blocks_in_order(f, block: Callable[[int], object], starts: Iterable[int], threads: int) -> None:
    """Write ``block(start)`` for each of ``starts`` to the binary file ``f``, in order.

    With ``threads`` ≥ 2 the blocks are made on a thread pool (``block`` must release the
    GIL to gain), at most two a thread waiting in memory; the bytes are those of the
    serial loop.
    """
    if threads < 2:
        for lo in starts:
            f.write(block(lo))
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(threads) as pool:
        it = iter(starts)
        pending = [pool.submit(block, lo) for _, lo in zip(range(2 * threads), it)]
        while pending:
            buf = pending.pop(0).result()
            nxt = next(it, None)
            if nxt is not None:
                pending.append(pool.submit(block, nxt))
            f.write(buf)
