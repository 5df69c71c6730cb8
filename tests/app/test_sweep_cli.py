"""``palpate sweep`` end to end on a tiny raster: its files and their contracts."""

import json

import numpy as np
import pytest

from palpate.app.cli.main import main
from palpate.app.sweep import DEFAULT_FORCES
from palpate.io import read_run
from palpate.io.columns import CONTINUUM_COLUMNS, TRACK_PHASE
from palpate.io.manifest import read_manifest

KEYS = ("strategy", "force_command_N", "force_rms_error_pct", "path_error_mm", "probing_time_s",
        "control_step_us", "nodule")


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    rc = main(["sweep", "-o", str(out), "--lanes", "1", "--half-length", "0.003", "--no-noise",
               "--overwrite", "-q"])
    assert rc == 0
    return out


def test_sweep_json_has_the_issue_keys(swept):
    doc = json.loads((swept / "sweep.json").read_text())
    for k in KEYS:
        assert k in doc
    assert doc["strategy"] == "raster" and doc["force_command_N"] == list(DEFAULT_FORCES)
    assert set(doc["path_error_mm"]) >= {"mean", "p95"}
    assert set(doc["control_step_us"]) >= {"median", "p99"}
    assert doc["tracking_samples"] > 100 and not doc["vented"]
    assert doc["force_rms_error_pct"] is not None and doc["probing_time_s"] > 0
    # the runs were imaged: a nodule answer, true or false, with the reason
    nod = doc["nodule"]
    assert isinstance(nod["detected"], bool) and nod["reason"] and nod["true_centre_m"] is not None
    assert (nod["centre_m"] is None) == (not nod["detected"])


def test_index_html_answers_first_with_the_paths_and_the_force(swept):
    page = (swept / "index.html").read_text()
    first = page.index("class='answer")
    assert first < page.index("<figure>")
    assert ("Nodule found" in page) or ("No nodule found" in page)
    for png in ("sweep_paths.png", "force_tracking.png"):
        assert (swept / "figures" / png).stat().st_size > 1000
    assert "imaging/index.html" in page and (swept / "imaging" / "index.html").is_file()


def test_each_lane_is_swept_at_both_forces_twice_alternating(swept):
    man, _ = read_manifest(swept)
    got = [(r.scenario, r.repeat) for r in man.runs]
    assert got == [("sweep-0.1N", 1), ("sweep-0.1N", 2), ("sweep-0.3N", 1), ("sweep-0.3N", 2)]
    ends = []
    for r in man.runs:
        run = read_run(swept / r.file)
        trk = run.control_phase == TRACK_PHASE
        set_y = np.array(run.extra["set_y"], dtype=float)[trk]
        ends.append((set_y[0], set_y[-1]))
        assert np.all(np.diff(set_y) * (1 if r.repeat == 1 else -1) >= 0)  # r1 along +y, r2 along -y
    assert all(abs(a[1] - b[0]) < 1e-3 for a, b in zip(ends, ends[1:]))  # each starts where the last ended


def test_palpate_image_reads_a_sweep(swept, tmp_path):
    assert main(["image", str(swept), "-o", str(tmp_path / "img"), "--no-figures", "--no-progress"]) == 0
    d = json.loads((tmp_path / "img" / "imaging.json").read_text())
    assert {r["trim_method"] for r in d["runs"]} == {"control_phase"}  # the tracking samples
    assert d["settings"]["stiffness"]["pairs"] == [["sweep-0.1N", "sweep-0.3N"]]
    assert d["settings"]["detection"]["localise"] == "filter"  # no free sideways push on a sweep
    assert "sweep-0.1N-sweep-0.3N" in d["summary"]["stiffness_error_pct_by_scenario"]


def test_runs_keep_todays_columns_plus_commands(swept):
    man, _ = read_manifest(swept)
    assert len(man.runs) == 4 and man.runs[0].probe == "continuum"
    cols = (swept / man.runs[0].file).read_text().splitlines()[0].split(",")
    assert tuple(cols[:len(CONTINUUM_COLUMNS)]) == CONTINUUM_COLUMNS
    assert {"cmd_p1", "cmd_p2", "cmd_p3", "set_x", "set_y", "set_fn", "control_phase"} <= set(cols)
    run = read_run(swept / man.runs[0].file)  # the one reader takes it, extras kept as text
    cmd = np.array(run.extra["cmd_p1"], dtype=float)
    assert cmd.size == run.t.size and np.all(np.isfinite(cmd)) and np.all(cmd >= 0.0)


def test_active_strategy_writes_the_same_keys_and_its_points(tmp_path):
    out = tmp_path / "active"
    rc = main(["sweep", "-o", str(out), "--strategy", "active", "--budget", "2", "--no-noise", "-q"])
    assert rc == 0
    doc = json.loads((out / "sweep.json").read_text())
    for k in KEYS:
        assert k in doc
    assert doc["strategy"] == "active" and doc["force_command_N"] == [0.1, 0.3]
    assert doc["stop"] == "budget" and doc["probing_time_s"] >= 2.0 and not doc["vented"]
    assert set(doc["nodule"]) >= {"detected", "centre_m", "error_mm"}
    pts = doc["points"]
    assert len(pts) == doc["presses"] >= 2 and pts[0]["target_m"] == [0.0, 0.1]
    assert all(p["k_N_per_m"] > 0 for p in pts)
    man, _ = read_manifest(out)
    assert len(man.runs) == len(pts)  # one run file per press
    run = read_run(out / man.runs[0].file)
    assert run.t.size == man.runs[0].samples


def test_active_strategy_needs_two_forces(tmp_path, capsys):
    assert main(["sweep", "-o", str(tmp_path / "x"), "--strategy", "active", "--force", "0.3", "0.1"]) == 1
    assert "F_LOW < F_HIGH" in capsys.readouterr().err
