"""``estimate_file`` for files larger than memory: read, estimate and write block by block.

Taken by :func:`palpate.estimation.batch.estimate_file` for a large plain run file (only the
ten run columns, numbers in every cell) when nothing needs the whole run at once (no
shape file, σ columns, smoothing, covariance or copied columns). Each block goes through
the same :func:`~palpate.estimation.batch.estimate_run` and the same output columns as
the whole-file path, so the output is byte for byte the same; memory is a few blocks.
Anything else in the file (a bad cell, time that does not increase, another column)
stops the stream before its output appears, and the whole-file path takes over and
reports it with its line.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..config import RobotConfig
from ..io.blocks import BLOCK_BYTES, CsvBlockWriter, NotPlain, numeric_blocks
from ..io.columns import BASE_COLUMNS, PRESSURE_COLUMNS, REQUIRED_COLUMNS, TIME_COLUMN
from ..io.estimates import estimate_columns
from ..io.plausibility import warn_base_wrench, warn_pressure_units
from ..io.runs import RunData
from ..notices import NoticeKind, Notices
from ..units import canonical_pressure_unit, pressure_factor
from .kernel import EstimateSummary, estimate_run, status_name

__all__ = ["estimate_file_blocks", "STREAM_MIN_BYTES"]


#: run files at least this large are streamed (smaller ones fit in memory many times over)
STREAM_MIN_BYTES = 256 << 20


def estimate_file_blocks(run_path: str | Path, out_path: str | Path, robot: RobotConfig, *,
                         rtol: float | None, atol: float | None, pressure_unit: str, tip_frame: bool,
                         force: bool, chunk_size: int, progress=None,
                         block_bytes: int | None = None):
    """Stream a plain run file to its estimator output; None (nothing written) when the file
    is not plain (an :class:`~palpate.estimation.batch.EstimateSummary` otherwise).
    Arguments as :func:`~palpate.estimation.batch.estimate_file`; ``progress``
    is called as ``progress(rows done, rows expected)``, the total judged from the bytes
    read so far."""
    from ..rod import Status

    t_start = time.perf_counter()
    factor = pressure_factor(canonical_pressure_unit(pressure_unit))
    names = {int(s): status_name(int(s)) for s in Status}
    counts: dict[int, int] = {}
    notes: list[str] = []
    n = 0
    t_last = -np.inf
    est_time = 0.0
    startup = 0.0
    size = Path(run_path).stat().st_size
    block_bytes = block_bytes or BLOCK_BYTES
    nb = 0
    try:
        with CsvBlockWriter(out_path, force=force) as out:
            for block in numeric_blocks(run_path, REQUIRED_COLUMNS, block_bytes=block_bytes):
                t = block[TIME_COLUMN]
                P = np.column_stack([block[c] for c in PRESSURE_COLUMNS])
                W = np.column_stack([block[c] for c in BASE_COLUMNS])
                if not (np.all(np.isfinite(t)) and np.all(np.isfinite(P)) and np.all(np.isfinite(W))):
                    raise NotPlain("non-finite value")
                if not (t[0] > t_last and np.all(np.diff(t) > 0)):
                    raise NotPlain("time does not increase")
                t_last = t[-1]
                lines = np.arange(n + 2, n + 2 + len(t))
                run = RunData(t=t, pressures=P * factor, base_wrench=W, path=Path(run_path),
                              header=REQUIRED_COLUMNS, lines=lines, pressure_unit=pressure_unit)
                res = estimate_run(run, robot, rtol=rtol, atol=atol, chunk_size=chunk_size)
                est_time += res.estimate_time
                startup += res.startup_time
                out.write(estimate_columns(t, res.contact, res.tip_wrench, res.status, status_names=names,
                                           tip_frame=res.tip_frame if tip_frame else None))
                codes, k = np.unique(res.status, return_counts=True)
                for c, m in zip(codes.tolist(), k.tolist()):
                    counts[c] = counts.get(c, 0) + m
                row_names = np.array([names[int(c)] for c in res.status])
                for note in warn_pressure_units(run.pressures, row_names, unit=pressure_unit,
                                                source=str(run_path), robot=robot) + \
                        warn_base_wrench(W, robot, source=str(run_path), rows=lines - 1, lines=lines):
                    if note not in notes:
                        notes.append(note)
                n += len(t)
                nb += 1
                if progress is not None:
                    # the blocks are about block_bytes each: rows expected from the bytes read
                    done_bytes = min(size, nb * block_bytes)
                    progress(n, max(n, int(n * size / done_bytes)))
    except NotPlain:
        return None
    return EstimateSummary(
        n_samples=n, n_estimated=n,
        status_counts={names[c]: k for c, k in sorted(counts.items())},
        elapsed=time.perf_counter() - t_start, estimate_time=est_time, output=Path(out_path),
        shape_output=None, problems=(), startup_time=startup,
        warnings=Notices.wrap(NoticeKind.PLAUSIBILITY, notes))
