"""The base force gain by Deming regression, the lines' pull, and their place in the raw map."""

from __future__ import annotations

import numpy as np
import pytest

from palpate.calibration.gain_eiv import deming_gain, line_pull, ols_gain
from palpate.calibration.setup import raw_to_model
from palpate.config import load_robot
from palpate.estimation.inputs import RigInputs

# a gain like the tmtdyn preset's inverse: z row 0.78, cross-talk 0.1-0.4
K_TRUE = np.array([[1.05, 0.06, -0.09], [-0.25, 1.20, 0.39], [0.16, 0.24, 0.78]])
SX = np.array([0.014, 0.013, 0.028])  # base noise [N] (tmtdyn: Mini40 + extra)
SY = 0.004  # tip sensor noise [N]


def _data(n=20000, seed=1, spread=(0.04, 0.04, 0.06)):
    rng = np.random.default_rng(seed)
    x_true = rng.standard_normal((n, 3)) * np.asarray(spread) + np.array([0.0, 0.0, 0.2])
    y = x_true @ K_TRUE.T + np.array([0.01, -0.02, 0.03]) + SY * rng.standard_normal((n, 3))
    x = x_true + SX * rng.standard_normal((n, 3))
    return x, y, np.asarray(spread)


def test_deming_recovers_the_gain_where_least_squares_is_attenuated():
    x, y, spread = _data()
    K, k0 = deming_gain(x, y, SX, SY)
    np.testing.assert_allclose(K, K_TRUE, atol=0.02)
    np.testing.assert_allclose(k0, [0.01, -0.02, 0.03], atol=0.01)
    Ko, _ = ols_gain(x, y)
    # OLS with independent regressors: each column shrinks by var/(var + σ²) (Fuller 1987, eq. 1.1.3)
    lam = spread**2 / (spread**2 + SX**2)
    np.testing.assert_allclose(Ko, K_TRUE * lam[None, :], atol=0.02)
    assert lam[2] < 0.85  # the z column 18 % low: the same check fails for OLS
    assert np.abs(Ko - K_TRUE).max() > 0.1
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(Ko, K_TRUE, atol=0.02)


def test_deming_is_least_squares_without_regressor_noise():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((500, 3))
    y = x @ K_TRUE.T + 1e-3 * rng.standard_normal((500, 3))
    K, _ = deming_gain(x, y, 1e-9, 1e-3)
    np.testing.assert_allclose(K, ols_gain(x, y)[0], atol=1e-6)


def test_deming_refuses_too_few_samples_and_bad_noise():
    x, y, _ = _data(n=6)
    with pytest.raises(ValueError, match="at least 7"):
        deming_gain(x, y, SX, SY)
    x, y, _ = _data(n=50)
    with pytest.raises(ValueError, match="> 0"):
        deming_gain(x, y, SX, 0.0)


def test_line_pull_from_free_air():
    rng = np.random.default_rng(4)
    p = rng.uniform(0, 6e4, (400, 3)) * (rng.uniform(size=(400, 1)) > 0.3)
    slope = np.array([5e-8, -1.5e-7, 4.6e-7])
    f = np.array([0.0, 0.0, 0.49]) + p.sum(1)[:, None] * slope + 0.01 * rng.standard_normal((400, 3))
    got, se = line_pull(f, p)
    np.testing.assert_allclose(got, slope, atol=2e-8)
    assert np.all(np.abs(got - slope) < 5 * se)
    # the textbook slope error σ / (std(s) √n) of a straight line
    np.testing.assert_allclose(se, 0.01 / (p.sum(1).std() * np.sqrt(400)), rtol=0.2)


def test_the_raw_map_takes_the_lines_pull_off_and_rig_inputs_agrees():
    robot = load_robot("stiff-flop")
    line = (3e-8, -1.2e-7, 4.8e-7)
    rob = robot.model_copy(update={"mount": robot.mount.model_copy(update={"line_force": line})})
    rng = np.random.default_rng(5)
    b = rng.standard_normal((20, 6)) * 0.1
    p = rng.uniform(0, 5e4, (20, 3))
    bm, _ = raw_to_model(rob, b, p)
    want = b.copy()
    want[:, :3] -= p.sum(1)[:, None] * np.asarray(line)
    np.testing.assert_allclose(bm, want, atol=1e-15)
    ri = RigInputs(rob)
    for k in range(len(b)):
        np.testing.assert_allclose(ri.base(b[k], pressures_raw=p[k]), bm[k], atol=1e-12)
    with pytest.raises(ValueError, match="line_force"):
        ri.base(b[0])
    # without it the map is the identity, as before (bit for bit)
    assert np.array_equal(raw_to_model(robot, b, p)[0], b)
