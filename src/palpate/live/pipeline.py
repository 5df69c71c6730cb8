"""The live loop: source → the stage's streaming estimator
(:func:`palpate.estimation.sample_estimator`) → sink, one sample at a time.

Latency is measured per row from the packet's arrival (kernel receive timestamp where
available) to two moments: the estimate being ready (the ``latency_us`` column, known
before the row is written) and ``write`` having returned (kept in
:attr:`LiveStats.written_ns`, for the benchmark). The file is flushed at least every
``flush_interval`` seconds, so a crash loses at most that much.
"""

from __future__ import annotations

import gc
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from ..io.columns import BASE_COLUMNS, ESTIMATE_COLUMNS, PRESSURE_COLUMNS
from .sources import LiveSample, Source

__all__ = ["LIVE_COLUMNS", "CsvSink", "LiveStats", "LivePipeline", "FrameCallback"]

#: latencies kept for a status display (a ring, so the loop does one store per row)
RECENT = 1024

#: columns of a live estimate file: the estimate columns, then the live ones, then the
#: inputs as estimated (so the file is also a run file for ``palpate estimate``)
LIVE_COLUMNS = (*ESTIMATE_COLUMNS, "status_name", "rdt_sequence", "latency_us", "flags",
                "pressure_age_us", *PRESSURE_COLUMNS, *BASE_COLUMNS)

#: called with (sample, estimate) at most every ``frame_interval`` s; must not block
FrameCallback = Callable[[LiveSample, object], None]


class CsvSink:
    """A CSV file written row by row as estimates come (not atomic: a crash keeps what was flushed).

    The file is created with the first row: a run that never receives a sample leaves no
    file behind (and, with ``force``, an existing file untouched) rather than a header alone.

    Parameters
    ----------
    path
        Output file; refused if it exists unless ``force``.
    columns
        Header names.
    """

    #: bytes buffered between flushes (about 3 s of rows at 1 kHz)
    BUFFER = 1 << 20

    def __init__(self, path: str | Path, columns: Sequence[str] = LIVE_COLUMNS, *, force: bool = False):
        from ..io.errors import OutputExistsError

        p = Path(path)
        if p.is_dir():
            raise IsADirectoryError(f"{p}: is a directory, expected an output file name")
        if p.exists() and not force:
            raise OutputExistsError(p)
        p.parent.mkdir(parents=True, exist_ok=True)
        self.path = p
        self.header = ",".join(columns) + "\n"
        self.rows = 0
        self.f: IO[bytes] | None = None
        self._closed = False

    def _open(self) -> IO[bytes]:
        if self._closed:
            raise ValueError(f"{self.path}: the live file is closed")
        # a large buffer: rows are copied into it, and the loop flushes it between packets
        # (a small one would write to the OS in the middle of some rows)
        f = open(self.path, "wb", buffering=self.BUFFER)  # noqa: SIM115
        f.write(self.header.encode("utf-8"))
        self.f = f
        return f

    def write(self, line: str) -> None:
        """Append one row (text ending in a newline)."""
        self.write_bytes(line.encode("utf-8"))

    def write_bytes(self, row) -> None:
        """Append one row given as bytes (or a buffer of them, e.g. a memoryview), newline included."""
        f = self.f
        if f is None:
            f = self._open()
        f.write(row)
        self.rows += 1

    def flush(self) -> None:
        if self.f is not None:
            self.f.flush()

    def close(self) -> None:
        f, self.f = self.f, None
        self._closed = True
        if f is not None:
            f.flush()
            f.close()

    @property
    def written(self) -> bool:
        """Whether the file exists because at least one row was written."""
        return self.rows > 0


@dataclass
class LiveStats:
    """Counters of a live run, updated in place by the loop (safe to read from another thread).

    ``written_ns`` holds, per row, packet arrival → ``write`` returned [ns];
    ``ready_ns`` arrival → estimate ready [ns]. ``recent_us`` is a ring of the last
    1024 written latencies [µs] (row ``i`` at ``i % 1024``) for a status display: see
    :meth:`recent_latency`.
    """

    rows: int = 0
    estimated: int = 0
    failed: int = 0
    started: float = 0.0
    elapsed: float = 0.0
    stop_reason: str = ""
    view_frames: int = 0
    written_ns: list[int] = field(default_factory=list)
    ready_ns: list[int] = field(default_factory=list)
    recent_us: np.ndarray = field(default_factory=lambda: np.full(RECENT, np.nan))

    def recent_latency(self) -> tuple[float, float]:
        """Median and p99 [µs] of the last (up to) 1024 written latencies (NaN if none);
        about 20 µs, cheap enough to call from the loop."""
        n = min(self.rows, RECENT)
        if n == 0:
            return math.nan, math.nan
        a = self.recent_us[:n] if n < RECENT else self.recent_us
        k50, k99 = n // 2, min(n - 1, (99 * n) // 100)
        part = np.partition(a, (k50, k99))
        return float(part[k50]), float(part[k99])

    def latency_summary(self) -> dict[str, float]:
        """Median, p99 and max [µs] of arrival → written, over all rows (NaN if none)."""
        if not self.written_ns:
            return dict(median=math.nan, p99=math.nan, max=math.nan, n=0)
        a = np.asarray(self.written_ns, dtype=float) / 1e3
        return dict(median=float(np.median(a)), p99=float(np.percentile(a, 99)),
                    max=float(a.max()), n=len(a))


class LivePipeline:
    """Estimate every sample of a source as it comes and write it.

    Parameters
    ----------
    source
        A :class:`~palpate.live.sources.Source` (not yet opened).
    estimator
        The estimation stage's streaming estimator (:func:`palpate.estimation.sample_estimator`:
        the robot's set-up tables, then :class:`palpate.rod.Estimator`), or anything with
        ``update(t, pressures, base_wrench)``.
    sink
        A :class:`CsvSink` (or anything with ``write(line)``, ``flush()``, ``close()``; a
        ``write_bytes(row)`` is used instead of ``write`` where there is one).
    duration
        Stop after this many seconds [s] (None: no limit).
    max_samples
        Stop after this many rows (None: no limit).
    idle_timeout
        Stop when no packet came for this long [s] (a sender that died).
    start_timeout
        Stop when the first packet has not come after this long [s].
    on_frame
        View callback, called at most every ``frame_interval`` seconds; it must not block
        (the viewer drops frames, never samples).
    flush_interval
        Flush the sink at least this often [s].
    on_status
        Status display callback (no arguments), called by the loop itself between
        packets at most every ``status_interval`` seconds. It must be quick (a line
        written to a terminal): a display in a thread of its own would hold the GIL
        while it renders, and delay whichever packet came meanwhile by milliseconds.
    """

    def __init__(self, source: Source, estimator, sink, *, duration: float | None = None,
                 max_samples: int | None = None, idle_timeout: float = 2.0,
                 start_timeout: float = 10.0, on_frame: FrameCallback | None = None,
                 frame_interval: float = 1 / 30, flush_interval: float = 0.5,
                 on_status: Callable[[], None] | None = None, status_interval: float = 0.25):
        self.source, self.est, self.sink = source, estimator, sink
        self.duration = duration
        self.max_samples = max_samples
        self.idle_timeout = idle_timeout
        self.start_timeout = start_timeout
        self.on_frame = on_frame
        self.frame_interval = frame_interval
        self.flush_interval = flush_interval
        self.on_status = on_status
        self.status_interval = status_interval
        self.stats = LiveStats()
        self._names: dict[int, np.ndarray] = {}

    def _status_name(self, code: int) -> np.ndarray:
        """The status text of ``code`` as uint8 (:func:`palpate.live.rowfmt.name_bytes`), kept."""
        name = self._names.get(code)
        if name is None:
            from ..rod import Status
            from .rowfmt import name_bytes

            name = self._names[code] = name_bytes(Status.describe(code))
        return name

    def run(self, stop: threading.Event | None = None) -> LiveStats:
        """Run until the duration, the sample count, an idle sender, the end of the source,
        ``stop`` being set or Ctrl-C; the sink is flushed and closed in every case."""
        st = self.stats
        src, sink = self.source, self.sink
        est = self.est
        # the row is formatted in compiled code into ``row`` (rowfmt); no object per value
        from .rowfmt import ROW_CAPACITY, format_live_row

        row = np.empty(ROW_CAPACITY, dtype=np.uint8)
        row_view, scratch = memoryview(row), np.empty(1)
        nan3, nan6 = np.full(3, math.nan), np.full(6, math.nan)
        write_bytes = getattr(sink, "write_bytes", None)
        if write_bytes is None:
            def write_bytes(b, _w=sink.write):
                _w(bytes(b).decode("ascii"))
        self._status_name(0)
        format_live_row(row, 0.0, nan3, nan6, 0, self._names[0], 0, 0, 0, 0.0, nan3, nan6, scratch)  # load the kernel
        # Estimator.update_in_place: no allocation per sample; any other estimator: update()
        update, in_place = est.update, getattr(est, "update_in_place", None)
        clock = time.monotonic
        now_ns = time.time_ns
        bad_input = 1  # Status.BAD_INPUT: rows that are not estimated (see flags)
        written, ready, recent = st.written_ns, st.ready_ns, st.recent_us
        ring = RECENT - 1
        names = self._names
        max_rows = self.max_samples if self.max_samples is not None else math.inf
        is_set = stop.is_set if stop is not None else (lambda: False)
        on_frame, frame_interval = self.on_frame, self.frame_interval
        on_status = self.on_status
        next_status = -math.inf if on_status is not None else math.inf
        t_start = clock()
        st.started = time.time()
        end = t_start + self.duration if self.duration is not None else math.inf
        last_packet = None
        last_flush = t_start
        next_frame = t_start
        reason = ""
        gc_was = _quiet_gc()
        try:
            src.open()
            while True:
                # between packets: checks and the periodic flush, before waiting for the next
                if is_set():
                    reason = "stopped"
                    break
                now = clock()
                if now >= end:
                    reason = "duration"
                    break
                if st.rows >= max_rows:
                    reason = "count"
                    break
                if src.exhausted:
                    reason = "end of source"
                    break
                if now - last_flush >= self.flush_interval:
                    sink.flush()
                    last_flush = now = clock()
                if now >= next_status:
                    on_status()
                    now = clock()
                    next_status = now + self.status_interval
                limit = self.idle_timeout if last_packet is not None else self.start_timeout
                since = now - (last_packet if last_packet is not None else t_start)
                if since >= limit:
                    reason = (f"no packet for {limit:g} s" if last_packet is not None
                              else f"no packet within {limit:g} s of the start")
                    break
                s = src.read(min(0.1, end - now, limit - since, self.flush_interval - (now - last_flush)))
                if s is None:
                    continue
                # the path from here to the row written is what latency_us measures: keep it lean
                if s.estimate:
                    if in_place is not None:
                        code = in_place(s.t, s.pressures, s.base_wrench)
                        out = est
                    else:
                        out = update(s.t, s.pressures, s.base_wrench)
                        code = int(out.status)
                    contact, tipw = out.contact, out.tip_wrench
                    st.estimated += 1
                    if code:
                        st.failed += 1
                else:
                    out = None
                    code = bad_input
                    contact, tipw = nan3, nan6
                t_ready = now_ns()
                lat = t_ready - s.arrival_ns
                name = names.get(code)
                if name is None:
                    name = self._status_name(code)
                # the columns of LIVE_COLUMNS, each float the shortest text that reads back to
                # the same double (bit for bit with offline)
                n = format_live_row(row, s.t, contact, tipw, code, name, s.sequence, lat, s.flags,
                                    s.pressure_age, s.pressures, s.base_wrench, scratch)
                write_bytes(row_view[:n])
                done = now_ns() - s.arrival_ns
                recent[st.rows & ring] = done / 1e3
                st.rows += 1
                ready.append(lat)
                written.append(done)
                if on_frame is not None and out is not None:
                    last_packet = clock()
                    if last_packet >= next_frame:
                        next_frame = last_packet + frame_interval
                        st.view_frames += 1
                        on_frame(s, _snapshot(s.t, out, code) if out is est else out)
                else:
                    last_packet = clock()
        except KeyboardInterrupt:
            reason = "interrupted"
        finally:
            try:
                src.close()
            finally:
                sink.close()
                st.elapsed = clock() - t_start
                st.stop_reason = reason or "error"
                _restore_gc(gc_was)
        return st


def _snapshot(t: float, est, code: int):
    """A SampleEstimate copied out of an estimator's in-place outputs (for a view frame)."""
    from ..rod import SampleEstimate, Status

    shape = None if est.shape_s is None else est.shape.copy()
    return SampleEstimate(t, est.contact.copy(), est.tip_wrench.copy(), est.tip_frame.copy(), Status(code), shape)


def _quiet_gc() -> tuple[int, int, int]:
    """Move everything alive at the start out of the collector's way (``gc.freeze``) and make
    young collections rarer, so a collection does not land between a packet and its row
    (the benchmark counts 0 collections in 20,000 rows). The loop itself creates no
    reference cycles. Returns the thresholds to restore."""
    was = gc.get_threshold()
    gc.freeze()  # O(1); no collect first: a full one takes ~100 ms with numba loaded
    gc.set_threshold(max(was[0], 50_000), was[1], was[2])
    return was


def _restore_gc(was: tuple[int, int, int]) -> None:
    gc.unfreeze()
    gc.set_threshold(*was)
