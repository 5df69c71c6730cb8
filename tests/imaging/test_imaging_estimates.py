"""Probing quantities (docs/model.md §9) and Table-I statistics on a linear-spring tissue.

For ``F_t = -k (d - e)`` the paper's estimators are exact (paper §II-B): the flat-surface
``k = -F/d`` when the surface is flat (``e = 0``), and the two-run ``k* = -ΔF/Δd`` and
``e = d + F_z/k*`` for any surface. The tip-sensor transform is checked against the
forward map of docs/model.md §7.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from synthetic import linear_spring_experiment

from palpate.estimation import tip_sensor_to_base
from palpate.imaging import ImagingSettings, process_runs
from palpate.imaging.estimates import (
    flat_stiffness,
    indentation_fit,
    pair_stiffness,
    phantom_coordinates,
    surface_depth,
)
from palpate.imaging.stats import mean_abs_error, mstd


def _fin(a):
    a = np.asarray(a)
    return a[np.isfinite(a)]


def test_flat_surface_k_exact_on_flat_linear_tissue():
    runs = linear_spring_experiment(kz=250.0, mu=0.3, repeats=2)
    core = process_runs(runs, ImagingSettings())
    assert not core.warnings
    for p in core.runs:
        kz, ky = _fin(p.channels["kz_B"]), _fin(p.channels["ky_B"])
        assert kz.size > 200
        np.testing.assert_allclose(kz, 250.0, rtol=1e-9)
        np.testing.assert_allclose(ky, 75.0, rtol=1e-9)
        np.testing.assert_allclose(_fin(p.channels["kz_T"]), 250.0, rtol=1e-9)


def test_pair_k_star_and_surface_exact_on_uneven_linear_tissue():
    hump = lambda x, y: -0.4e-3 * np.exp(-((y - 0.06) / 0.004) ** 2)  # noqa: E731  0.4 mm hump
    # same contact y in every scenario: the runs are sampled at the same y_t, so
    # F_A - F_B = -k (d_A - d_B) holds sample by sample and survives smoothing and
    # linear resampling exactly
    same_y = {"I": 1e-3, "II": 1e-3, "III": 1e-3}
    runs = linear_spring_experiment(kz=250.0, mu=0.3, repeats=2, surface=hump,
                                    contact_y=same_y,
                                    rigid_indentations=(0.6e-3, 1.0e-3, 1.4e-3, 1.8e-3))
    core = process_runs(runs, ImagingSettings())
    assert {p.name for p in core.pairs} == {"I-II", "I-III", "II-III", "all", "IV"}
    for p in core.pairs:
        src = "T" if p.name == "IV" else "B"
        assert _fin(p.channels[f"kz_star_{src}"]).size > 200
        np.testing.assert_allclose(_fin(p.channels[f"kz_star_{src}"]), 250.0, rtol=1e-9)
        np.testing.assert_allclose(_fin(p.channels[f"ky_star_{src}"]), 75.0, rtol=1e-9)
    # without smoothing the surface e is exact too (up to resampling a curved hump)
    core = process_runs(runs, ImagingSettings(smoothing={"method": "none"}, stiffness={"surface_exponent": 1.0}))
    for p in core.pairs:
        src = "T" if p.name == "IV" else "B"
        e, et = p.channels[f"e_{src}"], p.channels["surface_true"]
        m = np.isfinite(e) & np.isfinite(et)
        assert m.sum() > 200 and np.abs(e[m] - et[m]).max() < 1e-6
    # the flat-surface k is biased by the hump (e != 0): that is why the paper uses k*
    kz = np.concatenate([_fin(p.channels["kz_B"]) for p in core.runs if "kz_B" in p.channels])
    assert kz.max() > 1.1 * 250.0
    # different contact y per scenario: exact up to the linear interpolation of the
    # curved hump between samples 0.14 mm apart (< 1e-3)
    runs = linear_spring_experiment(kz=250.0, mu=0.3, repeats=1, surface=hump)
    for p in process_runs(runs, ImagingSettings()).pairs:
        np.testing.assert_allclose(_fin(p.channels["kz_star_B"]), 250.0, rtol=1e-3)


def test_pair_formula_and_equal_indentations():
    F_a = np.array([[0, -0.3, -0.9], [0, -0.3, -0.5]])
    F_b = np.array([[0, -0.1, -0.3], [0, -0.3, -0.5]])
    d_a = np.array([3e-3, 2e-3])
    d_b = np.array([1e-3, 2e-3])  # equal at the second point: no k*
    ky, kz = pair_stiffness(F_a, d_a, F_b, d_b, min_delta=1e-4)
    assert kz[0] == pytest.approx(300.0) and ky[0] == pytest.approx(100.0)
    assert math.isnan(kz[1]) and math.isnan(ky[1])
    e = surface_depth(d_a, F_a[:, 2], kz)
    assert e[0] == pytest.approx(0.0, abs=1e-15)
    ky, kz = flat_stiffness(F_a, np.array([3e-3, 0.1e-3]), min_indentation=0.2e-3)
    assert kz[0] == pytest.approx(300.0) and math.isnan(kz[1])


def test_indentation_fit_equals_pair_formula_for_two_runs_and_exact_for_four():
    rng = np.random.default_rng(3)
    G = 20
    k, e = 180.0 + 50 * rng.random(G), 1e-4 * rng.standard_normal(G)
    d = np.array([0.4e-3, 0.8e-3, 1.2e-3, 1.6e-3])[:, None] + np.zeros(G)
    Fz = -k * (d - e)
    F = np.stack([np.zeros_like(Fz), 0.25 * Fz, Fz], -1)
    ky, kz, ee = indentation_fit(F, d)
    np.testing.assert_allclose(kz, k, rtol=1e-10)
    np.testing.assert_allclose(ky, 0.25 * k, rtol=1e-10)
    np.testing.assert_allclose(ee, e, atol=1e-15)
    ky2, kz2, _ = indentation_fit(F[[0, 3]], d[[0, 3]])
    ky3, kz3 = pair_stiffness(F[0], d[0], F[3], d[3])
    np.testing.assert_allclose(kz2, kz3, rtol=1e-12)
    np.testing.assert_allclose(ky2, ky3, rtol=1e-12)


def test_phantom_coordinates():
    c = np.array([[1e-3, -2e-3, 0.091]])
    x, y, d = phantom_coordinates(c, np.array([0.05]), 0.004, 0.089)
    assert x[0] == pytest.approx(0.005) and y[0] == pytest.approx(0.048)
    assert d[0] == pytest.approx(0.002)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_tip_sensor_transform_inverts_model_md_section_7(seed):
    rng = np.random.default_rng(seed)
    n, l_t, l_s = 5, 0.033, 0.0145
    R = Rotation.random(n, random_state=seed).as_matrix()
    F = rng.standard_normal((n, 3))
    M = 0.01 * rng.standard_normal((n, 3))
    rho = 0.05 * rng.standard_normal((n, 3))
    c = rho + R[:, :, 2] * l_t
    o_s = rho + R[:, :, 2] * l_s
    # docs/model.md §7: f = R^T F_t, tau = R^T (M_t + (c - o_s) x F_t)
    f = np.einsum("nji,nj->ni", R, F)
    tau = np.einsum("nji,nj->ni", R, M + np.cross(c - o_s, F))
    out = tip_sensor_to_base(np.hstack([f, tau]), R, l_t, l_s)
    np.testing.assert_allclose(out[:, :3], F, atol=1e-12)
    np.testing.assert_allclose(out[:, 3:], M, atol=1e-12)


def test_mstd_and_err():
    base = np.linspace(1, 2, 10)
    runs = np.stack([base + 0.1, base - 0.1])
    assert mstd(runs) == pytest.approx(0.1 * math.sqrt(2))  # ddof = 1
    assert math.isnan(mstd(runs[:1]))
    err, pct = mean_abs_error(base + 0.05, base)
    assert err == pytest.approx(0.05) and pct == pytest.approx(100 * 0.05 / 1.5)
