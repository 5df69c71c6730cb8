"""The rod state layout and the status codes, fixed once for the whole package.

State vector (docs/model.md §2), 18 float64 numbers, base-frame components::

    y = [ rho (3) | R (9, row-major) | n (3) | m (3) ]
          0..2      3..11              12..14  15..17

- ``rho(s)``  backbone point [m];
- ``R(s)``    rotation from the local frame (d1, d2, d3) to the base frame;
  ``R[i, j] = y[3 + 3*i + j]``, so the columns are d1, d2, d3 (d3 = tangent);
- ``n(s)``    internal force the distal material exerts on the proximal [N];
- ``m(s)``    internal moment, about ``rho(s)`` [N·m].

Batch arrays always put the sample axis first: ``(N, 18)``, ``(N, 3, 3)`` and so on.

Status codes are per sample; 0 means a valid result. Every batch result carries
them, and a failed sample never aborts the batch (docs/model.md §4: "report it for that
sample, don't guess").
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["Status", "RHO", "ROT", "N", "M", "STATE_SIZE",
           "ST_OK", "ST_BAD_INPUT", "ST_NO_STRETCH_ROOT", "ST_STEP_UNDERFLOW", "ST_MAX_STEPS",
           "ST_NON_FINITE"]

RHO = slice(0, 3)
ROT = slice(3, 12)
N = slice(12, 15)
M = slice(15, 18)
STATE_SIZE = 18


class Status(IntEnum):
    """Per-sample outcome of an estimate, a shooting solve or a simulated sample."""

    OK = 0
    #: non-finite or malformed input (pressure or wrench)
    BAD_INPUT = 1
    #: the stretch equation of docs/model.md §4 has no root: the section failed
    #: (ballooning, braid locked or collapse)
    NO_STRETCH_ROOT = 2
    #: the adaptive step size fell below its floor
    STEP_UNDERFLOW = 3
    #: more integration steps than the limit
    MAX_STEPS = 4
    #: the state became non-finite (blow-up)
    NON_FINITE = 5
    #: shooting did not reach its tolerance
    NOT_CONVERGED = 6
    #: a sensor channel hit its rated range (simulator)
    SATURATED = 7
    #: the contact left the phantom's footprint (simulator)
    OFF_PHANTOM = 8

    @classmethod
    def describe(cls, code: int) -> str:
        try:
            return cls(int(code)).name.lower()
        except ValueError:
            return f"unknown({int(code)})"


# The codes the compiled kernels return, as plain module-level ints: numba freezes
# module globals at compile time, so these cost nothing in the kernels (an IntEnum member
# would not type in nopython code).
ST_OK = int(Status.OK)
ST_BAD_INPUT = int(Status.BAD_INPUT)
ST_NO_STRETCH_ROOT = int(Status.NO_STRETCH_ROOT)
ST_STEP_UNDERFLOW = int(Status.STEP_UNDERFLOW)
ST_MAX_STEPS = int(Status.MAX_STEPS)
ST_NON_FINITE = int(Status.NON_FINITE)
