"""Warnings as data: one typed record of a problem met, and the one collection the stages
return it in.

The estimation stage (:mod:`palpate.estimation`), the imaging (:mod:`palpate.imaging`)
and the study hand back what they assumed, skipped or could not compute as
:class:`Notices` in their results, never printed: only :mod:`palpate.app` shows them
(``palpate: warning: …``) and writes them into the reports. A notice's ``kind`` says what
sort of problem it is (an enum, so a filter cannot be misspelt), its ``message`` says it
in words that name the run, the value and what to do, and ``run`` / ``samples`` carry its
context for a program.

This module imports nothing of palpate: every layer may use it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import StrEnum

__all__ = ["NoticeKind", "Notice", "Notices"]


class NoticeKind(StrEnum):
    """What sort of problem a :class:`Notice` reports."""

    #: a file, column or cell that could not be read or used as given (the reader's word)
    INPUT = "input"
    #: a whole run left out (of the estimation or of the imaging)
    RUN_SKIPPED = "run_skipped"
    #: a default stood in for something the input did not give
    ASSUMED = "assumed"
    #: inputs outside the robot's working range: a wrong unit, an implausible value
    PLAUSIBILITY = "plausibility"
    #: the tare or its free-hanging reference fell back to a simpler one
    TARE = "tare"
    #: no covariance (σ) where one was asked for
    NO_UNCERTAINTY = "no_uncertainty"
    #: samples excluded from a run (status, non-finite values)
    SAMPLES_EXCLUDED = "samples_excluded"
    #: how a run's contact window was found (or that it was not)
    CONTACT = "contact"
    #: the common y_t grid or a run's y_t on it
    GRID = "grid"
    #: a quantity undefined where it was wanted (k at d ≈ 0, every estimate NaN)
    UNDEFINED = "undefined"
    #: a scenario pair (or the rigid probe's indentations) that could not be formed
    PAIR = "pair"
    #: nothing left to compute on
    NOTHING = "nothing"
    #: a figure that could not be drawn
    FIGURE = "figure"
    #: an output file that could not be written
    OUTPUT = "output"
    #: the digital twin's word on a simulated run
    SIMULATION = "simulation"


@dataclass(frozen=True)
class Notice:
    """One problem met.

    Attributes
    ----------
    kind : what sort of problem (:class:`NoticeKind`)
    message : the problem in words, naming the run, the value and what to do; what
        ``str()`` of the notice gives, and what the app prints
    run : the run (file name) it concerns, or None
    samples : how many samples it concerns, or None
    """

    kind: NoticeKind
    message: str
    run: str | None = None
    samples: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.kind, NoticeKind):
            raise TypeError(f"Notice.kind must be a NoticeKind, got {self.kind!r}")
        if not isinstance(self.message, str) or not self.message:
            raise TypeError(f"Notice.message must be a non-empty str, got {self.message!r}")

    def __str__(self) -> str:
        return self.message

    def to_dict(self) -> dict:
        """JSON-ready: kind (its value), message, run, samples."""
        return {"kind": self.kind.value, "message": self.message, "run": self.run, "samples": self.samples}


class Notices(tuple):
    """An ordered, immutable collection of :class:`Notice` (a tuple that holds nothing else).

    ``a + b`` joins two collections; :meth:`of` and :meth:`for_run` filter;
    :meth:`texts` gives the messages. Build one with ``Notices([...])`` or
    :meth:`one`.
    """

    __slots__ = ()

    def __new__(cls, items: Iterable[Notice] = ()) -> Notices:
        items = tuple(items)
        for n in items:
            if not isinstance(n, Notice):
                raise TypeError(f"Notices hold Notice records only, got {type(n).__name__}: {n!r}")
        return super().__new__(cls, items)

    @classmethod
    def one(cls, kind: NoticeKind, message: str, *, run: str | None = None,
            samples: int | None = None) -> Notices:
        """A collection of one notice."""
        return cls((Notice(kind, message, run, samples),))

    @classmethod
    def wrap(cls, kind: NoticeKind, messages: Iterable[str], *, run: str | None = None) -> Notices:
        """Notices of one ``kind`` from the plain messages of a lower layer (a reader)."""
        return cls(Notice(kind, m, run) for m in messages)

    def __add__(self, other: Iterable[Notice]) -> Notices:
        return Notices((*self, *Notices(other)))

    def __radd__(self, other: Iterable[Notice]) -> Notices:
        return Notices((*Notices(other), *self))

    def of(self, *kinds: NoticeKind) -> Notices:
        """The notices of these kinds, in order."""
        return Notices(n for n in self if n.kind in kinds)

    def for_run(self, run: str) -> Notices:
        """The notices about ``run``."""
        return Notices(n for n in self if n.run == run)

    def texts(self) -> tuple[str, ...]:
        """The messages, in order."""
        return tuple(n.message for n in self)

    def to_list(self) -> list[dict]:
        """JSON-ready list of :meth:`Notice.to_dict`."""
        return [n.to_dict() for n in self]

    def __repr__(self) -> str:
        return f"Notices({list(self)!r})"
