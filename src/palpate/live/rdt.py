"""The ATI Net F/T Raw Data Transfer (RDT) protocol over UDP: codec, calibration, sequence tracking.

Protocol (ATI Net F/T manual, "RDT interface", all fields big-endian):

- request, 8 bytes: ``uint16 header = 0x1234, uint16 command, uint32 sample_count``.
  Command 0x0002 starts high-speed real-time streaming (``sample_count`` records,
  0 = until stopped), 0x0000 stops it.
- record, 36 bytes: ``uint32 rdt_sequence, uint32 ft_sequence, uint32 status``, then
  ``int32 Fx, Fy, Fz, Tx, Ty, Tz`` in counts.

The SI reading is ``counts / counts_per_force`` [N] and ``counts / counts_per_torque``
[N·m] in the sensor frame, about the sensor origin; :class:`SensorCalibration` then moves
it into the base frame of docs/model.md §1 with a fixed rotation and offset.

This module is pure: no sockets, no printing. We implement the protocol here rather than
use the ``pynetft`` package: that package (2.x) is a native client that discovers the
calibration over HTTP, runs its own receive thread and hands out the latest sample
(queue of one by default), while here every packet must reach the estimator with its own
arrival time, and every lost, duplicated or late packet must be flagged per row.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RDT_PORT", "RDT_HEADER", "CMD_STOP", "CMD_START", "REQUEST_SIZE", "RECORD_SIZE",
           "RDTError", "RDTRecord", "encode_request", "decode_request", "encode_record",
           "decode_record", "SensorCalibration", "SequenceTracker", "SEQ_OK", "SEQ_DUPLICATE",
           "SEQ_LATE"]

#: default UDP port of the RDT interface
RDT_PORT = 49152
RDT_HEADER = 0x1234
CMD_STOP = 0x0000
CMD_START = 0x0002
_REQUEST = struct.Struct(">HHI")
_RECORD = struct.Struct(">III6i")
REQUEST_SIZE = _REQUEST.size  # 8
RECORD_SIZE = _RECORD.size  # 36
_U32 = 1 << 32


class RDTError(ValueError):
    """A datagram that is not a valid RDT request or record (the message says why)."""


@dataclass(frozen=True, slots=True)
class RDTRecord:
    """One decoded RDT record: sequence numbers, status word and the six raw counts."""

    rdt_sequence: int
    ft_sequence: int
    status: int
    counts: tuple[int, int, int, int, int, int]


def encode_request(command: int, sample_count: int = 0) -> bytes:
    """The 8-byte RDT request (``CMD_START`` / ``CMD_STOP``; ``sample_count`` 0 = endless)."""
    if command not in (CMD_START, CMD_STOP):
        raise ValueError(f"command must be 0x0002 (start) or 0x0000 (stop); got {command:#06x}")
    if not (0 <= sample_count < _U32):
        raise ValueError(f"sample_count must be in [0, 2**32); got {sample_count}")
    return _REQUEST.pack(RDT_HEADER, command, sample_count)


def decode_request(data: bytes) -> tuple[int, int]:
    """``(command, sample_count)`` of an RDT request; raises :class:`RDTError` if malformed."""
    if len(data) != REQUEST_SIZE:
        raise RDTError(f"RDT request must be {REQUEST_SIZE} bytes; got {len(data)}")
    header, command, count = _REQUEST.unpack(data)
    if header != RDT_HEADER:
        raise RDTError(f"RDT request header must be 0x1234; got {header:#06x}")
    return command, count


def encode_record(rdt_sequence: int, ft_sequence: int, status: int, counts) -> bytes:
    """The 36-byte RDT record (sequence numbers are taken modulo 2**32)."""
    c = [int(v) for v in counts]
    if len(c) != 6:
        raise ValueError(f"counts must have 6 values; got {len(c)}")
    return _RECORD.pack(rdt_sequence % _U32, ft_sequence % _U32, status % _U32, *c)


def decode_record(data: bytes) -> RDTRecord:
    """Decode a 36-byte RDT record; raises :class:`RDTError` on any other length."""
    if len(data) != RECORD_SIZE:
        raise RDTError(f"RDT record must be {RECORD_SIZE} bytes; got {len(data)}")
    v = _RECORD.unpack(data)
    return RDTRecord(v[0], v[1], v[2], v[3:])


def unpack_record(data: bytes) -> tuple:
    """Fast path: the 9 fields of a record as a tuple (caller checks the length)."""
    return _RECORD.unpack(data)


def _rotation(rot) -> np.ndarray:
    R = np.asarray(rot, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"rotation must be a finite 3x3 matrix; got shape {R.shape}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError("rotation must be a proper rotation matrix (R Rᵀ = I, det R = +1)")
    return R


@dataclass(frozen=True)
class SensorCalibration:
    """Counts → SI and the fixed sensor → base transform.

    Parameters
    ----------
    counts_per_force : float
        Counts per newton (ATI default configuration: 1,000,000).
    counts_per_torque : float
        Counts per newton-metre (a sensor configured in N·mm with 1,000,000 counts per
        N·mm has 1e9 counts per N·m).
    rotation : (3, 3)
        R_bs, sensor axes in base-frame components (columns = sensor x, y, z).
    offset : (3,)
        Position of the sensor origin in the base frame [m].

    Notes
    -----
    With (f, τ) the reading in the sensor frame about the sensor origin, the base reading
    about the base origin is ``F_b = R f`` and ``M_b = R τ + offset × (R f)``.
    """

    counts_per_force: float = 1e6
    counts_per_torque: float = 1e6
    rotation: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    offset: tuple = (0.0, 0.0, 0.0)
    _R: np.ndarray = field(init=False, repr=False, compare=False)
    _r: np.ndarray = field(init=False, repr=False, compare=False)
    _identity: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for key in ("counts_per_force", "counts_per_torque"):
            v = getattr(self, key)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{key} must be a positive number; got {v!r}")
        R = _rotation(self.rotation)
        r = np.asarray(self.offset, dtype=float)
        if r.shape != (3,) or not np.all(np.isfinite(r)):
            raise ValueError(f"offset must be 3 finite numbers [m]; got {self.offset!r}")
        object.__setattr__(self, "_R", R)
        object.__setattr__(self, "_r", r)
        object.__setattr__(self, "_identity", bool(np.array_equal(R, np.eye(3)) and not r.any()))

    def to_si(self, counts, out: np.ndarray | None = None) -> np.ndarray:
        """(6,) counts → (6,) base reading [N, N·m], base frame, about the base origin."""
        cf, ct = self.counts_per_force, self.counts_per_torque
        if out is None and self._identity:  # the per-packet path: one array, no item stores
            return np.array((counts[0] / cf, counts[1] / cf, counts[2] / cf,
                             counts[3] / ct, counts[4] / ct, counts[5] / ct))
        w = np.empty(6) if out is None else out
        w[0], w[1], w[2] = counts[0] / cf, counts[1] / cf, counts[2] / cf
        w[3], w[4], w[5] = counts[3] / ct, counts[4] / ct, counts[5] / ct
        if not self._identity:
            f = self._R @ w[:3]
            w[3:] = self._R @ w[3:] + np.cross(self._r, f)
            w[:3] = f
        return w

    def to_counts(self, base_wrench) -> np.ndarray:
        """Inverse of :meth:`to_si` (for the simulator): (6,) base reading → (6,) int counts."""
        w = np.asarray(base_wrench, dtype=float)
        f = self._R.T @ w[:3]
        tau = self._R.T @ (w[3:] - np.cross(self._r, w[:3]))
        c = np.concatenate([f * self.counts_per_force, tau * self.counts_per_torque])
        return np.clip(np.rint(c), -(2**31), 2**31 - 1).astype(np.int64)


#: outcomes of :meth:`SequenceTracker.observe`
SEQ_OK, SEQ_DUPLICATE, SEQ_LATE = 0, 1, 2


class SequenceTracker:
    """Lost, duplicated and late packets from the 32-bit ``rdt_sequence`` (wraps around).

    Each sequence number is unwrapped to the value nearest the highest seen so far. A
    number above it is new (the numbers skipped in between are counted lost); the highest
    again, or one seen before, is a duplicate; one below the highest never seen is late
    (reordered): it was counted lost when it was skipped, so ``lost`` goes down by one.
    After the stream, ``lost`` is exactly the number of sequence numbers never received
    between the first and the highest.

    Attributes
    ----------
    received, lost, duplicates, reordered : int
    """

    #: how far behind the highest a number is remembered (older late packets count as late)
    WINDOW = 1 << 16

    def __init__(self):
        self.highest: int | None = None
        self.received = 0
        self.lost = 0
        self.duplicates = 0
        self.reordered = 0
        self._first: int | None = None
        self._seen: set[int] = set()

    def observe(self, seq: int) -> tuple[int, int]:
        """Record one sequence number; return ``(outcome, gap)``.

        ``outcome`` is ``SEQ_OK``, ``SEQ_DUPLICATE`` or ``SEQ_LATE``; ``gap`` is how many
        numbers were skipped just before this one (0 unless the outcome is ``SEQ_OK``).
        """
        self.received += 1
        h = self.highest
        if h is None:
            self.highest = self._first = seq
            self._seen.add(seq)
            return SEQ_OK, 0
        d = ((seq - h + (1 << 31)) % _U32) - (1 << 31)
        u = h + d
        if d > 0:
            self.highest = u
            self._seen.add(u)
            gap = d - 1
            self.lost += gap
            if len(self._seen) > 2 * self.WINDOW:
                lo = u - self.WINDOW
                self._seen = {s for s in self._seen if s >= lo}
            return SEQ_OK, gap
        if u in self._seen:
            self.duplicates += 1
            return SEQ_DUPLICATE, 0
        self._seen.add(u)
        self.reordered += 1
        if u < self._first:  # older than the first packet: the numbers in between are missing
            self.lost += self._first - u - 1
            self._first = u
        else:
            self.lost -= 1
        return SEQ_LATE, 0
