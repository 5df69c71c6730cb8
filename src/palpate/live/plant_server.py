"""A live plant on UDP: pressure commands in, RDT records and pressure lines out (docs/control.md §8).

:class:`PlantServer` serves any plant with the control loop's ``step(command, dt)``
(``palpate.control.loop.Plant``; the twin's fixed phantom in ``palpate sim-plant``) like
a rig: a Net F/T that streams RDT records once a client sends the start request (the
codec of :mod:`.rdt`, as :mod:`.simulator` does), a pressure transmitter that sends
``t,p1,p2,p3`` lines [Pa] to the controller, and a pump that takes ``t,p1,p2,p3``
command lines [Pa] on a UDP port. Commands are read by a
:class:`~palpate.live.sources.PressureListener` (the same parser): only the configured
controller's lines are taken; others are counted (``foreign``) and never applied.

The plant is stepped at most ``step_rate`` times a second, by the time that really
passed (so the pump's lag runs in real time), at most ``max_dt``; the sensor (a forked
process: the solver holds the GIL) sends the latest reading every ``1 / rate`` s (a reading repeats until the next
equilibrium is solved: the twin's solve is slower than a Net F/T's sampling); after a
lost equilibrium nothing is sent until the next one (lost samples). ``silent_after`` [s] stops the sending while the
plant goes on taking commands: the lost-packet case of the controller's watchdog.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import socket
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from .rdt import CMD_START, CMD_STOP, RDTError, SensorCalibration, decode_request, encode_record
from .sources import PressureListener, SourceStats

__all__ = ["PlantReport", "PlantServer"]


@dataclass
class PlantReport:
    """What a :meth:`PlantServer.serve` did (counters; the command log for the tests).

    ``commands`` is the list of (``time.time_ns`` arrival [ns], command (3,) [Pa]) taken,
    at most ``PlantServer.LOG`` of them; ``last_sent_ns`` the send time of the last RDT
    record [ns, ``time.time_ns`` clock]; ``dt_max`` the largest plant step [s].
    """

    started: bool = False
    steps: int = 0
    records: int = 0
    pressure_lines: int = 0
    lost_equilibria: int = 0
    late_steps: int = 0
    dt_max: float = 0.0
    stop_requests: int = 0
    silent: bool = False
    last_sent_ns: int = 0
    commands: list = field(default_factory=list)
    command_stats: SourceStats = field(default_factory=SourceStats)
    stop_reason: str = ""
    realtime: bool = False


class PlantServer:
    """Serve ``plant`` on loopback as a Net F/T + pressure transmitter + pump.

    Parameters
    ----------
    plant
        ``step(command (3,) [Pa], dt [s]) -> (t, base (6,) or None, pressures (3,) or None)``.
    initial_command : (3,) [Pa]
        The pump's command before any line came (the vent pressure).
    host, port
        Where the RDT requests are taken (port 0: any free port; :attr:`address`).
    command_port
        UDP port on ``host`` for the command lines (:attr:`command_address`).
    command_from
        The only sender whose commands are applied: ``"HOST"`` or ``"HOST:PORT"``.
    pressure_to
        ``(host, port)``: where the measured-pressure lines go (None: not sent).
    calibration
        SI → counts of the records (the inverse of the client's).
    rate
        Records (and pressure lines) per second [Hz].
    step_rate
        The most plant steps per second [Hz] (fewer: CPU left to the sender, whose
        records must not stall behind the solves; measured: 500 steps/s left gaps of
        20 ms between records under load).
    max_dt
        Longest plant step [s] (a stalled machine: the plant's time falls behind).
    silent_after
        Stop sending records and lines after this many seconds of streaming (None: never).
    realtime
        Run the sender process at real-time priority (SCHED_FIFO 10, Linux, needs
        CAP_SYS_NICE; ``report.realtime`` says whether it was granted): on a loaded
        machine a normal process waits tens of ms for a core, which the controller's
        20 ms watchdog takes for a dead sensor (measured).
    """

    #: commands kept in the report's log
    LOG = 200_000

    def __init__(self, plant, initial_command, *, host: str = "127.0.0.1", port: int = 0,
                 command_port: int = 0, command_from: str = "127.0.0.1",
                 pressure_to: tuple[str, int] | None = None,
                 calibration: SensorCalibration | None = None, rate: float = 500.0,
                 step_rate: float = 200.0, max_dt: float = 0.05, silent_after: float | None = None,
                 realtime: bool = False):
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be a positive number of Hz; got {rate}")
        if not (math.isfinite(step_rate) and step_rate > 0):
            raise ValueError(f"step_rate must be a positive number of Hz; got {step_rate}")
        if not (math.isfinite(max_dt) and max_dt > 0):
            raise ValueError(f"max_dt must be a positive number of s; got {max_dt}")
        cmd0 = np.asarray(initial_command, dtype=float)
        if cmd0.shape != (3,) or not np.all(np.isfinite(cmd0)):
            raise ValueError(f"initial_command must be 3 finite pressures [Pa]; got {initial_command!r}")
        self.plant, self.cmd0 = plant, cmd0
        self.cal = calibration or SensorCalibration()
        self.rate, self.step_rate = float(rate), float(step_rate)
        self.max_dt, self.silent_after = float(max_dt), silent_after
        self.realtime = bool(realtime)
        self.pressure_to = pressure_to
        self.report = PlantReport()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.psock: socket.socket | None = None
        self.commands: PressureListener | None = None
        try:
            self.sock.bind((host, port))
            self.commands = PressureListener(host, command_port, stats=self.report.command_stats,
                                             allowed_from=command_from)
            self.psock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if pressure_to else None
        except OSError as err:
            self.close()
            raise OSError(f"cannot bind the plant's sockets on {host} (RDT port {port}, command port "
                          f"{command_port}): {err.strerror or err}") from None
        self.address = self.sock.getsockname()
        self.command_address = self.commands.address

    def close(self) -> None:
        """Close every socket (safe to call twice)."""
        self.sock.close()
        if self.commands is not None:
            self.commands.close()
        if self.psock is not None:
            self.psock.close()

    def __enter__(self) -> PlantServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _request(self, timeout: float):
        self.sock.settimeout(timeout)
        try:
            data, addr = self.sock.recvfrom(64)
        except (TimeoutError, BlockingIOError, OSError):
            return None
        try:
            cmd, count = decode_request(data)
        except RDTError:
            return None
        return cmd, count, addr

    def _take_commands(self, cmd: np.ndarray) -> np.ndarray:
        """The latest accepted command line (or ``cmd``); every accepted one is logged."""
        lst = self.commands
        lst.drain(1000)
        log = self.report.commands
        while lst.pending:
            arrival, p = lst.pending.popleft()
            cmd = p
            if len(log) < self.LOG:
                log.append((arrival, p))
        return cmd

    def serve(self, stop: threading.Event | None = None, *, wait: float = 30.0,
              max_time: float = 60.0) -> PlantReport:
        """Wait (up to ``wait`` s) for an RDT start request, then step and stream until a
        stop request, ``stop``, the requested record count, or ``max_time`` s of streaming.

        The plant steps here (at most ``step_rate`` steps a second, by the time that
        really passed); a forked sender process sends the latest reading every
        ``1 / rate`` s, like a Net F/T that samples whatever the tissue does (a reading
        repeats until the next equilibrium is solved). The sender is a process of its
        own because the solver's compiled calls hold the GIL: a sender thread waited up
        to 146 ms behind them (measured), which a 20 ms watchdog rightly takes for a
        dead sensor. Bounded: ``rate · max_time`` records, ``step_rate · max_time``
        steps. Returns :attr:`report`."""
        rep = self.report
        stop = stop or threading.Event()
        if not (math.isfinite(max_time) and max_time > 0):
            raise ValueError(f"max_time must be a positive number of s; got {max_time}")
        deadline = time.monotonic() + wait
        req = None
        while req is None or req[0] != CMD_START:
            if stop.is_set() or time.monotonic() >= deadline:
                rep.stop_reason = "no start request"
                return rep
            req = self._request(min(0.1, max(deadline - time.monotonic(), 1e-3)))
        _, count, client = req
        rep.started = True
        self.sock.setblocking(False)
        ctx = mp.get_context("fork")
        latest = ctx.Array("d", 11)  # valid, t, 6 counts, 3 pressures
        state = ctx.Array("q", 6)    # halt, records, lines, last_sent_ns, silent, reason
        t0 = time.monotonic()
        proc = ctx.Process(target=_send_loop, daemon=True,
                           args=(self.sock, self.psock, client, self.pressure_to, latest, state, self.rate,
                                 max_time, self.silent_after, count, self.realtime))
        proc.start()
        period = 1.0 / self.step_rate
        cmd = self.cmd0.copy()
        prev = time.monotonic()
        end = t0 + max_time
        reason = ""
        try:
            for _ in range(int(math.ceil(max_time * self.step_rate)) + 1):
                if stop.is_set():
                    reason = "stopped"
                    break
                if not proc.is_alive():
                    break
                now = time.monotonic()
                if now >= end:
                    break
                if now - prev < period:
                    time.sleep(period - (now - prev))
                    now = time.monotonic()
                elif now - prev > 2 * period:
                    rep.late_steps += 1
                dt = min(now - prev, self.max_dt)
                prev = now
                rep.dt_max = max(rep.dt_max, dt)
                cmd = self._take_commands(cmd)
                t, base, pres = self.plant.step(cmd, dt)
                rep.steps += 1
                with latest.get_lock():
                    if base is None or pres is None:
                        rep.lost_equilibria += 1
                        latest[0] = 0.0  # a lost equilibrium: nothing new to send
                    else:
                        latest[1:] = [float(t), *(float(c) for c in self.cal.to_counts(base)),
                                      *(float(v) for v in pres)]
                        latest[0] = 1.0
        finally:
            state[0] = 1
            proc.join(timeout=5.0)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5.0)
        rep.records, rep.pressure_lines, rep.last_sent_ns = int(state[1]), int(state[2]), int(state[3])
        rep.silent = bool(state[4] & 1)
        rep.realtime = bool(state[4] & 2)
        rep.stop_reason = reason or _REASONS.get(int(state[5]), "max_time")
        rep.stop_requests = int(rep.stop_reason == "stop request")
        # commands that came after the last step (the controller's vent): logged too
        self._take_commands(cmd)
        return rep


_REASONS = {1: "max_time", 2: "stop request", 3: "sample count", 4: "stopped"}


def _send_loop(sock, psock, client, pressure_to, latest, state, rate, max_time, silent_after, count,
               realtime=False):
    """The sensor (a forked process): every ``1 / rate`` s, the latest reading as a pressure
    line and an RDT record; stops on a stop request, the count, ``max_time`` or
    ``state[0]``. Counters go back through ``state``."""
    if realtime and hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            state[4] |= 2
        except OSError:
            pass
    period = 1.0 / rate
    t0 = time.monotonic()
    seq = 0
    state[5] = 1
    for k in range(int(math.ceil(max_time * rate))):
        wait_s = t0 + (k + 1) * period - time.monotonic()
        if wait_s > 0:
            time.sleep(wait_s)
        if state[0]:
            state[5] = 4
            break
        if _stop_request(sock):
            state[5] = 2
            break
        with latest.get_lock():
            ok = latest[0] == 1.0
            v = latest[1:]
        if not ok:
            continue
        if silent_after is not None and time.monotonic() - t0 >= silent_after:
            state[4] |= 1
            continue
        seq += 1  # the Net F/T numbers records from 1 after each start request
        if psock is not None:
            try:
                psock.sendto(f"{v[0]!r},{v[7]!r},{v[8]!r},{v[9]!r}\n".encode(), pressure_to)
                state[2] += 1
            except OSError:
                pass
        try:
            sock.sendto(encode_record(seq, seq, 0, [int(c) for c in v[1:7]]), client)
            state[1] += 1
            state[3] = time.time_ns()
        except OSError:
            pass
        if count and seq >= count:
            state[5] = 3
            break


def _stop_request(sock) -> bool:
    for _ in range(16):
        try:
            data, _ = sock.recvfrom(64)
        except (BlockingIOError, InterruptedError, OSError):
            return False
        try:
            cmd, _ = decode_request(data)
        except RDTError:
            continue
        if cmd == CMD_STOP:
            return True
    return False
