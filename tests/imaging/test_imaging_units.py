"""The estimation stage warns, naming the run, when a run's pressures look like the wrong unit."""

import json
from types import SimpleNamespace

import numpy as np

from palpate.estimation import estimate_manifest
from palpate.io import write_run
from palpate.notices import NoticeKind


def _estimator(status):
    def est(robot, bw, p):
        n = len(bw)
        return SimpleNamespace(contact=np.zeros((n, 3)), tip_wrench=np.zeros((n, 6)),
                               tip_frame=np.broadcast_to(np.eye(3), (n, 3, 3)).copy(),
                               status=np.full(n, status))
    return est


def _experiment(tmp_path, pressures):
    n = len(pressures)
    write_run(tmp_path / "r.csv", np.arange(n) * 0.02, pressures, np.zeros((n, 6)),
              slider_y=np.arange(n) * 1e-4)
    man = {"format": "palpate-experiment/1", "surface_height": 0.089, "runs": [
        {"file": "r.csv", "scenario": "I", "repeat": 1, "probe": "continuum", "pass_x": 0.0}]}
    (tmp_path / "manifest.json").write_text(json.dumps(man))
    return tmp_path / "manifest.json"


def test_atm_values_in_a_pa_file_are_flagged(tmp_path):
    man = _experiment(tmp_path, np.tile([0.25, 0.42, 0.5], (40, 1)))
    _, _, warns = estimate_manifest(man, estimator=_estimator(0))
    assert any("r.csv" in w and "every pressure is below 3.15e+03 Pa" in w for w in warns.texts()), warns
    unit = warns.of(NoticeKind.PLAUSIBILITY)  # typed: the kind and the run, not only words
    assert unit and all(n.run == "r.csv" for n in unit)


def test_ballooning_runs_are_flagged(tmp_path):
    man = _experiment(tmp_path, np.tile([0.25, 0.42, 0.5], (40, 1)) * 101325.0 ** 2)
    _, _, warns = estimate_manifest(man, estimator=_estimator(2))  # Status.NO_STRETCH_ROOT
    assert any("r.csv" in w and "40 of 40 rows came back no_stretch_root" in w for w in warns.texts())


def test_plausible_pressures_are_quiet(tmp_path):
    man = _experiment(tmp_path, np.tile([0.25, 0.42, 0.5], (40, 1)) * 101325.0)
    _, _, warns = estimate_manifest(man, estimator=_estimator(0))
    assert not any("pressure" in w for w in warns.texts()), warns
