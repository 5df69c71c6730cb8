"""The live view drops frames, never blocks the estimator loop."""

import os
import time

import numpy as np

from palpate.live.sources import LiveSample
from palpate.rod import Estimator


def test_slow_viewer_drops_frames_without_blocking(robot, inputs, tmp_path):
    from palpate.live.view import LiveView

    t, P, W = inputs
    # a viewer that needs 50 ms per frame (and seconds to start: it is a process)
    view = LiveView(robot, spawn=False, save=tmp_path / "v.rrd", queue_size=2, frame_time=0.05)
    est = Estimator(robot)
    outs = [(LiveSample(float(t[i]), 0, i, P[i], W[i]), est.update(t[i], P[i], W[i])) for i in range(100)]
    a = time.perf_counter()
    for s, o in outs:
        view.offer(s, o)
    offered = time.perf_counter() - a
    assert offered < 0.05  # 100 offers while the viewer needs 50 ms per frame
    view.close()
    # every frame is shown or counted dropped; the viewer shows the newest it finds, so
    # a burst of 100 in < 50 ms leaves it a few frames to show, not 100
    assert view.shown + view.dropped == 100
    assert 1 <= view.shown <= 4
    assert (tmp_path / "v.rrd").stat().st_size > 0
    assert not view.note


def test_viewer_is_its_own_process_and_exits_cleanly(robot, tmp_path):
    """The viewer runs in another process (its Python work cannot hold this process's
    GIL), and ends with the stream: exit code 0, no note."""
    from palpate.live.view import LiveView

    view = LiveView(robot, spawn=False, save=tmp_path / "v.rrd")
    try:
        assert view.wait_ready(60.0) and view.wait_ready(0.0)
        assert view._proc.pid != os.getpid() and view._proc.poll() is None
    finally:
        view.close()
    assert view._proc.returncode == 0 and not view.note and view.shown == view.dropped == 0


def test_view_shape_is_the_estimators(robot, inputs):
    """The backbone the view draws comes from the estimator's own shape points: the tip
    point equals the batch estimate's shape end."""
    from palpate.rod import estimate

    t, P, W = inputs
    e = estimate(robot, W[:1], P[:1], shape_points=21)
    s = Estimator(robot, shape_points=21).update(0.0, P[0], W[0])
    np.testing.assert_array_equal(s.shape, e.shape[0])
