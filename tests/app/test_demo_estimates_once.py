"""The demo estimates every sample once and images both presets from those estimates
(issue 16: one road for a run; no CSV is read back)."""

import json

import palpate.estimation.stage as stage
import palpate.io.runs as io_runs
from palpate.app.demo import PAPER_PRESET, run_demo


def test_demo_estimates_once_and_images_twice(tmp_path, monkeypatch):
    calls, reads = [], []
    real_estimate_runs, real_read_run = stage.estimate_runs, io_runs.read_run

    def counting_estimate_runs(runs, *a, **kw):
        calls.append([r.name for r in runs])
        return real_estimate_runs(runs, *a, **kw)

    def counting_read_run(*a, **kw):
        reads.append(a)
        return real_read_run(*a, **kw)

    monkeypatch.setattr(stage, "estimate_runs", counting_estimate_runs)
    monkeypatch.setattr(io_runs, "read_run", counting_read_run)
    out = tmp_path / "demo"
    assert run_demo(out, passes=1, repeats=1, progress=False, workers=1, sample_rate=10, figures=False) == 0
    manifest = json.loads((out / "experiment" / "manifest.json").read_text())
    names = [r["file"] for r in manifest["runs"]]
    assert calls == [names]          # one estimation stage call, every run once
    assert reads == []               # the simulated runs stay in memory
    for report in (out / "index.html", out / "paper" / "index.html"):
        assert "INCOMPLETE" not in report.read_text()
    s = json.loads((out / "summary.json").read_text())
    assert "refined" not in s and s["paper"]["settings"] == PAPER_PRESET
    paper = json.loads((out / "paper" / "settings.json").read_text())
    # settings.json is grouped as a settings file (issue 16)
    assert paper["stiffness"]["contact_point"] == "axis" and paper["stiffness"]["surface_exponent"] == 1.0
    assert paper["preset"] == "paper" and paper["estimation"]["pressure_offsets"] is True
