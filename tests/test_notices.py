"""Warnings as data (palpate.notices): typed kinds, one immutable collection."""

from __future__ import annotations

import dataclasses
import pickle

import pytest

from palpate.notices import Notice, NoticeKind, Notices


def test_a_notice_is_typed_and_frozen():
    n = Notice(NoticeKind.RUN_SKIPPED, "r.csv: missing the base reading; skipped", run="r.csv")
    assert str(n) == "r.csv: missing the base reading; skipped"
    assert n.to_dict() == {"kind": "run_skipped", "message": str(n), "run": "r.csv", "samples": None}
    with pytest.raises(dataclasses.FrozenInstanceError):
        n.message = "x"
    with pytest.raises(TypeError, match="NoticeKind"):
        Notice("run_skipped", "a string is not a kind")
    with pytest.raises(TypeError, match="message"):
        Notice(NoticeKind.INPUT, "")


def test_the_collection_holds_notices_only_and_filters_by_kind_and_run():
    a = Notices.one(NoticeKind.INPUT, "a.csv: not found", run="a.csv")
    b = Notices.wrap(NoticeKind.PLAUSIBILITY, ["b.csv: kPa read as Pa?"], run="b.csv")
    both = a + b
    assert isinstance(both, Notices) and len(both) == 2
    assert both.of(NoticeKind.PLAUSIBILITY) == b and both.for_run("a.csv") == a
    assert both.texts() == ("a.csv: not found", "b.csv: kPa read as Pa?")
    assert isinstance(() + both, Notices)
    with pytest.raises(TypeError, match="Notice records only"):
        Notices(["a plain string"])
    with pytest.raises(TypeError, match="Notice records only"):
        a + ["a plain string"]
    with pytest.raises(TypeError):
        both[0] = a[0]  # immutable


def test_notices_cross_a_process_boundary():
    # the study returns them from Dask workers
    n = Notices.one(NoticeKind.SAMPLES_EXCLUDED, "r: 3 of 9 samples excluded", run="r", samples=3)
    back = pickle.loads(pickle.dumps(n))
    assert back == n and isinstance(back, Notices) and back[0].kind is NoticeKind.SAMPLES_EXCLUDED
