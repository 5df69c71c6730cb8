"""The controller's live loop (live/control_link.py) with a scripted source and controller:
commands go to the one pump address, the watchdog is ticked on the samples' clock
during silence, the vent is repeated until the end, and every run is bounded."""

from __future__ import annotations

import socket
import time
from types import SimpleNamespace

import numpy as np

from palpate.live.control_link import CommandSender, run_control
from palpate.live.sources import LiveSample


class ScriptedSource:
    """``n`` samples 2 ms apart (arrival = now), then silence."""

    def __init__(self, n: int):
        self.n, self.k, self.t0 = n, 0, None

    def read(self, timeout):
        if self.k >= self.n:
            time.sleep(timeout)
            return None
        time.sleep(0.002)
        now = time.time_ns()
        if self.t0 is None:
            self.t0 = now
        self.k += 1
        return LiveSample((now - self.t0) * 1e-9, now, self.k, np.zeros(3), np.zeros(6))


class WatchdogController:
    """Commands 1 kPa per sample; vents (0 Pa) when ticked 20 ms after the last sample."""

    def __init__(self, never_done: bool = False):
        self.command = np.zeros(3)
        self.last_sample_t = None
        self.vented = False
        self.never_done = never_done
        self.ticks: list[float] = []

    def start(self, t):
        self.last_sample_t = t

    def tick(self, now):
        self.ticks.append(now)
        if not self.never_done and not self.vented and now - self.last_sample_t > 0.020:
            self.vented = True
            self.command = np.zeros(3)
            return SimpleNamespace(command=self.command)
        return None

    def update(self, t, base, p):
        self.last_sample_t = t
        self.command = np.full(3, 1000.0)
        return SimpleNamespace(command=self.command)


def _pump():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


def _lines(sock):
    out = []
    while True:
        try:
            out.append(sock.recv(256))
        except BlockingIOError:
            return out


def test_silence_vents_and_the_vent_is_repeated_to_the_pump_only():
    ctl = WatchdogController()
    with _pump() as pump, _pump() as other, CommandSender(pump.getsockname()) as sender:
        st = run_control(ScriptedSource(20), ctl, sender, done=lambda: ctl.vented, period=1e-3,
                         max_time=5.0, start_timeout=1.0, after=0.05)
        time.sleep(0.02)
        got = _lines(pump)
        assert _lines(other) == []
    assert st.stop_reason == "done" and st.updates == 20
    assert 0.020 < st.vent_silence < 0.040  # ticked every ~1 ms through the silence
    cmds = [np.array(line.decode().strip().split(","), float)[1:] for line in got]
    assert len(cmds) == sender.sent
    first_vent = next(i for i, c in enumerate(cmds) if not c.any())
    assert first_vent == 20 and all(not c.any() for c in cmds[first_vent:])
    assert len(cmds) - first_vent >= 10  # repeated about every ms for `after` = 50 ms


def test_a_controller_that_never_finishes_is_bounded_by_max_time():
    ctl = WatchdogController(never_done=True)
    with _pump() as pump, CommandSender(pump.getsockname()) as sender:
        t0 = time.monotonic()
        st = run_control(ScriptedSource(5), ctl, sender, done=lambda: False, period=1e-3,
                         max_time=0.3, start_timeout=1.0)
        assert time.monotonic() - t0 < 1.0
    assert st.stop_reason == "max_time" and st.updates == 5


def test_no_sample_is_said():
    ctl = WatchdogController()
    with _pump() as pump, CommandSender(pump.getsockname()) as sender:
        st = run_control(ScriptedSource(0), ctl, sender, done=lambda: False, start_timeout=0.05)
        assert st.stop_reason == "no sample" and sender.sent == 0
