"""Where live samples come from: the :class:`Source` interface and the built-in sources.

- :class:`NetFTSource`: an ATI Net F/T over RDT (UDP) for the base reading, paired with
  a :class:`PressureListener` (UDP text lines ``t,p1,p2,p3``);
- :class:`ReplaySource`: a run file replayed at its own pace (or faster), through the
  same pipeline.

Arrival times are the kernel's receive timestamps (``SO_TIMESTAMPNS``, the
``time.time_ns`` clock) where the platform has them, else the time ``recv`` returned.
Each F/T packet is paired with the latest pressure line that arrived before it: one
``poll`` waits on both sockets, so lines are parsed as they come, and the lines that
came in the same wake-up as an F/T packet are read before it.
"""

from __future__ import annotations

import collections
import math
import select
import socket
import struct
import sys
import time
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..units import pressure_factor
from .flags import Flag
from .rdt import (
    CMD_START,
    CMD_STOP,
    RDT_PORT,
    RECORD_SIZE,
    SEQ_DUPLICATE,
    SEQ_LATE,
    SensorCalibration,
    SequenceTracker,
    encode_request,
    unpack_record,
)

__all__ = ["LiveSample", "SourceStats", "Source", "PressureListener", "NetFTSource",
           "ReplaySource", "DEFAULT_STALE_LIMIT", "parse_endpoint"]

#: a pressure sample older than this [s] is flagged ``PRESSURE_STALE``
DEFAULT_STALE_LIMIT = 0.050
# Python does not name SO_TIMESTAMPNS; 35 on Linux (asm-generic/socket.h, x86 and arm alike)
_TS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform.startswith("linux") else None)
_CMSG_SPACE = socket.CMSG_SPACE(16) if hasattr(socket, "CMSG_SPACE") else 0
_TIMESPEC = struct.Struct("@qq")
_RCVBUF = 4 << 20


@dataclass(slots=True)
class LiveSample:
    """One sample handed to the estimator.

    Attributes
    ----------
    t : float
        Time [s]: since the first packet (Net F/T) or the run's own ``t`` (replay);
        strictly increasing.
    arrival_ns : int
        When the packet arrived, ``time.time_ns()`` clock [ns].
    sequence : int
        ``rdt_sequence`` (Net F/T) or the 0-based data row (replay).
    pressures : (3,) float
        Gauge pressures [Pa].
    base_wrench : (6,) float
        Base reading [N, N·m], base frame, about the sensor origin.
    flags : int
        :class:`~palpate.live.flags.Flag` bits.
    pressure_age : float
        Age of the paired pressure sample at the F/T arrival [s] (NaN: none yet).
    estimate : bool
        False for rows that must not be estimated (duplicate, no pressure yet).
    """

    t: float
    arrival_ns: int
    sequence: int
    pressures: np.ndarray
    base_wrench: np.ndarray
    flags: int = 0
    pressure_age: float = 0.0
    estimate: bool = True


@dataclass
class SourceStats:
    """Counters of a source, updated as packets arrive (read them from any thread)."""

    received: int = 0
    lost: int = 0
    duplicates: int = 0
    reordered: int = 0
    malformed_packets: int = 0
    pressure_lines: int = 0
    malformed_lines: int = 0
    #: lines from a sender other than the configured one (never parsed)
    foreign_lines: int = 0
    stale_pressure: int = 0
    no_pressure: int = 0
    sensor_status: int = 0
    last_error: str = ""
    first_problems: list[str] = field(default_factory=list)

    def note(self, text: str) -> None:
        self.last_error = text
        if len(self.first_problems) < 10:
            self.first_problems.append(text)


@runtime_checkable
class Source(Protocol):
    """What the live pipeline reads from. Implement these four members for your own source.

    ``open`` starts the stream; ``read(timeout)`` returns the next :class:`LiveSample` or
    ``None`` if none came within ``timeout`` seconds; ``exhausted`` is True once no sample
    will ever come again (end of a replay); ``close`` stops the stream and frees its
    sockets or files (it must be safe to call twice). ``stats`` holds the counters.
    """

    stats: SourceStats

    def open(self) -> None: ...

    def read(self, timeout: float) -> LiveSample | None: ...

    @property
    def exhausted(self) -> bool: ...

    def close(self) -> None: ...


def parse_endpoint(text: str, default_port: int | None = None) -> tuple[str, int]:
    """``"HOST:PORT"`` (or ``"HOST"`` with a default port) → ``(host, port)``."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = text, ""
    if not port:
        if default_port is None:
            raise ValueError(f"expected HOST:PORT, got {text!r}")
        return host or "127.0.0.1", default_port
    try:
        p = int(port)
    except ValueError:
        raise ValueError(f"expected HOST:PORT with an integer port, got {text!r}") from None
    if not 0 <= p < 65536:
        raise ValueError(f"port must be in 0..65535, got {p} in {text!r}")
    return (host.strip("[]") or "127.0.0.1"), p


def _udp_socket(timestamps: bool = True) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _RCVBUF)
        if timestamps and _TS is not None:
            s.setsockopt(socket.SOL_SOCKET, _TS, 1)
    except OSError:
        pass
    return s


def _recv(sock: socket.socket, size: int) -> tuple[bytes, int]:
    """One datagram and its arrival time [ns, time.time_ns clock]."""
    data, arrival, _ = _recv_from(sock, size)
    return data, arrival


def _recv_from(sock: socket.socket, size: int) -> tuple[bytes, int, tuple]:
    """One datagram, its arrival time [ns, time.time_ns clock] and its sender ``(host, port)``."""
    if _TS is not None:
        data, anc, _, sender = sock.recvmsg(size, _CMSG_SPACE)
        for level, kind, payload in anc:
            if level == socket.SOL_SOCKET and kind == _TS and len(payload) >= 16:
                sec, nsec = _TIMESPEC.unpack_from(payload)
                return data, sec * 1_000_000_000 + nsec, sender
        return data, time.time_ns(), sender
    data, sender = sock.recvfrom(size)
    return data, time.time_ns(), sender


def _resolve_peer(peer: str | tuple[str, int | None]) -> tuple[str, int | None]:
    """``"HOST"``, ``"HOST:PORT"`` or ``(host, port)`` → ``(IPv4 address, port or None)``."""
    if isinstance(peer, str):
        host, sep, port = peer.rpartition(":")
        host, port = (host, int(port)) if sep and port.isdigit() else (peer, None)
    else:
        host, port = peer
    try:
        return socket.gethostbyname(host.strip("[]")), port
    except OSError as err:
        raise OSError(f"cannot resolve the pressure sender {host!r}: {err.strerror or err}") from None


class PressureListener:
    """UDP text lines ``t,p1,p2,p3`` (one or more per datagram), bound at construction.

    Parameters
    ----------
    host, port
        Address to bind (port 0: any free port; see :attr:`address`).
    unit
        Unit of p1..p3 (converted to Pa, gauge).

    allowed_from
        The only sender whose lines are taken: ``"HOST"`` or ``"HOST:PORT"`` (any port
        of that host when none is given). ``None``: :class:`NetFTSource` sets it to the
        sensor's host; a listener used on its own takes the first sender it hears.

    Lines that are not four comma-separated finite numbers are counted in
    ``stats.malformed_lines`` and flag the next row ``MALFORMED_PRESSURE``. Datagrams
    from any other sender are never parsed: their lines are counted in
    ``stats.foreign_lines`` and flag the next row ``FOREIGN_PRESSURE`` (a spoofed line
    would otherwise steer the estimate, or a controller acting on it).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, unit: str = "Pa",
                 stats: SourceStats | None = None,
                 allowed_from: str | tuple[str, int | None] | None = None):
        #: the accepted sender (IPv4 address, port or None = any port), or None: not set yet
        self.allowed: tuple[str, int | None] | None = None
        if allowed_from is not None:
            self.allowed = _resolve_peer(allowed_from)
        self.factor = pressure_factor(unit)
        self.stats = stats if stats is not None else SourceStats()
        self.sock = _udp_socket()
        try:
            self.sock.bind((host, port))
        except OSError as err:
            self.sock.close()
            raise OSError(f"cannot bind the pressure port {host}:{port}: {err.strerror or err}") from None
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        #: parsed lines not yet paired: (arrival_ns, pressures (3,) Pa)
        self.pending: collections.deque = collections.deque()
        self.pending_flags = 0

    def drain(self, limit: int = 10_000) -> None:
        """Read the datagrams waiting on the socket, at most ``limit`` (default: all queued)."""
        for _ in range(limit):
            try:
                data, arrival, sender = _recv_from(self.sock, 2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as err:
                self.stats.note(f"pressure socket: {err}")
                return
            if not self._accepts(sender):
                self._foreign(data, sender)
                continue
            for line in data.splitlines():
                if line.strip():
                    self._parse(line, arrival)

    def restrict_to(self, peer: str | tuple[str, int | None]) -> None:
        """Take lines only from ``peer`` (``"HOST"``, ``"HOST:PORT"`` or ``(host, port)``)."""
        self.allowed = _resolve_peer(peer)

    def _accepts(self, sender: tuple) -> bool:
        allowed = self.allowed
        if allowed is None:  # used on its own: the first sender heard is the one
            self.allowed = allowed = (sender[0], None)
            self.stats.note(f"pressure lines taken from {sender[0]} only (the first sender)")
        return sender[0] == allowed[0] and (allowed[1] is None or sender[1] == allowed[1])

    def _foreign(self, data: bytes, sender: tuple) -> None:
        n = sum(1 for line in data.splitlines() if line.strip())
        st = self.stats
        st.foreign_lines += n
        self.pending_flags |= Flag.FOREIGN_PRESSURE
        if st.foreign_lines == n:  # the first such datagram is named once
            host, port = self.allowed
            want = host if port is None else f"{host}:{port}"
            st.note(f"{n} pressure line(s) from {sender[0]}:{sender[1]} ignored: only {want} is "
                    "accepted (set the pressure sender with allowed_from / --pressure-from)")

    def _parse(self, line: bytes, arrival: int) -> None:
        parts = line.split(b",")
        try:
            if len(parts) != 4:
                raise ValueError(f"expected 4 comma-separated fields, got {len(parts)}")
            t, a, b, c = map(float, parts)
            if not (math.isfinite(t) and math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
                raise ValueError("non-finite value")
        except ValueError as err:
            self.stats.malformed_lines += 1
            self.pending_flags |= Flag.MALFORMED_PRESSURE
            self.stats.note(f"malformed pressure line {line[:60]!r}: {err}")
            return
        self.stats.pressure_lines += 1
        f = self.factor
        # python floats times the factor: the same IEEE products as the numpy array would give
        self.pending.append((arrival, np.array((a * f, b * f, c * f))))

    def latest_before(self, arrival_ns: int, current):
        """Pop lines that arrived by ``arrival_ns``; return the latest (or ``current``)."""
        q = self.pending
        while q and q[0][0] <= arrival_ns:
            current = q.popleft()
        return current

    def close(self) -> None:
        self.sock.close()


class NetFTSource:
    """An ATI Net F/T (or :mod:`palpate.live.simulator`) streaming RDT records over UDP.

    Parameters
    ----------
    host, port
        The sensor (default port 49152).
    pressure
        The pressure listener; bind it before :meth:`open` (which sends the start request)
        so no early line is missed. ``None``: pressures are all zero (flag-free).
    calibration
        Counts → SI and the sensor → base transform.
    stale_limit
        Pressure age [s] above which a row is flagged ``PRESSURE_STALE``.
    sample_count
        Records to request (0 = until stopped).
    """

    def __init__(self, host: str, port: int = RDT_PORT, *, pressure: PressureListener | None = None,
                 calibration: SensorCalibration | None = None,
                 stale_limit: float = DEFAULT_STALE_LIMIT, sample_count: int = 0):
        if not (stale_limit > 0):
            raise ValueError(f"stale_limit must be > 0 s; got {stale_limit}")
        self.host, self.port = host, port
        self.pressure = pressure
        if pressure is not None and pressure.allowed is None:
            pressure.restrict_to(host)  # the pressure lines come from the sensor's host
        self.stats = pressure.stats if pressure is not None else SourceStats()
        self.cal = calibration or SensorCalibration()
        self.stale_ns = int(stale_limit * 1e9)
        self.sample_count = sample_count
        self.tracker = SequenceTracker()
        self.sock: socket.socket | None = None
        self._t0: int | None = None
        self._last_t = -math.inf
        self._pflags = 0
        self._latest = None
        self._zero_p = np.zeros(3)
        self._nan_p = np.full(3, np.nan)

    @property
    def exhausted(self) -> bool:
        return False

    def open(self) -> None:
        s = _udp_socket()
        try:
            s.connect((self.host, self.port))
            s.send(encode_request(CMD_START, self.sample_count))
        except OSError:
            s.close()
            raise
        s.setblocking(False)
        self.sock = s
        # one poll over both sockets: pressure lines are taken in while waiting for the
        # F/T packet, not after it arrived
        self._poll = select.poll()
        self._poll.register(s.fileno(), select.POLLIN)
        self._pfd = -1
        if self.pressure is not None:
            self._pfd = self.pressure.sock.fileno()
            self._poll.register(self._pfd, select.POLLIN)
        self._sent_start = time.monotonic()

    #: resend the start request this often [s] until the first record arrives (a sensor
    #: or simulator that was not listening yet never saw the first one)
    START_RETRY = 0.5

    def read(self, timeout: float) -> LiveSample | None:
        s = self.sock
        if s is None:
            raise RuntimeError("NetFTSource.read before open()")
        clock = time.monotonic
        deadline = clock() + timeout
        poll, pfd = self._poll.poll, self._pfd
        while True:
            now = clock()
            remaining = deadline - now
            # past the deadline, look once more without waiting: a process that was
            # descheduled past it must not report silence while packets wait (a
            # controller's watchdog would vent on a sensor that was on time)
            last_look = remaining <= 0
            if last_look:
                remaining = 0.0
            if self._t0 is None:
                if now - self._sent_start >= self.START_RETRY:
                    self._sent_start = now
                    try:
                        s.send(encode_request(CMD_START, self.sample_count))
                    except OSError:
                        pass
                remaining = min(remaining, self.START_RETRY)
            ready = poll(math.ceil(remaining * 1000))
            if not ready:
                if last_look:
                    return None
                continue
            if len(ready) == 1 and ready[0][0] == pfd:
                # a line alone: take one datagram, the next poll tells whether more wait
                # (cheaper than reading until EAGAIN)
                self.pressure.drain(1)
                continue
            if len(ready) == 2:  # an F/T packet too: every line before it must be in first
                self.pressure.drain()
            try:
                data, arrival = _recv(s, 64)
            except (BlockingIOError, InterruptedError):
                continue
            except ConnectionRefusedError:  # nobody listens at the sensor address (yet)
                time.sleep(min(remaining, 0.01))
                continue
            if len(data) != RECORD_SIZE:
                self.stats.malformed_packets += 1
                self._pflags |= Flag.MALFORMED_PACKET
                self.stats.note(f"malformed RDT packet of {len(data)} bytes (expected {RECORD_SIZE})")
                continue
            return self._sample(unpack_record(data), arrival)

    def _sample(self, rec: tuple, arrival: int) -> LiveSample:
        st = self.stats
        st.received += 1
        flags = self._pflags
        self._pflags = 0
        tr = self.tracker
        outcome, gap = tr.observe(rec[0])
        estimate = True
        if gap or outcome:
            st.lost, st.duplicates, st.reordered = tr.lost, tr.duplicates, tr.reordered
            if gap:
                flags |= Flag.LOST_BEFORE
            if outcome == SEQ_DUPLICATE:
                flags |= Flag.DUPLICATE
                estimate = False
            elif outcome == SEQ_LATE:
                flags |= Flag.LATE
        if rec[2]:
            flags |= Flag.SENSOR_STATUS
            st.sensor_status += 1
        pl = self.pressure
        age = 0.0
        if pl is not None:
            # read() took in every line that had come by the poll that saw this packet
            if pl.pending_flags:
                flags |= pl.pending_flags
                pl.pending_flags = 0
            q = pl.pending
            if q and q[0][0] <= arrival:
                latest = q.popleft()
                while q and q[0][0] <= arrival:
                    latest = q.popleft()
                self._latest = latest
            latest = self._latest
            if latest is None:
                flags |= Flag.NO_PRESSURE
                st.no_pressure += 1
                estimate = False
                p = self._nan_p
                age = math.nan
            else:
                age_ns = arrival - latest[0]
                age = age_ns * 1e-9
                p = latest[1]
                if age_ns > self.stale_ns:
                    flags |= Flag.PRESSURE_STALE
                    st.stale_pressure += 1
        else:
            p = self._zero_p
        if self._t0 is None:
            self._t0 = arrival
        t = (arrival - self._t0) * 1e-9
        if not t > self._last_t:
            t = math.nextafter(self._last_t, math.inf)
        self._last_t = t
        return LiveSample(t, arrival, rec[0], p, self.cal.to_si(rec[3:]), int(flags), age, estimate)

    def close(self) -> None:
        s, self.sock = self.sock, None
        if s is not None:
            try:
                s.send(encode_request(CMD_STOP))
            except OSError:
                pass
            s.close()
        if self.pressure is not None:
            self.pressure.close()


class ReplaySource:
    """A run replayed through the live pipeline.

    Parameters
    ----------
    t : (N,) float
        Sample times [s], strictly increasing.
    pressures : (N, 3), base_wrench : (N, 6)
        Inputs [Pa], [N, N·m].
    speed
        Playback speed (1 = the run's own pace, 2 = twice as fast, 0 = as fast as possible).
    """

    def __init__(self, t, pressures, base_wrench, *, speed: float = 1.0):
        if not (speed >= 0 and math.isfinite(speed)):
            raise ValueError(f"speed must be a finite number >= 0; got {speed}")
        self.t = np.asarray(t, dtype=float)
        self.p = np.ascontiguousarray(pressures, dtype=float)
        self.w = np.ascontiguousarray(base_wrench, dtype=float)
        self.speed = speed
        self.stats = SourceStats()
        self._i = 0
        self._start: float | None = None

    @classmethod
    def from_run(cls, run, *, speed: float = 1.0) -> ReplaySource:
        """From a :class:`palpate.io.RunData` (bad rows replay as NaN: status bad_input)."""
        return cls(run.t, run.pressures, run.base_wrench, speed=speed)

    @property
    def exhausted(self) -> bool:
        return self._i >= len(self.t)

    def open(self) -> None:
        self._start = time.monotonic()

    def read(self, timeout: float) -> LiveSample | None:
        i = self._i
        if i >= len(self.t):
            return None
        if self._start is None:
            self._start = time.monotonic()
        if self.speed > 0:
            due = self._start + (self.t[i] - self.t[0]) / self.speed
            wait = due - time.monotonic()
            if wait > timeout:
                time.sleep(max(timeout, 0.0))
                return None
            if wait > 0:
                time.sleep(wait)
        self._i = i + 1
        self.stats.received += 1
        return LiveSample(float(self.t[i]), time.time_ns(), i, self.p[i], self.w[i])

    def close(self) -> None:
        self._i = len(self.t)
