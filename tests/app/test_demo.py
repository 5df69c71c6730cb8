"""A small ``palpate demo`` end to end (twin at 10 Hz, one pass, one repeat, no figures):
it runs in seconds, writes both reports and a ``summary.json`` with the documented keys."""

import json
import math

import pytest

from palpate.app.cli.main import main
from palpate.app.demo import TARGETS

HEADLINE = ("tip_force_error_pct", "surface_error_mm", "kz_error_pct", "ky_error_pct", "nodule_error_mm",
            "nodule_detected", "nodule_probe", "nodule_detected_continuum", "nodule_error_mm_continuum")
KEYS = (*HEADLINE, "elapsed_s", "simulate_s", "targets", "meets_target", "settings", "paper",
        "paper_comparison", "paper_figures", "continuum_only", "experiment", "report", "warnings", "imaging")


def _number_or_none(v):
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v))


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    rc = main(["demo", "-o", str(out), "--force", "--passes", "1", "--repeats", "1", "--sample-rate", "10",
               "--no-figures", "--workers", "1", "--no-progress"])
    return rc, out, json.loads((out / "summary.json").read_text())


def test_small_demo_writes_both_reports(demo):
    rc, out, s = demo
    assert rc == 0
    assert (out / "index.html").is_file() and (out / "paper" / "index.html").is_file()
    assert s["report"] == str(out / "index.html") and s["paper"]["report"] == str(out / "paper" / "index.html")
    runs = json.loads((out / "experiment" / "manifest.json").read_text())["runs"]
    assert s["experiment"] == {**s["experiment"], "runs": len(runs), "passes": 1, "repeats": 1, "seed": 0,
                               "sample_rate_hz": 10.0, "figures": False}
    assert {r["scenario"] for r in runs} == {"I", "II", "III", "IV"}


def test_summary_json_keys_and_types(demo):
    _, _, s = demo
    missing = [k for k in KEYS if k not in s]
    assert not missing, missing
    assert s["targets"] == TARGETS
    for block in (s, s["paper"]):
        assert all(k in block for k in HEADLINE)
        # a scenario whose run is too short at 10 Hz after trimming has no figure (a warning says so)
        assert block["tip_force_error_pct"] and set(block["tip_force_error_pct"]) <= {"I", "II", "III"}
        assert all(_number_or_none(v) for v in block["tip_force_error_pct"].values())
        for k in ("surface_error_mm", "kz_error_pct", "ky_error_pct", "nodule_error_mm", "nodule_error_mm_continuum"):
            assert _number_or_none(block[k]), (k, block[k])
        assert isinstance(block["nodule_detected"], bool) and isinstance(block["nodule_detected_continuum"], bool)
        assert set(block["meets_target"]) == set(TARGETS)
        assert all(v in (True, False, None) for v in block["meets_target"].values())
    assert s["elapsed_s"] > s["simulate_s"] > 0
    assert isinstance(s["warnings"], list) and all(isinstance(w, str) for w in s["warnings"])
    assert s["elapsed_s"] >= s["simulate_s"] + s["estimate_s"] + s["imaging_s"] - 1e-6
    assert s["estimate_s"] > 0 and s["imaging_s"] > 0


def test_paper_imaging_in_its_own_process_gives_the_same_report(demo, tmp_path):
    # two workers: the paper preset is imaged in a second process (app/demo.py); the numbers
    # are those of the serial demo (workers=1), the report written the same way
    _, out1, s1 = demo
    out2 = tmp_path / "demo2"
    assert main(["demo", "-o", str(out2), "--passes", "1", "--repeats", "1", "--sample-rate", "10",
                 "--no-figures", "--workers", "2", "--no-progress"]) == 0
    s2 = json.loads((out2 / "summary.json").read_text())
    p1, p2 = (json.dumps({k: v for k, v in s["paper"].items() if k != "report"}, sort_keys=True) for s in (s1, s2))
    assert p1 == p2
    timing = ("imaging_s", "elapsed_s")  # wall times, the only entries that may differ
    i1, i2 = ({k: v for k, v in json.loads((o / "paper" / "imaging.json").read_text())["summary"].items()
               if k not in timing} for o in (out1, out2))
    assert i1 == i2
    assert "INCOMPLETE" not in (out2 / "paper" / "index.html").read_text()
