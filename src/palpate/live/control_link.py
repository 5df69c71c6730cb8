"""A pressure-commanding controller on a live stream: samples in, pump commands out (docs/control.md §8).

:func:`run_control` reads :class:`~palpate.live.sources.LiveSample`s from a source (a
Net F/T with its pressure lines, :class:`~palpate.live.sources.NetFTSource`), hands each
to the controller and sends the command it returns to the pump through a
:class:`CommandSender`, a socket connected to the one configured pump address (nothing
is ever sent elsewhere). The controller is duck-typed (``start(t)``, ``tick(now)``,
``update(t, base, pressures)`` returning an object with ``command``; ``command``): the
live layer does not import :mod:`palpate.control`. The watchdog is ticked at least every
``period`` s, sample or not, on the samples' own clock (kernel arrival times), so a
sensor silent for the controller's watchdog time vents it; the vent command is then
repeated every period until the loop ends.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["CommandSender", "ControlRunStats", "run_control"]


class CommandSender:
    """UDP command lines ``t,p1,p2,p3`` [Pa] to the pump at ``pump`` = ``(host, port)`` only.

    The socket is connected: the kernel sends to that address alone (and drops datagrams
    from any other). ``bind_host`` is the local address the pump sees as the sender.
    """

    def __init__(self, pump: tuple[str, int], *, bind_host: str = "127.0.0.1"):
        self.pump = pump
        self.sent = 0
        self.errors = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((bind_host, 0))
            self.sock.connect(pump)
        except OSError as err:
            self.sock.close()
            raise OSError(f"cannot open the command socket to the pump {pump[0]}:{pump[1]}: "
                          f"{err.strerror or err}") from None
        self.address = self.sock.getsockname()

    def send(self, t: float, command) -> bool:
        """Send one line; False (counted in ``errors``) if the kernel refused it."""
        a, b, c = (float(v) for v in command)
        try:
            self.sock.send(f"{float(t)!r},{a!r},{b!r},{c!r}\n".encode())
        except OSError:  # e.g. ICMP port unreachable from an earlier send: the pump is not up
            self.errors += 1
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> CommandSender:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class ControlRunStats:
    """What :func:`run_control` did.

    ``step_ns`` holds the controller's compute time per update [ns]; ``vent_silence`` the
    sensor silence [s] at which the watchdog vented (NaN: it did not); ``vent_t`` when
    the controller vented or finished [s, the samples' clock].
    """

    samples: int = 0
    updates: int = 0
    skipped: int = 0
    ticks: int = 0
    elapsed: float = 0.0
    stop_reason: str = ""
    vent_silence: float = math.nan
    vent_t: float = math.nan
    step_ns: list[int] = field(default_factory=list)


def run_control(source, controller, sender: CommandSender, *, done: Callable[[], bool],
                on_row: Callable | None = None, period: float = 1e-3, max_time: float = 60.0,
                start_timeout: float = 10.0, after: float = 0.05,
                stop: threading.Event | None = None) -> ControlRunStats:
    """Run ``controller`` on ``source`` (opened by the caller) until ``done()`` has been
    true for ``after`` s, ``stop`` is set, or ``max_time`` s have passed.

    ``on_row(sample, output or None, step_ns)`` is called for every sample (the run
    file's row). Bounded: at most ``max_time / period`` waits plus one per sample, and
    ``max_time`` of wall time.
    """
    if not (period > 0 and max_time > 0 and start_timeout > 0):
        raise ValueError("period, max_time and start_timeout must be positive")
    st = ControlRunStats()
    stop = stop or threading.Event()
    t_wall = time.monotonic()
    s = source.read(start_timeout)
    while s is not None and not s.estimate and time.monotonic() - t_wall < start_timeout:
        if on_row is not None:  # no pressure line yet: written, not estimated
            on_row(s, None, 0)
        st.samples += 1
        st.skipped += 1
        s = source.read(start_timeout)
    if s is None or not s.estimate:
        st.stop_reason = "no sample"
        st.elapsed = time.monotonic() - t_wall
        return st
    # the samples' clock: t = (arrival - first arrival), time.time_ns based
    clock0 = s.arrival_ns - round(s.t * 1e9)
    controller.start(s.t)
    end_wall = time.monotonic() + max_time
    end_at = None
    n_max = int(math.ceil(max_time / period)) + 1
    st.stop_reason = "max_time"
    for _ in range(n_max * 4):
        now = (time.time_ns() - clock0) * 1e-9
        out = None
        was_done = done()
        last = controller.last_sample_t
        at = now if s is None else s.t
        out = controller.tick(at)  # the watchdog: silence up to now (or to this arrival)
        if out is not None and last is not None:
            st.vent_silence = at - last
        ns = 0
        if s is None:
            st.ticks += 1
        else:
            st.samples += 1
            if out is None and s.estimate:
                t0 = time.perf_counter_ns()
                out = controller.update(s.t, s.base_wrench, s.pressures)
                ns = time.perf_counter_ns() - t0
                st.updates += 1
                st.step_ns.append(ns)
            elif out is None:
                st.skipped += 1
            if on_row is not None:
                on_row(s, out, ns)
        if out is not None:
            sender.send(now, out.command)
        elif was_done:  # vented or finished: the pump hears the vent every period
            sender.send(now, controller.command)
        if not was_done and done():
            st.vent_t = at
        if end_at is None and done():
            end_at = now + after
        if stop.is_set():
            st.stop_reason = "stopped"
            break
        if end_at is not None and now >= end_at:
            st.stop_reason = "done"
            break
        if time.monotonic() >= end_wall:
            break
        s = source.read(period)
    st.elapsed = time.monotonic() - t_wall
    return st
