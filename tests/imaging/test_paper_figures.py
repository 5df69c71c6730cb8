"""Fig. 9 figures (paper §III): rises over the soft region, the k_y lead and the
rigid/continuum k* ratio, on maps whose answers are known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from palpate.imaging import paper_comparison
from palpate.imaging.paper_figures import (
    PaperComparison,
    comparison_from_maps,
    peak_in_window,
    rise_pct,
    soft_level,
)
from palpate.imaging.types import Maps

Y = np.arange(0.05, 0.15 + 1e-9, 0.25e-3)
X = np.array([-0.004, 0.0, 0.004])
YN = 0.100


def _bump(level, rise, y0, width=0.003):
    """A row at ``level`` with a Gaussian peak of ``rise`` (fraction) at ``y0``."""
    return level * (1 + rise * np.exp(-((Y - y0) / width) ** 2))


def _maps():
    row = lambda level, rise, y0: np.stack([np.full(Y.size, level), _bump(level, rise, y0),  # noqa: E731
                                            np.full(Y.size, level)])
    v = {"kz_B": row(300.0, 0.17, YN), "ky_B": row(60.0, 0.50, YN - 0.004),
         "kz_R": row(3000.0, 1.0, YN + 0.001), "ky_R": row(600.0, 1.0, YN - 0.003),
         "kz_star_B": np.full((3, Y.size), 250.0), "kz_star_R": np.full((3, Y.size), 2500.0)}
    return Maps(X, Y, v)


def test_rises_lead_and_ratio_from_known_maps():
    pc = comparison_from_maps(_maps(), (0.0, YN))
    assert pc.continuum_kz_rise_pct == pytest.approx(17.0, abs=1e-9)
    assert pc.continuum_ky_rise_pct == pytest.approx(50.0, abs=1e-9)
    assert pc.rigid_kz_rise_pct == pytest.approx(100.0, abs=1e-9)
    assert pc.rigid_ky_rise_pct == pytest.approx(100.0, abs=1e-9)
    assert pc.ky_lead_mm == pytest.approx(4.0, abs=1e-6)  # the k_y peak 4 mm before k_z's
    assert pc.kstar_ratio_rigid_continuum == pytest.approx(10.0)
    d = pc.to_dict()
    assert list(d) == ["rigid_kz_rise_pct", "rigid_ky_rise_pct", "continuum_kz_rise_pct",
                       "continuum_ky_rise_pct", "ky_lead_mm", "kstar_ratio_rigid_continuum"]


def test_soft_level_ignores_the_nodule_and_peak_respects_the_window():
    row = _bump(100.0, 1.0, YN)
    assert soft_level(Y, row, YN) == pytest.approx(100.0, rel=1e-6)
    v, y = peak_in_window(Y, row, YN + 0.01, YN + 0.02)  # the window misses the peak
    assert y >= YN + 0.01 and v < 101.0
    assert math.isnan(rise_pct(1.0, 0.0)) and math.isnan(rise_pct(math.nan, 1.0))


def test_missing_maps_and_no_nodule_give_nan():
    pc = comparison_from_maps(Maps(X, Y, {}), (0.0, YN))
    assert all(v is None for v in pc.to_dict().values())

    class _Core:  # no truth and no detection: nothing to measure around
        true_nodule = None
        nodule = type("N", (), {"detected": False, "centre": None})()
        maps = _maps()

    assert isinstance(paper_comparison(_Core()), PaperComparison)
    assert all(v is None for v in paper_comparison(_Core()).to_dict().values())
