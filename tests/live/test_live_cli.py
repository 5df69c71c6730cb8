"""``palpate live`` and ``palpate sim-sensor`` from the command line (loopback only)."""

import csv
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from palpate.app.cli.main import main
from palpate.io import read_estimate, write_run
from palpate.live import LIVE_COLUMNS


@pytest.fixture()
def run_file(inputs, tmp_path):
    t, P, W = inputs
    return write_run(tmp_path / "run.csv", t, P, W)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rows_of(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(LIVE_COLUMNS)
    assert all(len(r) == len(LIVE_COLUMNS) for r in rows[1:])
    return rows[1:]


def test_replay_cli_equals_estimate_cli(run_file, tmp_path, capsys):
    assert main(["live", "--replay", str(run_file), "--speed", "0", "-o", str(tmp_path / "live.csv"),
                 "-q"]) == 0
    assert main(["estimate", str(run_file), "-o", str(tmp_path / "est.csv"), "-q"]) == 0
    live, est = read_estimate(tmp_path / "live.csv"), read_estimate(tmp_path / "est.csv")
    np.testing.assert_array_equal(live.contact, est.contact)
    np.testing.assert_array_equal(live.tip_wrench, est.tip_wrench)
    np.testing.assert_array_equal(live.t, est.t)


def test_killed_sender_ends_run_cleanly(run_file, tmp_path, capsys):
    """sim-sensor in its own process, killed (SIGKILL) mid-stream: live stops on the idle
    timeout, exit 0, every row whole, as many rows as packets received."""
    ft, pp = free_port(), free_port()
    proc = subprocess.Popen([sys.executable, "-m", "palpate", "sim-sensor", "--run", str(run_file),
                             "--netft-port", str(ft), "--pressure-to", f"127.0.0.1:{pp}", "--loop",
                             "--wait", "20", "--duration", "30", "-q"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    killer = None
    try:
        def kill_when_streaming():
            out = tmp_path / "live.csv"
            deadline = time.monotonic() + 25
            while time.monotonic() < deadline:
                if out.exists() and out.stat().st_size > 2000:
                    break
                time.sleep(0.05)
            time.sleep(0.3)
            proc.kill()

        killer = threading.Thread(target=kill_when_streaming, daemon=True)
        killer.start()
        rc = main(["live", "--netft", f"127.0.0.1:{ft}", "--pressure-udp", f"127.0.0.1:{pp}",
                   "-o", str(tmp_path / "live.csv"), "--idle-timeout", "0.5", "--start-timeout", "20",
                   "--duration", "40"])
    finally:
        proc.kill()
        proc.wait(timeout=10)
        proc.stderr.close()
        if killer is not None:
            killer.join(timeout=30)
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "stopped: no packet for 0.5 s" in err
    rows = rows_of(tmp_path / "live.csv")
    assert len(rows) > 10
    assert f"{len(rows):,} received" in err


def test_errors_are_one_line(run_file, tmp_path, capsys):
    assert main(["live", "-o", str(tmp_path / "x.csv")]) == 1
    assert "exactly one source" in capsys.readouterr().err
    assert main(["live", "--netft", "127.0.0.1", "-o", str(tmp_path / "x.csv")]) == 1
    assert "--pressure-udp" in capsys.readouterr().err
    (tmp_path / "x.csv").write_text("mine\n")
    assert main(["live", "--replay", str(run_file), "-o", str(tmp_path / "x.csv")]) == 1
    assert "already exists" in capsys.readouterr().err
    assert (tmp_path / "x.csv").read_text() == "mine\n"
    assert main(["live", "--netft", "127.0.0.1:99999", "--pressure-udp", "127.0.0.1:0",
                 "-o", str(tmp_path / "y.csv")]) == 2
    assert "port must be in 0..65535" in capsys.readouterr().err


def test_view_without_rerun_names_the_extra(run_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun -> ImportError
    assert main(["live", "--replay", str(run_file), "-o", str(tmp_path / "x.csv"),
                 "--save", str(tmp_path / "v.rrd")]) == 1
    assert "palpate[live]" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_save_view_recording(run_file, tmp_path, capsys):
    assert main(["live", "--replay", str(run_file), "--speed", "4", "-o", str(tmp_path / "x.csv"),
                 "--save", str(tmp_path / "v.rrd")]) == 0
    err = capsys.readouterr().err
    assert "recorded to" in err
    assert (tmp_path / "v.rrd").stat().st_size > 1000
    assert len(rows_of(tmp_path / "x.csv")) == 400


def test_ctrl_c_stops_cleanly(run_file, tmp_path):
    """SIGINT to a running ``palpate live``: exit 130, the file complete up to the last row."""
    import signal

    out = tmp_path / "live.csv"
    proc = subprocess.Popen([sys.executable, "-m", "palpate", "live", "--replay", str(run_file), "--speed", "0.5",
                             "-o", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (out.exists() and out.stat().st_size > 3000):
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "stopped: interrupted (SIGINT)" in err
    rows = rows_of(out)
    assert 0 < len(rows) < 400
    assert f"{len(rows):,} rows" in err


@pytest.mark.parametrize("existing", [False, True])
def test_no_sensor_leaves_no_file(tmp_path, capsys, existing):
    """Issue 16 case 8: timing out on a silent sensor is an error (exit 1) that says nothing
    was written; no header-only file is left behind, and a file replaced with --force
    stays as it was."""
    ft, pp = free_port(), free_port()
    out = tmp_path / "live.csv"
    if existing:
        out.write_text("earlier run\n")
    rc = main(["live", "--netft", f"127.0.0.1:{ft}", "--pressure-udp", f"127.0.0.1:{pp}", "-o", str(out),
               "--start-timeout", "0.3", "--duration", "5", *(["--force"] if existing else [])])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "no packet within 0.3 s" in err and f"{out} was not written" in err
    assert f"wrote {out}" not in err
    if existing:
        assert out.read_text() == "earlier run\n"
    else:
        assert not out.exists()


@pytest.mark.parametrize("command", ["sim-sensor", "live"])
def test_a_run_whose_time_goes_back_is_refused_with_its_row(inputs, tmp_path, capsys, command):
    """Issue 16 case 9: sim-sensor played a run whose time went backwards."""
    t, P, W = inputs
    t = np.array(t, dtype=float)
    t[5] = t[2]  # data row 6 steps back in time
    run = write_run(tmp_path / "back.csv", t, P, W)
    argv = (["sim-sensor", "--run", str(run), "--netft-port", str(free_port()), "--wait", "1"]
            if command == "sim-sensor" else ["live", "--replay", str(run), "-o", str(tmp_path / "o.csv")])
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert f"{run}: line 7 (data row 6), column 't': time must be strictly increasing" in err
    assert not (tmp_path / "o.csv").exists()
