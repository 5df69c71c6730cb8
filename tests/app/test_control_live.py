"""``palpate control`` ↔ ``palpate sim-plant`` on loopback (docs/control.md §8).

The closed loop reaches contact and holds the force (a loose check against the twin's
truth, not a tuned one); spoofed lines from 127.0.0.2, to the controller's pressure port
and to the plant's command port, are dropped and counted; and a plant that stops
sending is vented by the controller's watchdog 20–40 ms after its last record.
Each test is bounded (subprocess timeouts, plant durations).
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import threading

import numpy as np
import pyarrow.csv as pacsv
import pytest

from palpate.io.runs import read_run

PY = [sys.executable, "-m", "palpate"]


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _control_cmd(netft, pres, pump, out, *extra):
    return [*PY, "control", "--netft", f"127.0.0.1:{netft}", "--pressure-udp", f"127.0.0.1:{pres}",
            "--pressure-out", f"127.0.0.1:{pump}", "-o", str(out), "--half-length", "0.002",
            "--duration", "15", "--start-timeout", "12", "--realtime", "-q", *extra]


#: the two end-to-end loops hang on the scheduler of a 2-core machine (docs/control.md)
REALTIME = pytest.mark.skipif(os.environ.get("PALPATE_REALTIME_TESTS") != "1", reason=(
    "real-time processes on loopback on a 2-core machine: in fresh-clone runs on 20 Dec 2026 "
    "(load ~2) the watchdog rightly vented on a scheduling gap, once in the closed loop and "
    "once in 5 runs of the lost-packet case; run them with PALPATE_REALTIME_TESTS=1 (make "
    "test-realtime). The watchdog's vent on a scripted source (tests/live/test_control_link.py) "
    "and the spoof counting (tests/live) stay in the suite"))


@pytest.mark.realtime
@REALTIME
def test_closed_loop_reaches_contact_and_holds_the_force_spoofers_dropped(tmp_path):
    netft, pump, pres = _free_ports(3)
    truth, out = tmp_path / "truth.csv", tmp_path / "ctl.csv"
    plant = subprocess.Popen([*PY, "sim-plant", "--netft-port", str(netft), "--command-port", str(pump),
                              "--pressure-to", f"127.0.0.1:{pres}", "--rate", "500", "--duration", "16",
                              "--wait", "20", "--realtime", "-o", str(truth)], stderr=subprocess.PIPE, text=True)
    stop = threading.Event()
    sent = {"pressure": 0, "command": 0}

    def spoof():  # from another loopback address, to both ports, all along the run
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.2", 0))
            for i in range(4000):
                if stop.wait(0.01):
                    break
                s.sendto(f"{i},0,0,0\n".encode(), ("127.0.0.1", pres))
                s.sendto(f"{i},90000,90000,90000\n".encode(), ("127.0.0.1", pump))
                sent["pressure"] += 1
                sent["command"] += 1

    spoofer = threading.Thread(target=spoof, daemon=True)
    spoofer.start()
    try:
        ctl = subprocess.run(_control_cmd(netft, pres, pump, out), capture_output=True, text=True, timeout=40)
    finally:
        stop.set()
        spoofer.join(timeout=5.0)
        try:
            _, plant_err = plant.communicate(timeout=20)
        finally:
            plant.kill()
    assert ctl.returncode == 0, ctl.stderr
    doc = json.loads((tmp_path / "ctl.json").read_text())
    assert doc["finished"] and not doc["vented"] and doc["reached_contact"], doc
    assert doc["tracking_samples"] > 100
    # the run file is today's: the one reader takes it
    run = read_run(out)
    assert run.t.size == doc["samples"]
    # the twin's truth: the force held in contact is roughly the set-point (0.3 N)
    tab = pacsv.read_csv(truth).to_pydict()
    fn = -np.asarray(tab["true_fz"], float)
    touch = np.nan_to_num(np.asarray(tab["true_indentation"], float)) > 0
    assert touch.sum() > 20  # plant steps in contact (the twin solves at 40-200 Hz here)
    assert 0.2 < np.median(fn[touch]) < 0.4
    assert fn[touch].max() < 1.0
    m = re.search(r"(\d+) from a foreign sender dropped", plant_err)
    assert m is not None, plant_err
    assert int(m.group(1)) > 0 and doc["foreign_pressure_lines"] > 0


@pytest.mark.realtime
@REALTIME
def test_lost_packets_vent_within_20_to_40_ms(tmp_path):
    """The plant (the twin, served in this process) stops sending 1.5 s in, while the
    controller is pressing; the controller vents on the watchdog, and the pump hears the
    vent pressure 20–40 ms after the last record."""
    from palpate.config import PumpConfig, load_robot
    from palpate.live.plant_server import PlantServer
    from palpate.sim import load_phantom
    from palpate.sim.plant import FixedPhantomPlant

    robot = load_robot("stiff-flop")
    pump = robot.pump or PumpConfig()
    vent = np.full(3, pump.vent_pressure)
    plant = FixedPhantomPlant(robot, load_phantom("phantom"), seed=3)
    _, pres = _free_ports(2)
    out = tmp_path / "ctl.csv"
    with PlantServer(plant, vent, pressure_to=("127.0.0.1", pres), rate=500.0, silent_after=1.5,
                     realtime=True) as srv:
        th = threading.Thread(target=srv.serve, kwargs=dict(wait=20.0, max_time=4.0), daemon=True)
        th.start()
        ctl = subprocess.run(_control_cmd(srv.address[1], pres, srv.command_address[1], out),
                             capture_output=True, text=True, timeout=40)
        th.join(timeout=10.0)
        rep = srv.report
    assert not th.is_alive()
    assert ctl.returncode == 0, ctl.stderr
    doc = json.loads((tmp_path / "ctl.json").read_text())
    assert doc["vented"] and doc["flags"] & 32, doc  # ControlFlag.WATCHDOG
    assert 20.0 <= doc["watchdog_silence_ms"] <= 40.0
    assert rep.silent
    before = [c for a, c in rep.commands if a <= rep.last_sent_ns]
    after = [(a, c) for a, c in rep.commands if a > rep.last_sent_ns]
    assert np.max(before[-1]) > pump.vent_pressure  # it was pressing when the sensor fell silent
    first_vent = next(a for a, c in after if np.array_equal(c, vent))
    delay_ms = (first_vent - rep.last_sent_ns) / 1e6
    assert 20.0 <= delay_ms <= 40.0, delay_ms
    assert all(np.array_equal(c, vent) for a, c in after if a >= first_vent)  # latched


@pytest.mark.parametrize("missing", ["--pressure-out", "--netft"])
def test_control_needs_its_peers(tmp_path, missing):
    args = ["control", "--netft", "127.0.0.1:1", "--pressure-udp", "127.0.0.1:0",
            "--pressure-out", "127.0.0.1:2", "-o", str(tmp_path / "c.csv")]
    i = args.index(missing)
    del args[i:i + 2]
    from palpate.app.cli.main import main

    assert main(args) != 0
    assert not (tmp_path / "c.csv").exists()


def test_control_without_a_sensor_says_so(tmp_path, capsys):
    from palpate.app.cli.main import main

    (pres,) = _free_ports(1)
    rc = main(["control", "--netft", "127.0.0.1:9", "--pressure-udp", f"127.0.0.1:{pres}",
               "--pressure-out", "127.0.0.1:9", "-o", str(tmp_path / "c.csv"), "--start-timeout", "0.5"])
    err = capsys.readouterr().err
    assert rc != 0 and "no sample came" in err
    # the wait is bounded by --start-timeout (the loop's own clock: the command's start-up,
    # imports and kernel loading, is not the wait, and on a loaded machine took 13 s)
    waited = float(re.search(r"waited ([0-9.]+) s", err).group(1))
    assert 0.5 <= waited < 2.5, err
    assert not (tmp_path / "c.csv").exists()
