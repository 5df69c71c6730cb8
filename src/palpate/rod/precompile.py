"""Compile the kernels ahead of a user's first run, into numba's on-disk cache.

A first ``palpate estimate`` with an empty cache spends ~15 s of CPU compiling the
forward kernel's call tree (docs/numerics.md, "Compilation"); with the cache filled it
loads in well under a second. ``make install`` runs this once after installing
(``python -c "from palpate.rod.precompile import precompile; precompile()"`` does the same
after a ``pip install``): the cache is keyed on the sources (:mod:`palpate.io._jit`), so
it stays valid until palpate itself changes, and an upgrade recompiles what changed.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["precompile", "GROUPS"]

#: what each group compiles: the kernels a command calls
GROUPS = ("estimate", "stream", "solve", "csv")


def precompile(groups=GROUPS) -> dict[str, float]:
    """Compile (or load) the kernels of ``groups`` (see :data:`GROUPS`) with the argument
    types the package calls them with. Returns the seconds each group took."""
    from ..config import load_robot

    unknown = set(groups) - set(GROUPS)
    if unknown:
        raise ValueError(f"unknown kernel group(s) {sorted(unknown)}; expected some of {list(GROUPS)}")
    robot = load_robot("stiff-flop")
    took: dict[str, float] = {}
    for g in GROUPS:
        if g not in groups:
            continue
        t0 = time.perf_counter()
        _GROUP[g](robot)
        took[g] = time.perf_counter() - t0
    return took


def _estimate(robot) -> None:
    from .forward import PARALLEL_MIN_SAMPLES, RowKernel, estimate

    n = PARALLEL_MIN_SAMPLES
    estimate(robot, np.zeros((n, 6)), np.zeros((n, 3)))  # the all-core batch
    # the serial batch: the same entry as the rows of a streamed file (palpate.estimation.stream)
    estimate(robot, np.zeros((n, 6)), np.zeros((n, 3)), workers=1)
    k = RowKernel(robot)
    k.run(np.zeros((1, 6)), np.zeros((1, 3)), k.outputs(1), 0, 1)  # loads, compiles nothing more


def _stream(robot) -> None:
    from .forward import Estimator

    Estimator(robot).update_in_place(0.0, np.zeros(3), np.zeros(6))


def _solve(robot) -> None:
    from .shooting import solve

    solve(robot, np.zeros(3), np.zeros(6))


def _csv(robot) -> None:
    import io

    from ..io.arrow import labels_column
    from ..io.csvfast import write_csv_rows

    write_csv_rows(io.BytesIO(), [np.zeros(2), np.zeros(2, dtype=np.int64), labels_column(np.zeros(2), {0: "ok"})])


_GROUP = {"estimate": _estimate, "stream": _stream, "solve": _solve, "csv": _csv}
