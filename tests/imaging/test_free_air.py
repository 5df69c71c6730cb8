"""Pressure offsets from the free-air stretch (docs/model.md §9.1) on an estimator whose
answer is known: the tip moment is linear in the pressure error, ``M_t = A (p_true − p)``,
the tip force the base force minus the weight, as for the real one (docs/model.md §7)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from palpate.estimation.free_air import fit_pressure_offsets

W = np.array([0.0, 0.0, 0.45])     # weight seen by the base sensor [N]
P_TRUE = np.array([25e3, 42e3, 50e3])


def _estimator(A):
    def estimate(_robot, bw, p):
        M = bw[:, 3:] - (p - P_TRUE) @ A.T
        return SimpleNamespace(tip_wrench=np.hstack([bw[:, :3] - W, M]),
                               status=np.zeros(len(bw), int))
    return estimate


def _run(delta, n=100, rate=50.0, noise=1e-6, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    bw = np.tile(np.concatenate([W, np.zeros(3)]), (n, 1))
    bw[:, 3:] += noise * rng.standard_normal((n, 3))
    p = np.tile(P_TRUE + delta, (n, 1))
    return t, bw, p


A_FULL = np.array([[2e-7, -1e-7, 0.5e-7], [0.3e-7, 2e-7, -1e-7], [1e-7, 1e-7, 1e-7]])


def test_offsets_recovered_with_their_uncertainty():
    delta = np.array([900.0, -450.0, 1200.0])
    t, bw, p = _run(delta)
    fit = fit_pressure_offsets(_estimator(A_FULL), None, t, bw, p, np.ones(len(t), bool))
    assert fit.applied, fit.note
    assert np.allclose(fit.offsets_pa, delta, atol=5.0)
    assert all(0 < s < 50 for s in fit.sigma_pa)
    assert fit.moment_bias is None  # one constant pressure: not separable
    assert fit.rms_moment_nm[1] < 0.05 * fit.rms_moment_nm[0]
    assert "3 of 3" in fit.note and fit.duration_s == pytest.approx(1.98)


def test_undetermined_combination_is_reported_and_not_applied():
    A = A_FULL.copy()
    A[:, 2] = A[:, 0]  # p1 and p3 act alike: their difference is not determined
    t, bw, p = _run(np.array([900.0, -450.0, 1200.0]))
    fit = fit_pressure_offsets(_estimator(A), None, t, bw, p, np.ones(len(t), bool))
    assert not fit.applied and fit.offsets_pa == (0.0, 0.0, 0.0)
    assert "2 of 3" in fit.note and "not applied" in fit.note


def test_too_short_a_stretch_is_not_fitted():
    t, bw, p = _run(np.array([900.0, 0.0, 0.0]), n=20)  # 0.38 s at 50 Hz
    fit = fit_pressure_offsets(_estimator(A_FULL), None, t, bw, p, np.ones(len(t), bool))
    assert not fit.applied and "< 0.5 s" in fit.note
