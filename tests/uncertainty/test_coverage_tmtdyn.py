"""Coverage of the tip-force σ on the real Load1 recording: the pipeline runs on a decimated
subset and gives finite fractions in [0, 1] and a positive σ (docs/uncertainty.md).

The data sits beside the repository, ``../shared/data/tmtdyn`` (override with the
environment variable PALPATE_TMTDYN); the test skips, saying so, when it is absent.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from palpate.calibration.coverage import rest_noise, tip_force_coverage
from palpate.config import load_robot
from palpate.io.recording import read_recording

DATA = Path(os.environ.get("PALPATE_TMTDYN", Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "tmtdyn"))
pytestmark = pytest.mark.skipif(not (DATA / "Load1.csv").exists(),
                                reason=f"TMTDyn recording Load1.csv not found in {DATA} (set PALPATE_TMTDYN)")


def test_shipped_noise_is_the_rest_segment():
    robot = load_robot("tmtdyn-stiff-flop")
    measured = rest_noise(robot, read_recording(DATA / "Load1.csv"), 5.5)
    np.testing.assert_allclose(robot.noise.base_std, measured.base_std, rtol=2e-3)
    np.testing.assert_allclose(robot.noise.pressure_std, measured.pressure_std, rtol=2e-3)


def test_coverage_pipeline_on_a_decimated_subset():
    robot = load_robot("tmtdyn-stiff-flop")
    rec = read_recording(DATA / "Load1.csv")
    # every 8th sample plus every 2nd of the first push, so that pushed samples are in
    pushed = np.flatnonzero(np.linalg.norm(rec.tip[:, :3], axis=1) > 0.3)[:40:2]
    index = np.union1d(np.arange(0, len(rec), 8), pushed)
    c = tip_force_coverage(robot, rec, index=index)
    assert c["samples"] == len(index) and c["failed"] == 0 and c["pushed"] > 0
    assert np.all(c["sigma"] > 0) and np.all(np.isfinite(c["sigma"]))
    for key in ("all", "pushed_part"):
        for q in ("cover1", "cover2"):
            v = c[key][q]
            assert v.shape == (3,) and np.all(np.isfinite(v)) and np.all((v >= 0) & (v <= 1))
        assert np.all(c[key]["cover2"] >= c[key]["cover1"])


def test_model_error_term_adds_to_the_tip_force_covariance():
    from palpate.rod.uncertainty import estimate_uncertainty

    robot = load_robot("tmtdyn-stiff-flop")
    rec = read_recording(DATA / "Load1.csv")
    from palpate.calibration.setup import base_reading, pair_pressures

    i = np.arange(0, len(rec), 200)
    w, p = base_reading(robot, rec.base[i]), pair_pressures(robot, rec.pressures[i])
    a = estimate_uncertainty(robot, w, p)
    b = estimate_uncertainty(robot, w, p, include_model=False)
    np.testing.assert_allclose(a.cov - b.cov, np.broadcast_to(robot.noise.model_covariance(), a.cov.shape),
                               atol=1e-15)
    np.testing.assert_array_equal(a.cov_white, b.cov_white)  # the white part never has it
