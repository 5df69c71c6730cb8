"""The live pipeline on loopback: bit-for-bit equality with the batch estimator, exact
loss/duplicate/reorder accounting, stale and malformed input, and clean stops."""

import csv
import socket
import threading
import time

import numpy as np
import pytest

from conftest import serving
from palpate.live import (
    LIVE_COLUMNS,
    CsvSink,
    Flag,
    Impairments,
    LivePipeline,
    NetFTSource,
    PressureListener,
    ReplaySource,
    SensorSimulator,
)
from palpate.live.rdt import CMD_START, decode_request, encode_record
from palpate.rod import Estimator, estimate

EST = ("px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz")


def read_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(LIVE_COLUMNS)
    assert all(len(r) == len(LIVE_COLUMNS) for r in rows[1:]), "a row is incomplete"
    return [dict(zip(rows[0], r)) for r in rows[1:]]


def col(rows, *names, kind=float):
    return np.array([[kind(r[n]) for n in names] for r in rows])


def run_live(robot, sim, tmp_path, name="live.csv", **kw):
    pl = PressureListener("127.0.0.1", 0)
    sim.pressure_to = pl.address
    sim.psock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    src = NetFTSource(*sim.address, pressure=pl)
    kw.setdefault("idle_timeout", 0.5)
    kw.setdefault("start_timeout", 10.0)
    with serving(sim):
        pipe = LivePipeline(src, Estimator(robot), CsvSink(tmp_path / name), **kw)
        st = pipe.run()
    return st, src, read_rows(tmp_path / name)


def assert_equal_offline(robot, rows):
    """Each estimated row equals the batch estimator on the row's own inputs, bit for bit."""
    est_rows = [r for r in rows if not int(r["flags"]) & (Flag.DUPLICATE | Flag.NO_PRESSURE)]
    W = col(est_rows, "base_fx", "base_fy", "base_fz", "base_mx", "base_my", "base_mz")
    P = col(est_rows, "p1", "p2", "p3")
    e = estimate(robot, W, P)
    live = col(est_rows, *EST)
    np.testing.assert_array_equal(live, np.concatenate([e.contact, e.tip_wrench], axis=1))
    np.testing.assert_array_equal(col(est_rows, "status", kind=int)[:, 0], e.status)
    return len(est_rows)


def test_live_equals_offline_and_inputs_round_trip(robot, inputs, tmp_path):
    t, P, W = inputs
    sim = SensorSimulator(t[:200], P[:200], W[:200], speed=1.0)
    st, src, rows = run_live(robot, sim, tmp_path)
    assert st.stop_reason.startswith("no packet")
    assert len(rows) == 200 and st.rows == 200
    seq = col(rows, "rdt_sequence", kind=int)[:, 0]
    np.testing.assert_array_equal(seq, np.arange(1, 201))
    # counts are integers: the wrench seen is the run's, rounded to 1e-6 N / N·m
    np.testing.assert_allclose(col(rows, "base_fx", "base_fy", "base_fz", "base_mx", "base_my", "base_mz"),
                               W[:200], atol=6e-7, rtol=0)
    assert assert_equal_offline(robot, rows) >= 199  # the first row may lack a pressure
    ok = col(rows, "status", kind=int)[:, 0] == 0
    assert ok.mean() > 0.9
    assert np.all(col(rows, "t")[:, 0][1:] > col(rows, "t")[:, 0][:-1])


def test_injected_impairments_counted_exactly(robot, inputs, tmp_path):
    t, P, W = inputs
    imp = Impairments(loss=0.05, duplicate=0.05, reorder=0.05, jitter=2e-4, seed=11)
    sim = SensorSimulator(t, P, W, speed=2.0, impairments=imp)
    st, src, rows = run_live(robot, sim, tmp_path)
    rep = sim.report
    assert rep.expected_lost > 5 and rep.expected_duplicates > 5 and rep.expected_reordered > 5
    s = src.stats
    assert (s.lost, s.duplicates, s.reordered) == (rep.expected_lost, rep.expected_duplicates,
                                                   rep.expected_reordered)
    assert s.received == rep.datagrams == len(rows)
    flags = col(rows, "flags", kind=int)[:, 0]
    seq = col(rows, "rdt_sequence", kind=int)[:, 0]
    assert np.count_nonzero(flags & Flag.DUPLICATE) == rep.expected_duplicates
    assert np.count_nonzero(flags & Flag.LATE) == rep.expected_reordered
    # no sequence number estimated twice, and every one received was estimated once
    estimated = seq[(flags & (Flag.DUPLICATE | Flag.NO_PRESSURE)) == 0]
    assert len(estimated) == len(set(estimated))
    assert set(seq) == set(estimated) | set(seq[(flags & Flag.NO_PRESSURE) != 0])
    assert set(range(1, rep.records + 1)) - set(seq) == set(rep.dropped)
    # duplicates are rows without an estimate
    dup = (flags & Flag.DUPLICATE) != 0
    assert np.all(np.isnan(col([r for r, d in zip(rows, dup) if d], *EST)))
    assert_equal_offline(robot, rows)


class HandSensor:
    """A hand-driven fake sensor: waits for the start request, then sends what a test says."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(5.0)
        self.address = self.sock.getsockname()
        self.client = None

    def wait_start(self):
        data, self.client = self.sock.recvfrom(64)
        assert decode_request(data)[0] == CMD_START

    def send(self, data: bytes):
        self.sock.sendto(data, self.client)

    def close(self):
        self.sock.close()


def hand_run(robot, tmp_path, script, stale_limit=0.05):
    """Run the pipeline against ``script(sensor, pressure_sender, pressure_addr)`` in a thread."""
    sensor = HandSensor()
    psend = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    pl = PressureListener("127.0.0.1", 0)
    src = NetFTSource(*sensor.address, pressure=pl, stale_limit=stale_limit)

    def drive():
        sensor.wait_start()
        script(sensor, psend, pl.address)

    th = threading.Thread(target=drive, daemon=True)
    th.start()
    try:
        pipe = LivePipeline(src, Estimator(robot), CsvSink(tmp_path / "hand.csv"), idle_timeout=0.4,
                            start_timeout=5.0)
        st = pipe.run()
    finally:
        th.join(timeout=5.0)
        sensor.close()
        psend.close()
    return st, src, read_rows(tmp_path / "hand.csv")


def pline(t, p) -> bytes:
    return (",".join(repr(float(v)) for v in (t, *p)) + "\n").encode()


def counts_of(W):
    return np.rint(np.asarray(W) * 1e6).astype(int)


def test_stale_pressure_flagged(robot, inputs, tmp_path):
    _, P, W = inputs

    def script(sensor, psend, paddr):
        psend.sendto(pline(0, P[0]), paddr)
        time.sleep(0.005)
        sensor.send(encode_record(1, 1, 0, counts_of(W[0])))  # fresh: ~5 ms old
        time.sleep(0.12)
        sensor.send(encode_record(2, 2, 0, counts_of(W[1])))  # same line, now ~125 ms old
        psend.sendto(pline(0.13, P[2]), paddr)
        time.sleep(0.005)
        sensor.send(encode_record(3, 3, 0, counts_of(W[2])))

    st, src, rows = hand_run(robot, tmp_path, script)
    flags = col(rows, "flags", kind=int)[:, 0]
    age = col(rows, "pressure_age_us")[:, 0]
    assert list(flags & Flag.PRESSURE_STALE) == [0, Flag.PRESSURE_STALE, 0]
    assert age[1] > 50_000 and age[0] < 50_000 and age[2] < 50_000
    assert src.stats.stale_pressure == 1
    np.testing.assert_array_equal(col(rows, "p1", "p2", "p3"), P[[0, 0, 2]])
    # a stale row is still estimated (and flagged), with the old pressure
    assert col(rows, "status", kind=int)[1, 0] == 0


def test_malformed_packets_and_lines_flag_and_count(robot, inputs, tmp_path):
    _, P, W = inputs

    def script(sensor, psend, paddr):
        for line in (b"garbage\n", b"1,2,3\n", b"0,nan,0,0\n", b"0,1,2,x\n"):
            psend.sendto(line, paddr)
        psend.sendto(pline(0, P[0]), paddr)
        time.sleep(0.005)
        sensor.send(b"\x00" * 10)
        sensor.send(bytes(40))
        sensor.send(encode_record(1, 1, 0, counts_of(W[0])))
        sensor.send(encode_record(2, 2, 0x40, counts_of(W[1])))  # status word non-zero
        sensor.send(encode_record(3, 3, 0, counts_of(W[2])))

    st, src, rows = hand_run(robot, tmp_path, script)
    s = src.stats
    assert (s.malformed_packets, s.malformed_lines, s.pressure_lines) == (2, 4, 1)
    flags = col(rows, "flags", kind=int)[:, 0]
    assert len(rows) == 3
    assert flags[0] == Flag.MALFORMED_PACKET | Flag.MALFORMED_PRESSURE
    assert flags[1] == Flag.SENSOR_STATUS and flags[2] == 0
    assert s.sensor_status == 1


def test_spoofed_pressure_lines_are_dropped_and_counted(robot, inputs, tmp_path):
    """Only the configured sender is heard: lines from 127.0.0.2 (another loopback
    address, as a spoofer on the network would be) are never used, but counted and
    flagged on the next row."""
    _, P, W = inputs
    spoof = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    spoof.bind(("127.0.0.2", 0))
    try:
        def script(sensor, psend, paddr):
            psend.sendto(pline(0, P[0]), paddr)
            spoof.sendto(pline(0.001, P[5]) + pline(0.002, P[6]), paddr)  # 2 lines, 1 datagram
            time.sleep(0.005)
            sensor.send(encode_record(1, 1, 0, counts_of(W[0])))
            time.sleep(0.005)
            sensor.send(encode_record(2, 2, 0, counts_of(W[1])))

        st, src, rows = hand_run(robot, tmp_path, script)
    finally:
        spoof.close()
    s = src.stats
    assert (s.foreign_lines, s.pressure_lines) == (2, 1)
    assert "127.0.0.2" in s.first_problems[0]
    flags = col(rows, "flags", kind=int)[:, 0]
    assert list(flags) == [Flag.FOREIGN_PRESSURE, 0]
    # both rows used the genuine line, never the spoofed pressures
    np.testing.assert_array_equal(col(rows, "p1", "p2", "p3"), P[[0, 0]])


def test_pressure_sender_defaults_to_the_sensor_host_and_can_be_named():
    pl = PressureListener("127.0.0.1", 0)
    try:
        NetFTSource("127.0.0.1", 1, pressure=pl)
        assert pl.allowed == ("127.0.0.1", None)
    finally:
        pl.close()
    pl = PressureListener("127.0.0.1", 0, allowed_from="127.0.0.3:5000")
    try:
        NetFTSource("127.0.0.1", 1, pressure=pl)  # an explicit sender is kept
        assert pl.allowed == ("127.0.0.3", 5000)
    finally:
        pl.close()


def test_no_pressure_yet_is_flagged_not_estimated(robot, inputs, tmp_path):
    _, P, W = inputs

    def script(sensor, psend, paddr):
        sensor.send(encode_record(1, 1, 0, counts_of(W[0])))
        time.sleep(0.01)
        psend.sendto(pline(0, P[1]), paddr)
        time.sleep(0.005)
        sensor.send(encode_record(2, 2, 0, counts_of(W[1])))

    st, src, rows = hand_run(robot, tmp_path, script)
    flags = col(rows, "flags", kind=int)[:, 0]
    assert list(flags) == [Flag.NO_PRESSURE, 0]
    assert rows[0]["status_name"] == "bad_input" and np.isnan(float(rows[0]["px"]))
    assert st.estimated == 1


def test_stop_event_mid_run_leaves_complete_file(robot, inputs, tmp_path):
    t, P, W = inputs
    stop = threading.Event()
    src = ReplaySource(t, P, W, speed=1.0)
    pipe = LivePipeline(src, Estimator(robot), CsvSink(tmp_path / "r.csv"))
    threading.Timer(0.15, stop.set).start()
    st = pipe.run(stop)
    rows = read_rows(tmp_path / "r.csv")
    assert st.stop_reason == "stopped" and 0 < len(rows) < len(t) and len(rows) == st.rows


def test_replay_equals_batch_estimate(robot, inputs, tmp_path):
    t, P, W = inputs
    src = ReplaySource(t, P, W, speed=0)
    st = LivePipeline(src, Estimator(robot), CsvSink(tmp_path / "r.csv")).run()
    rows = read_rows(tmp_path / "r.csv")
    assert st.stop_reason == "end of source" and len(rows) == len(t)
    e = estimate(robot, W, P)
    np.testing.assert_array_equal(col(rows, *EST), np.concatenate([e.contact, e.tip_wrench], axis=1))
    np.testing.assert_array_equal(col(rows, "t")[:, 0], t)


def test_sink_refuses_existing_file(tmp_path):
    from palpate.io.errors import OutputExistsError

    (tmp_path / "x.csv").write_text("keep\n")
    with pytest.raises(OutputExistsError):
        CsvSink(tmp_path / "x.csv")
    assert (tmp_path / "x.csv").read_text() == "keep\n"


def test_status_is_drawn_by_the_loop_between_rows(robot, inputs, tmp_path):
    """The status callback runs on the loop's own thread (no display thread holding the
    GIL), between rows, and sees the counters of the rows written so far."""
    t, P, W = inputs
    seen = []

    def status():
        seen.append((threading.get_ident(), pipe.stats.rows, pipe.stats.recent_latency()))

    pipe = LivePipeline(ReplaySource(t, P, W, speed=0), Estimator(robot), CsvSink(tmp_path / "r.csv"),
                        on_status=status, status_interval=0.0)
    st = pipe.run()
    assert st.stop_reason == "end of source" and st.rows == len(t)
    assert {who for who, _, _ in seen} == {threading.get_ident()}
    assert [n for _, n, _ in seen] == list(range(len(t)))  # before each read
    med, p99 = st.recent_latency()
    lat = np.asarray(st.written_ns[-1024:]) / 1e3
    assert med == np.partition(lat, len(lat) // 2)[len(lat) // 2] and 0 < med <= p99
