"""``palpate sweep`` end to end on a tiny raster: its files and their contracts."""

import json

import numpy as np
import pytest

from palpate.app.cli.main import main
from palpate.io import read_run
from palpate.io.columns import CONTINUUM_COLUMNS
from palpate.io.manifest import read_manifest

KEYS = ("strategy", "force_command_N", "force_rms_error_pct", "path_error_mm", "probing_time_s",
        "control_step_us", "nodule")


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    rc = main(["sweep", "-o", str(out), "--lanes", "1", "--half-length", "0.002", "--no-noise",
               "--overwrite", "-q"])
    assert rc == 0
    return out


def test_sweep_json_has_the_issue_keys(swept):
    doc = json.loads((swept / "sweep.json").read_text())
    for k in KEYS:
        assert k in doc
    assert doc["strategy"] == "raster" and doc["force_command_N"] == [0.3]
    assert set(doc["path_error_mm"]) >= {"mean", "p95"}
    assert set(doc["control_step_us"]) >= {"median", "p99"}
    assert doc["nodule"]["detected"] is None  # imaging from sweeps not built: no made-up answer
    assert doc["tracking_samples"] > 100 and not doc["vented"]
    assert doc["force_rms_error_pct"] is not None and doc["probing_time_s"] > 0


def test_runs_keep_todays_columns_plus_commands(swept):
    man, _ = read_manifest(swept)
    assert len(man.runs) == 1 and man.runs[0].probe == "continuum"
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
