"""``estimate_file`` in blocks, overlapped on all cores: read, estimate and write a plain run file.

Taken by :func:`palpate.estimation.batch.estimate_file` for a plain run file (only the ten
run columns, numbers in every cell) of at least :data:`STREAM_MIN_BYTES` when nothing needs
the whole run at once (no shape file, σ columns, smoothing, covariance or copied columns).

The file is cut into blocks at line ends (:func:`palpate.io.blocks.raw_blocks`); each block
is parsed (pyarrow), estimated (the batch kernel, :class:`palpate.rod.forward.RowKernel`,
in tasks of :data:`TASK_ROWS` rows) and formatted (:func:`palpate.io.csvfast.format_rows`)
as tasks of one thread pool with a thread per core. All three run without the GIL, so
while one block is estimated the next is parsed and the one before is formatted, and the
cores stay busy from the first block to the last; this thread only hands the tasks out,
in file order, and writes the formatted blocks in order. At most a few blocks are in
memory whatever the file's length.

The output is byte for byte the whole-file one: the same kernel on the same inputs (the
same set-up tables, :func:`palpate.calibration.setup.raw_to_model`), the same columns
(:func:`palpate.io.estimates.estimate_columns`) and the same float text. The plausibility
notes are tallied block by block and said once for the whole run, as the whole-file path
says them. Anything else in the file (a bad cell, time that does not increase, another
column) stops the stream before its output appears, and the whole-file path takes over
and reports it with its line.
"""

from __future__ import annotations

import os
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..config import RobotConfig
from ..io.atomic import atomic_output
from ..io.blocks import BlockReader, NotPlain, parse_block, plain_header
from ..io.columns import BASE_COLUMNS, PRESSURE_COLUMNS, REQUIRED_COLUMNS, TIME_COLUMN
from ..io.estimates import STATUS_NAME_COLUMN, estimate_columns
from ..io.plausibility import (
    PlausibilityWarning,
    PressureTally,
    PressureUnitWarning,
    WrenchTally,
    base_wrench_notes,
    pressure_notes,
    tally_base_wrench,
    tally_pressures,
    warn_notes,
)
from ..notices import NoticeKind, Notices
from ..units import canonical_pressure_unit, pressure_factor
from .kernel import EstimateSummary, status_name

__all__ = ["estimate_file_blocks", "STREAM_MIN_BYTES", "BLOCK_BYTES", "TASK_ROWS", "FORMAT_ROWS", "STARTUP_AHEAD",
           "max_blocks_in_flight"]

#: run files at least this large are streamed (about 40,000 rows): below it the start-up
#: (loading the kernels) is most of the time and there is little to overlap
STREAM_MIN_BYTES = 8 << 20
#: bytes of the run file per block (about 44,000 rows)
BLOCK_BYTES = 8 << 20
#: rows per estimation task (~15 ms on one core): small enough that the cores finish together
TASK_ROWS = 2048
#: rows per formatting task
FORMAT_ROWS = 8192
#: blocks parsed ahead while the kernels load (one core loads them, the others parse)
STARTUP_AHEAD = 12


def _cores() -> int:
    """Threads of the pool: numba's thread count when set (``NUMBA_NUM_THREADS``), else the
    cores this process may run on."""
    env = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def max_blocks_in_flight(workers: int) -> int:
    """Most blocks read but not yet written at any time (the memory bound): those parsed ahead
    (:data:`STARTUP_AHEAD` while the kernels load, then one a thread), plus two in the
    estimation and two in the formatting stage."""
    return max(STARTUP_AHEAD, workers + 1) + 4


class _Block:
    """One block on its way through the pool: its parse, then its estimation tasks, then
    its formatting tasks (``tasks``, replaced stage by stage)."""

    __slots__ = ("size", "task", "tasks", "inputs", "out", "start", "n")

    def __init__(self, task, size: int):
        self.task, self.size = task, size
        self.tasks: list = []
        self.inputs = self.out = None
        self.start = self.n = 0


def _timed(cpu: dict, stage: str, fn, *args):
    """``fn(*args)``, its thread's CPU seconds added to ``cpu[stage]`` (a += of floats under
    the GIL: the tasks' own threads add safely)."""
    c0 = time.thread_time()
    try:
        return fn(*args)
    finally:
        cpu[stage] = cpu.get(stage, 0.0) + time.thread_time() - c0


def _parse(reader: BlockReader, chunk: memoryview, header, factor: float, robot: RobotConfig):
    """(t, model base reading, model pressures, pressure tally, base-reading tally with the
    block's own row numbers) of a block, or NotPlain; the block's buffer goes back to
    ``reader``."""
    from ..calibration.setup import raw_to_model

    try:
        cols = parse_block(chunk, header, REQUIRED_COLUMNS, threads=False)
    finally:
        reader.release(chunk)
    t = cols[TIME_COLUMN]
    P = np.column_stack([cols[c] for c in PRESSURE_COLUMNS]) * factor
    W = np.column_stack([cols[c] for c in BASE_COLUMNS])
    if not (np.isfinite(t).all() and np.isfinite(P).all() and np.isfinite(W).all()):
        raise NotPlain("non-finite value")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise NotPlain("time does not increase")
    Wm, Pm = raw_to_model(robot, W, P)
    rows = np.arange(1, len(t) + 1)
    return (t, np.ascontiguousarray(Wm, dtype=np.float64), np.ascontiguousarray(Pm, dtype=np.float64),
            tally_pressures(P, no_root=0), tally_base_wrench(W, robot, rows=rows, lines=rows + 1))


def estimate_file_blocks(run_path: str | Path, out_path: str | Path, robot: RobotConfig, *,
                         rtol: float | None, atol: float | None, pressure_unit: str, tip_frame: bool,
                         force: bool, progress=None, block_bytes: int | None = None,
                         workers: int | None = None):
    """Stream a plain run file to its estimator output; None (nothing written) when the file
    is not plain (an :class:`~palpate.estimation.batch.EstimateSummary` otherwise, with the
    CPU seconds of each stage in ``stages``).

    Arguments as :func:`~palpate.estimation.batch.estimate_file`; ``progress`` is called as
    ``progress(rows written, rows expected)``, the total judged from the bytes read so far;
    ``block_bytes`` (default :data:`BLOCK_BYTES`); ``workers``: threads of the pool
    (default: one per core).
    """
    t_start = time.perf_counter()
    factor = pressure_factor(canonical_pressure_unit(pressure_unit))
    try:
        header = plain_header(run_path, REQUIRED_COLUMNS)
    except NotPlain:
        return None
    size = Path(run_path).stat().st_size
    workers = max(1, workers or _cores())
    pool = ThreadPoolExecutor(workers, thread_name_prefix="palpate-estimate")
    try:
        with atomic_output(out_path, force=force, binary=True) as f:
            with BlockReader(run_path, block_bytes=block_bytes or BLOCK_BYTES) as chunks:
                run = _Run(pool, workers, f, robot, header, factor, tip_frame, progress, size)
                run.feed(chunks, STARTUP_AHEAD)  # parsing starts while the kernels load
                t_up = time.perf_counter()
                run.load_kernels(rtol, atol)
                startup = time.perf_counter() - t_up
                run.drive(chunks)
    except NotPlain:
        return None
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    src = str(run_path)
    notes = warn_notes(pressure_notes(run.pressures, unit=pressure_unit, source=src,
                                      robot=robot), PressureUnitWarning)
    notes += warn_notes(base_wrench_notes(run.wrenches, robot, source=src), PlausibilityWarning)
    names = run.names
    kernel_cpu = run.cpu.get("estimate", 0.0)
    return EstimateSummary(
        n_samples=run.rows, n_estimated=run.rows,
        status_counts={names[c]: k for c, k in sorted(run.counts.items())},
        elapsed=time.perf_counter() - t_start, estimate_time=kernel_cpu / workers,
        output=Path(out_path), shape_output=None, problems=(), startup_time=startup,
        warnings=Notices.wrap(NoticeKind.PLAUSIBILITY, notes), stages=dict(run.cpu))


class _Run:
    """The state of one streamed file: the blocks in flight, stage by stage, and what is
    added up over the blocks (rows, status counts, plausibility tallies, CPU seconds)."""

    def __init__(self, pool, workers, f, robot, header, factor, tip_frame, progress, size):
        from ..rod import Status

        self.pool, self.f, self.robot, self.header, self.factor = pool, f, robot, header, factor
        self.tip_frame, self.progress, self.size = tip_frame, progress, size
        self.workers = workers
        self.names = {int(s): status_name(int(s)) for s in Status}
        self.codes = np.array(sorted(self.names), dtype=np.int64)
        self.labels = [self.names[int(c)] for c in self.codes]
        self.no_root = int(Status.NO_STRETCH_ROOT)
        self.parsing: deque[_Block] = deque()
        self.estimating: deque[_Block] = deque()
        self.formatting: deque[_Block] = deque()
        self.exhausted = False
        self.rows = 0
        self.bytes_parsed = 0
        self.t_last = -np.inf
        self.counts: dict[int, int] = {}
        self.pressures, self.wrenches = PressureTally(), WrenchTally()
        self.cpu: dict[str, float] = {}
        self.kernel = None
        self.first = True

    def feed(self, chunks: BlockReader, ahead: int | None = None) -> None:
        """Hand out the parse of the next blocks, up to ``ahead`` (default one a thread) ahead
        of the estimation."""
        ahead = self.workers + 1 if ahead is None else ahead
        while not self.exhausted and len(self.parsing) < ahead:
            chunk = chunks.read()
            if chunk is None:
                self.exhausted = True
                return
            size = len(chunk)  # the task gives the buffer back when done with it
            task = self.pool.submit(_timed, self.cpu, "parse", _parse, chunks, chunk, self.header, self.factor,
                                    self.robot)
            self.parsing.append(_Block(task, size))

    def load_kernels(self, rtol, atol) -> None:
        """Import numba and load the compiled kernels (from the cache), on this thread."""
        from ..io.csvfast import format_rows, plan_rows
        from ..rod.forward import RowKernel
        from ..rod.tolerances import DEFAULT_ATOL, DEFAULT_RTOL

        self.kernel = RowKernel(self.robot, rtol=DEFAULT_RTOL if rtol is None else rtol,
                                atol=DEFAULT_ATOL if atol is None else atol)
        out = self.kernel.outputs(1)
        self.kernel.run(np.zeros((1, 6)), np.zeros((1, 3)), out, 0, 1)
        format_rows(plan_rows([np.zeros(1), np.zeros(1, dtype=np.int64)]), 0, 1)

    def drive(self, chunks) -> None:
        """Move the blocks through the stages until the file is written. Each stage waits
        for the oldest block of the one before; two blocks are kept in the estimation and
        formatting stages, so the pool always has work queued while this thread waits."""
        while True:
            self.feed(chunks)
            if self.parsing and len(self.estimating) < 2:
                self._estimate(self.parsing.popleft())
            upstream = bool(self.parsing) or not self.exhausted
            if self.estimating and (len(self.estimating) >= 2 or not upstream):
                self._format(self.estimating.popleft())
            if self.formatting and (len(self.formatting) >= 2 or not (upstream or self.estimating)):
                self._write(self.formatting.popleft())
            if self.exhausted and not (self.parsing or self.estimating or self.formatting):
                break
        if self.rows == 0:
            raise NotPlain("no data rows")  # the whole-file reader says so

    def _estimate(self, b: _Block) -> None:
        t, Wm, Pm, pressures, wrenches = b.task.result()
        self.bytes_parsed += b.size
        n = len(t)
        if n == 0:
            return
        if not t[0] > self.t_last:
            raise NotPlain("time does not increase across blocks")
        self.t_last = t[-1]
        b.start, b.n, self.rows = self.rows, n, self.rows + n
        self.pressures = self.pressures + pressures
        if wrenches.first is not None:  # the block's row numbers -> the file's
            row, line, k, value = wrenches.first
            wrenches = WrenchTally(wrenches.rows, (row + b.start, line + b.start, k, value))
        self.wrenches = self.wrenches + wrenches
        b.inputs, b.out = t, self.kernel.outputs(n)
        run = self.kernel.run
        b.tasks = [self.pool.submit(_timed, self.cpu, "estimate", run, Wm, Pm, b.out, lo, min(n, lo + TASK_ROWS))
                   for lo in range(0, n, TASK_ROWS)]
        self.estimating.append(b)

    def _format(self, b: _Block) -> None:
        from ..io.csvfast import Labels, format_rows, plan_rows

        for task in b.tasks:
            task.result()
        t, out = b.inputs, b.out
        codes, k = np.unique(out.status, return_counts=True)
        for c, m in zip(codes.tolist(), k.tolist()):
            self.counts[c] = self.counts.get(c, 0) + m
        self.pressures = self.pressures + PressureTally(no_root=self.counts_of(codes, k, self.no_root))
        # the status names as their dictionary (what labels_column gives, without pyarrow)
        status = out.status.astype(np.int64)
        plain = estimate_columns(t, out.contact, out.tip_wrench, status,
                                 tip_frame=out.tip_frame if self.tip_frame else None)
        cols = {}
        for name, col in plain.items():
            cols[name] = col
            if name == "status":
                cols[STATUS_NAME_COLUMN] = Labels(np.searchsorted(self.codes, status), self.labels)
        if self.first:
            from ..io.arrow import csv_header

            self.f.write(csv_header(list(cols)))
            self.first = False
        plan = plan_rows(list(cols.values()))
        if plan is None:  # not for these columns; kept correct all the same
            raise RuntimeError("the compiled CSV writer refused the estimator columns")
        n = len(t)
        b.tasks = [self.pool.submit(_timed, self.cpu, "format", format_rows, plan, lo, min(n, lo + FORMAT_ROWS))
                   for lo in range(0, n, FORMAT_ROWS)]
        b.inputs = b.out = None
        self.formatting.append(b)

    @staticmethod
    def counts_of(codes: np.ndarray, counts: np.ndarray, code: int) -> int:
        hit = codes == code
        return int(counts[hit][0]) if hit.any() else 0

    def _write(self, b: _Block) -> None:
        for task in b.tasks:
            self.f.write(task.result())
        b.tasks = []
        if self.progress is not None:
            done = b.start + b.n
            self.progress(done, max(self.rows, int(self.rows * self.size / max(self.bytes_parsed, 1))))
