"""The batch estimator on all cores gives the one-core numbers bit for bit."""

import numpy as np
import pytest

from palpate.config import load_robot
from palpate.rod import estimate, solve


@pytest.fixture(scope="module")
def batch():
    robot = load_robot("stiff-flop")
    rng = np.random.default_rng(5)
    n = 16
    P = rng.uniform(-0.1, 0.6, size=(n, 3)) * 101325.0
    T = np.zeros((n, 6))
    T[:, :3] = rng.normal(size=(n, 3)) * 0.3
    res = solve(robot, P, T, warm_start=False)
    W = np.tile(res.base_wrench, (20, 1))
    P = np.tile(P, (20, 1))
    W[7] = np.nan  # bad input: its status and NaN outputs must match too
    P[100] = [3.0e5, 3.0e5, 3.0e5]  # ballooning: a failed sample
    return robot, W[:317], P[:317]  # not a multiple of the block count


@pytest.mark.parametrize("shape_points", [0, 11])
def test_all_cores_equal_one_core(batch, shape_points):
    robot, W, P = batch
    one = estimate(robot, W, P, shape_points=shape_points, workers=1)
    many = estimate(robot, W, P, shape_points=shape_points, workers=None)
    two = estimate(robot, W, P, shape_points=shape_points, workers=2)
    assert np.count_nonzero(one.status) >= 2
    for r in (many, two):
        for name in ("contact", "tip_wrench", "tip_frame", "status", "n_steps", "shape"):
            a, b = getattr(one, name), getattr(r, name)
            if a is None:
                assert b is None
            else:
                np.testing.assert_array_equal(a, b, err_msg=name)


def test_small_batches_and_bad_workers(batch):
    robot, W, P = batch
    np.testing.assert_array_equal(estimate(robot, W[:3], P[:3], workers=2).contact,
                                  estimate(robot, W[:3], P[:3], workers=1).contact)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="workers"):
            estimate(robot, W[:100], P[:100], workers=bad)


def test_row_kernel_on_threads_equals_one_core(batch):
    """RowKernel (the streamed file's kernel, GIL released) run on uneven row ranges from
    several threads at once gives estimate's numbers bit for bit, failed samples too."""
    from concurrent.futures import ThreadPoolExecutor

    from palpate.rod.forward import RowKernel

    robot, W, P = batch
    one = estimate(robot, W, P, workers=1)
    k = RowKernel(robot)
    out = k.outputs(len(W))
    edges = [0, 1, 40, 41, 150, 260, len(W)]
    with ThreadPoolExecutor(3) as pool:
        list(pool.map(lambda lohi: k.run(W, P, out, *lohi), zip(edges[:-1], edges[1:])))
    for name in ("contact", "tip_wrench", "tip_frame", "status", "n_steps"):
        np.testing.assert_array_equal(getattr(one, name), getattr(out, name), err_msg=name)
    with pytest.raises(ValueError, match="out of a batch"):
        k.run(W, P, out, 10, len(W) + 1)
