"""The damped least-squares step of the controller (control/jacobian.py: dls_step_kernel)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.control.jacobian import dls_step_kernel

SCALE = np.array([1e-3, 1e-3, 1e-2])


def _step(G, r, damping):
    ff, fb = np.empty(3), np.empty(3)
    dls_step_kernel(G, SCALE, 1e3, damping, r, 2 * r, ff, fb)
    return ff, fb


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_matches_the_closed_form_tikhonov_solution(seed):
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(3, 3)) * np.array([[1e-6], [1e-6], [1e-5]])  # m/Pa, m/Pa, N/Pa
    r = rng.normal(size=3) * np.array([1e-4, 1e-4, 1e-3])
    ff, fb = _step(G, r, 0.05)
    Gs = G * 1e3 / SCALE[:, None]
    U, s, Vt = np.linalg.svd(Gs)
    lam = (0.05 * s[0]) ** 2
    want = 1e3 * (Vt.T @ ((s / (s * s + lam)) * (U.T @ (r / SCALE))))
    np.testing.assert_allclose(ff, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
    np.testing.assert_allclose(fb, 2 * want, rtol=1e-9, atol=1e-12 * np.abs(want).max())


def test_undamped_is_the_inverse_and_damping_bounds_a_singular_step():
    G = np.diag([2e-6, 1e-6, 3e-5])
    r = np.array([1e-4, -2e-4, 3e-3])
    ff, _ = _step(G, r, 0.0)
    np.testing.assert_allclose(G @ ff, r, rtol=1e-12)
    G[1] = G[0] + np.array([0.0, 1e-16, 0.0])  # nearly singular: two rows alike
    raw, _ = _step(G, r, 0.0)
    ff, _ = _step(G, r, 0.003)
    assert np.abs(raw).max() > 1e9  # undamped: a gigapascal step
    assert np.all(np.isfinite(ff)) and np.abs(ff).max() < 1e7  # damped: bounded
