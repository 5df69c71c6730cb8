"""The live plant on loopback (live/plant_server.py): commands only from the configured
controller, RDT records and pressure lines out, the silence of the lost-packet case.

A cheap plant (a first-order pump, readings linear in the pressures) stands in for the
twin here; the twin itself is served in tests/app/test_control_live.py.
"""

from __future__ import annotations

import socket
import threading
import time

import numpy as np

from palpate.live.plant_server import PlantServer
from palpate.live.rdt import (
    CMD_START,
    CMD_STOP,
    RECORD_SIZE,
    SensorCalibration,
    decode_record,
    encode_record,
    encode_request,
)

GAIN = np.array([1e-5, 2e-5, 3e-5, 0.0, 0.0, 1e-7])  # base reading per Pa of p1 (N, N·m)


class LagPlant:
    """Pressures follow the command through a 20 ms lag; the base reading is GAIN · p1."""

    def __init__(self):
        self.p = np.zeros(3)
        self.t = 0.0
        self.applied: list[np.ndarray] = []
        self.stepped_ns: list[int] = []  # when each step ran [time.time_ns]

    def step(self, command, dt):
        self.applied.append(np.array(command, float))
        self.stepped_ns.append(time.time_ns())
        self.p = self.p + (np.asarray(command, float) - self.p) * (1 - np.exp(-dt / 0.02))
        self.t += dt
        return self.t, GAIN * self.p[0], self.p.copy()


def _serve(server, **kw):
    th = threading.Thread(target=server.serve, kwargs=kw, daemon=True)
    th.start()
    return th


def _client():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    # a bound, not a timing claim: the first record comes after a forked sender starts,
    # which a loaded machine delayed past 2 s (the server waits 5 s for the request)
    s.settimeout(10.0)
    return s


def test_commands_only_from_the_controller_and_readings_out():
    """Lines from 127.0.0.2 are never applied, counted; the controller's are; records and
    pressure lines carry the plant's reading."""
    plant = LagPlant()
    with _client() as rdt, _client() as pres, _client() as ctl, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as spoof:
        spoof.bind(("127.0.0.2", 0))
        ctl_host, ctl_port = ctl.getsockname()
        with PlantServer(plant, [0.0, 0.0, 0.0], command_from=f"{ctl_host}:{ctl_port}",
                         pressure_to=pres.getsockname(), rate=200.0) as server:
            th = _serve(server, wait=5.0, max_time=3.0)
            rdt.sendto(encode_request(CMD_START), server.address)
            first = decode_record(rdt.recv(64))
            assert first.rdt_sequence == 1
            for i in range(20):
                spoof.sendto(f"{i},90000,90000,90000\n".encode(), server.command_address)
                ctl.sendto(f"{i},20000.0,10000.0,0.0\n".encode(), server.command_address)
                time.sleep(0.005)
            time.sleep(0.2)
            rdt.sendto(encode_request(CMD_STOP), server.address)
            th.join(timeout=5.0)
            assert not th.is_alive()
            rep = server.report
        recs = [first]
        rdt.setblocking(False)
        while True:
            try:
                d = rdt.recv(64)
            except BlockingIOError:
                break
            assert len(d) == RECORD_SIZE
            recs.append(decode_record(d))
    cs = rep.command_stats
    assert cs.foreign_lines == 20 and cs.pressure_lines == 20
    assert rep.stop_reason == "stop request"
    applied = np.array(plant.applied)
    assert applied.max() == 20000.0  # the spoofed 90 kPa never reached the pump
    assert np.all(np.isin(applied[:, 0], (0.0, 20000.0)))
    # the last record is the plant's reading after the commands, in counts of the calibration
    cal = SensorCalibration()
    last = cal.to_si(recs[-1].counts)
    assert last[0] > 0.5 * GAIN[0] * 20000.0
    assert [r.rdt_sequence for r in recs] == list(range(1, len(recs) + 1))
    assert rep.records == len(recs) and rep.pressure_lines == rep.records


def test_silent_after_stops_the_sensor_not_the_pump():
    """The lost-packet case: after ``silent_after`` no record or line is sent, while
    commands are still taken (the controller's vent must reach the pump)."""
    plant = LagPlant()
    with _client() as rdt, _client() as pres, _client() as ctl:
        with PlantServer(plant, [0.0, 0.0, 0.0], command_from="127.0.0.1", pressure_to=pres.getsockname(),
                         rate=200.0, silent_after=0.2) as server:
            th = _serve(server, wait=5.0, max_time=0.6)
            rdt.sendto(encode_request(CMD_START), server.address)
            rdt.recv(64)
            time.sleep(0.35)
            ctl.sendto(b"0,0,0,0\n", server.command_address)
            th.join(timeout=5.0)
            rep = server.report
    assert rep.silent
    assert 0.2 * 200 * 0.5 <= rep.records <= 0.2 * 200 + 2
    # the plant went on after the sensor fell silent (a step after the last record; not a
    # count of steps against records, which a loaded machine's late steps can fall below)
    assert rep.steps == len(plant.stepped_ns) and max(plant.stepped_ns) > rep.last_sent_ns
    assert len(rep.commands) == 1 and rep.commands[0][0] > rep.last_sent_ns


def test_read_past_its_deadline_still_takes_a_waiting_record():
    """A reader that was descheduled past its deadline must not report silence while a
    record waits (a controller's watchdog would vent on a sensor that was on time)."""
    from palpate.live.sources import NetFTSource

    with _client() as sensor:
        src = NetFTSource(*sensor.getsockname())
        try:
            src.open()
            _, client = sensor.recvfrom(64)  # the start request
            sensor.sendto(encode_record(1, 1, 0, [1000, 0, 0, 0, 0, 0]), client)
            time.sleep(0.05)
            s = src.read(0.0)  # the deadline has passed before the first look
            assert s is not None and s.sequence == 1
            assert src.read(0.0) is None  # and nothing else waits
        finally:
            src.close()
