"""The ``flags`` column of a live estimate file: one bit per thing that went wrong.

A flag marks the row it is on. Events that have no row of their own (lost packets,
malformed datagrams or lines) mark the next row written, so nothing passes unnoticed.
Bit meanings are listed in ``docs/live.md``.
"""

from __future__ import annotations

from enum import IntFlag

__all__ = ["Flag"]


class Flag(IntFlag):
    """Bits of the ``flags`` column (0 = nothing to report)."""

    #: one or more rdt_sequence numbers were skipped just before this packet
    LOST_BEFORE = 1
    #: this rdt_sequence was received before: the row is not estimated again
    DUPLICATE = 2
    #: arrived after a higher rdt_sequence (reordered); estimated at its arrival time
    LATE = 4
    #: the sensor's RDT status word is non-zero
    SENSOR_STATUS = 8
    #: the paired pressure sample is older than the limit
    PRESSURE_STALE = 16
    #: no pressure sample has arrived yet: the row is not estimated
    NO_PRESSURE = 32
    #: malformed F/T datagram(s) were received since the previous row
    MALFORMED_PACKET = 64
    #: malformed pressure line(s) were received since the previous row
    MALFORMED_PRESSURE = 128
    #: pressure line(s) from a sender other than the configured one were ignored
    FOREIGN_PRESSURE = 256
