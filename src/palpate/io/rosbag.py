"""ROS 2 bags → run data, with ``rosbags`` (pure Python; no ROS install needed).

The base sensor is a ``geometry_msgs/msg/WrenchStamped`` topic (force [N], torque
[N·m], already in the base frame, about the sensor origin); the pressures come from one
``std_msgs/msg/Float64MultiArray`` topic (``data = [p1, p2, p3]``) or from three
``std_msgs/msg/Float64`` topics (p1, p2, p3), in ``pressure_unit`` (gauge).

Each wrench message becomes one sample, paired with the latest pressure value of each
chamber pair received at or before it (bag receive time, the one clock all topics share).
Wrench messages before the first complete pressure set have no pressure: they are not
written and are counted in :attr:`BagRun.skipped_before_pressure`. The sample time is the
wrench header stamp (``time="header"``) or the bag receive time (``time="receive"``),
relative to the first sample written, in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..units import pressure_factor
from .runs import RunData, RunInfo

__all__ = ["BagError", "BagRun", "read_bag", "WRENCH_TYPE", "ARRAY_TYPE", "SCALAR_TYPE"]

WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"
SCALAR_TYPE = "std_msgs/msg/Float64"


class BagError(ValueError):
    """A bag that cannot be imported; the message names the bag, topic and what was expected."""


@dataclass
class BagRun:
    """Samples read from a bag.

    Attributes
    ----------
    t : (N,) float
        Time [s] since the first sample.
    pressures : (N, 3) float
        Gauge pressures [Pa].
    base_wrench : (N, 6) float
        Base reading [N, N·m].
    pressure_age : (N,) float
        Receive-time age of the oldest of the three pressure values used [s].
    t0_ns : int
        Absolute time of the first sample [ns] (the chosen clock).
    skipped_before_pressure : int
        Wrench messages before the first complete pressure set (not written).
    topics : dict
        Every topic of the bag -> message type.
    """

    t: np.ndarray
    pressures: np.ndarray
    base_wrench: np.ndarray
    pressure_age: np.ndarray
    t0_ns: int
    skipped_before_pressure: int
    topics: dict[str, str]
    source: Path | None = None

    @property
    def record(self) -> RunData:
        """The samples as the one run record (:class:`palpate.io.RunData`)."""
        name = self.source.name if self.source is not None else ""
        return RunData(self.t, self.pressures, self.base_wrench,
                       info=RunInfo(name=name, source=self.source))


def _imports():
    try:
        from rosbags.rosbag2 import Reader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise BagError("reading ROS 2 bags needs rosbags: pip install 'palpate[bag]'") from None
    return Reader, Stores, get_typestore


def _topic_list(topics: dict[str, str]) -> str:
    return ", ".join(f"{t} [{m}]" for t, m in sorted(topics.items())) or "none"


def read_bag(path: str | Path, *, wrench_topic: str, pressure_topic: str | None = None,
             pressure_topics: tuple[str, str, str] | None = None, pressure_unit: str = "Pa",
             time: str = "header") -> BagRun:
    """Read a ROS 2 bag (directory with ``metadata.yaml``, sqlite3 or mcap storage).

    Parameters
    ----------
    path
        The bag directory.
    wrench_topic
        ``geometry_msgs/msg/WrenchStamped`` topic of the base sensor.
    pressure_topic
        ``std_msgs/msg/Float64MultiArray`` topic with ``[p1, p2, p3]``; or
    pressure_topics
        three ``std_msgs/msg/Float64`` topics (p1, p2, p3).
    pressure_unit
        Unit of the pressure values (converted to Pa).
    time
        ``"header"`` (wrench header stamps) or ``"receive"`` (bag receive time).

    Raises
    ------
    BagError
        Not a bag, a missing topic or a topic of the wrong type (the message lists the
        bag's topics), a malformed message, or times that do not increase.
    """
    if (pressure_topic is None) == (pressure_topics is None):
        raise BagError("give either one Float64MultiArray pressure topic or three Float64 topics")
    if time not in ("header", "receive"):
        raise BagError(f"time must be 'header' or 'receive'; got {time!r}")
    factor = pressure_factor(pressure_unit)
    Reader, Stores, get_typestore = _imports()
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: bag not found")
    try:
        reader = Reader(p)
        reader.open()
    except Exception as err:  # rosbags raises its own ReaderError, or OSError
        raise BagError(f"{p}: not a readable ROS 2 bag ({type(err).__name__}: {err})") from None
    try:
        store = get_typestore(Stores.ROS2_HUMBLE)
        topics = {c.topic: c.msgtype for c in reader.connections}
        wanted = {wrench_topic: WRENCH_TYPE}
        if pressure_topic is not None:
            wanted[pressure_topic] = ARRAY_TYPE
        else:
            if len(set(pressure_topics)) != 3:
                raise BagError(f"the three pressure topics must differ; got {', '.join(pressure_topics)}")
            wanted.update({t: SCALAR_TYPE for t in pressure_topics})
        for topic, kind in wanted.items():
            if topic not in topics:
                raise BagError(f"{p}: no topic {topic!r} (expected {kind}); the bag has: {_topic_list(topics)}")
            if topics[topic] != kind:
                raise BagError(f"{p}: topic {topic!r} is {topics[topic]}, expected {kind}; "
                               f"the bag has: {_topic_list(topics)}")
        conns = [c for c in reader.connections if c.topic in wanted]
        channel = {}
        if pressure_topics is not None:
            channel = {t: k for k, t in enumerate(pressure_topics)}
        latest = np.full(3, np.nan)
        latest_ns = np.zeros(3, dtype=np.int64)
        rows_t, rows_p, rows_w, rows_age = [], [], [], []
        skipped = 0
        counts = dict.fromkeys(wanted, 0)
        for conn, stamp, raw in reader.messages(connections=conns):
            topic = conn.topic
            k = counts[topic]
            counts[topic] = k + 1
            try:
                msg = store.deserialize_cdr(raw, conn.msgtype)
            except Exception as err:  # noqa: BLE001 - any decoding failure is a bad message
                raise BagError(f"{p}: topic {topic!r}, message {k}: cannot decode ({err})") from None
            if topic == wrench_topic:
                if np.isnan(latest).any():
                    skipped += 1
                    continue
                f, m = msg.wrench.force, msg.wrench.torque
                if time == "header":
                    ts = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
                else:
                    ts = int(stamp)
                rows_t.append(ts)
                rows_w.append((f.x, f.y, f.z, m.x, m.y, m.z))
                rows_p.append(latest * factor)
                rows_age.append((stamp - latest_ns.min()) * 1e-9)
            elif pressure_topics is None:
                data = np.asarray(msg.data, dtype=float)
                if data.shape != (3,):
                    raise BagError(f"{p}: topic {topic!r}, message {k}: expected data with 3 values "
                                   f"[p1, p2, p3], got {data.size}")
                latest[:] = data
                latest_ns[:] = stamp
            else:
                c = channel[topic]
                latest[c] = float(msg.data)
                latest_ns[c] = stamp
    finally:
        reader.close()
    if counts[wrench_topic] == 0:
        raise BagError(f"{p}: topic {wrench_topic!r} has no messages")
    if not rows_t:
        raise BagError(f"{p}: no wrench message came after a complete set of pressures "
                       f"({skipped} wrench messages before the first pressures)")
    t_ns = np.asarray(rows_t, dtype=np.int64)
    bad = np.flatnonzero(np.diff(t_ns) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise BagError(f"{p}: topic {wrench_topic!r}: sample {i} has time {t_ns[i]} ns, not after the "
                       f"previous {t_ns[i - 1]} ns ({time} clock; try --time receive)")
    return BagRun(t=(t_ns - t_ns[0]) * 1e-9, pressures=np.array(rows_p), base_wrench=np.array(rows_w, dtype=float),
                  pressure_age=np.array(rows_age), t0_ns=int(t_ns[0]), skipped_before_pressure=skipped,
                  topics=topics, source=p)
