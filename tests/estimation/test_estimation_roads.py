"""One estimation stage: ``palpate validate``'s forward mode and the live replay estimate a
rig's raw channels on the same road as ``palpate estimate`` (the set-up tables, then the
kernel), for a robot with set-up tables and one without."""

from __future__ import annotations

import numpy as np
import pytest

from palpate.calibration.setup import raw_to_model, setup_tables
from palpate.calibration.validation import validate_recording
from palpate.config import load_robot
from palpate.estimation import estimate_samples, sample_estimator
from palpate.io.recording import Recording
from palpate.live import CsvSink, LivePipeline, ReplaySource
from palpate.rod import Estimator, estimate, solve

EST = ("px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz")


@pytest.fixture(scope="module")
def rig():
    """(robot with set-up tables, raw base channels (N,6), raw pressures (N,3)): model
    inputs shot from random tip loads, then turned back into the rig's raw channels by
    inverting its [bias], [mount] and [pressure] tables, so the estimates converge."""
    from palpate.config.rig import PressureConfig

    robot = load_robot("tmtdyn-stiff-flop")  # the shipped rig: [bias] and [mount] tables
    robot = robot.model_copy(update={"pressure": PressureConfig(pairs=(2, 3, 1), offsets=(150.0, -80.0, 40.0))})
    assert all(setup_tables(robot))
    rng = np.random.default_rng(3)
    n = 40
    p = rng.uniform(0.0, 0.5, size=(n, 3)) * 1e5
    load = np.zeros((n, 6))
    load[:, :3] = rng.normal(size=(n, 3)) * 0.1
    res = solve(robot, p, load, warm_start=False)
    w_model, p_model = res.base_wrench[res.converged], p[res.converged]
    # invert base_reading: F = s_f F_raw (R K)^T, M = s_m M_raw R^T + o × F
    m = robot.mount
    RK = np.asarray(m.rotation) @ np.asarray(m.force_gain)
    F = w_model[:, :3]
    f_raw = np.linalg.solve(RK, (F / m.force_scale).T).T
    m_raw = ((w_model[:, 3:] - np.cross(np.asarray(m.offset), F)) / m.moment_scale) @ np.asarray(m.rotation)
    base_raw = np.concatenate([f_raw, m_raw], axis=1) - np.asarray(robot.bias.base)
    p_raw = np.empty_like(p_model)
    for k, pair in enumerate(robot.pressure.pairs):
        p_raw[:, k] = p_model[:, pair - 1]
    p_raw += np.asarray(robot.pressure.offsets)
    bw, pr = raw_to_model(robot, base_raw, p_raw)  # the round trip holds
    np.testing.assert_allclose(bw, w_model, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(pr, p_model, rtol=1e-12, atol=1e-9)
    return robot, base_raw, p_raw


def test_samples_road_maps_the_raw_channels(rig):
    robot, base_raw, p_raw = rig
    e = estimate_samples(robot, base_raw, p_raw, chunk_size=7)
    ref = estimate(robot, *raw_to_model(robot, base_raw, p_raw))
    np.testing.assert_array_equal(e.status, ref.status)
    assert (e.status == 0).mean() > 0.9
    np.testing.assert_array_equal(e.contact, ref.contact)  # chunking changes no bit
    np.testing.assert_array_equal(e.tip_wrench, ref.tip_wrench)


def test_validate_forward_mode_is_the_stage(rig):
    robot, base_raw, p_raw = rig
    n = len(base_raw)
    rec = Recording(None, np.arange(n) * 0.05, p_raw, base=base_raw, tip=np.zeros((n, 6)))
    res = validate_recording(robot, rec, "forward", estimate=estimate_samples)
    e = estimate_samples(robot, base_raw, p_raw)
    np.testing.assert_array_equal(res.force_est_base, e.tip_wrench[:, :3])
    np.testing.assert_array_equal(res.status, np.where(e.status == 0, 0, 1))


def test_live_replay_estimates_on_the_stage_road(rig, tmp_path):
    robot, base_raw, p_raw = rig
    n = len(base_raw)
    t = np.arange(n) * 1e-3
    st = LivePipeline(ReplaySource(t, p_raw, base_raw, speed=0), sample_estimator(robot),
                      CsvSink(tmp_path / "r.csv")).run()
    assert st.rows == n
    rows = np.genfromtxt(tmp_path / "r.csv", delimiter=",", names=True, dtype=None, encoding=None)
    live = np.array([rows[c] for c in EST], dtype=float).T
    e = estimate_samples(robot, base_raw, p_raw)
    ok = e.status == 0
    np.testing.assert_array_equal(rows["status"], e.status)
    # one sample at a time vs a batch: the same road, equal to the last bits of a 3x3 product
    np.testing.assert_allclose(live[ok], np.concatenate([e.contact, e.tip_wrench], axis=1)[ok],
                               rtol=1e-12, atol=1e-14)
    # the raw channels straight into the kernel (the road before) are far off
    raw = estimate(robot, base_raw, p_raw)
    both = ok & (raw.status == 0)
    assert np.abs(raw.contact[both] - e.contact[both]).max() > 1e-3
    # the file's inputs are the raw channels: a run file for palpate estimate with this robot
    np.testing.assert_array_equal(np.array([rows[c] for c in ("p1", "p2", "p3")], dtype=float).T, p_raw)


def test_a_robot_without_set_up_tables_streams_through_the_kernel_itself():
    robot = load_robot("stiff-flop")
    assert setup_tables(robot) == (False, False)
    est = sample_estimator(robot, shape_points=5)
    assert type(est) is Estimator and len(est.shape_s) == 5  # nothing added per sample
