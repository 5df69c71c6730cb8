"""The two-force k* recovers a known stiffness under a hump (issue 21, item 7).

A tissue bed whose surface has a hump, ``z_s(y) = h - a exp(-(y - y0)² / 2w²)`` (base
frame, z down: the hump rises towards the probe), pushing back along z at the depth
``δ = c_z - z_s(c_y)`` below its own surface, either

* linearly, ``F = k δ`` (the simple elastic foundation, Winkler 1867; Johnson,
  *Contact Mechanics* 1985, ch. 4): two sweeps at the set-points F₁ < F₂ over one lane
  sit at ``d_i = δ_i + (z_s - h)`` below the nominal plane, so
  ``k* = (F₂ - F₁)/(d₂ - d₁) = k`` wherever the lane runs, hump or not, while the flat
  ``k = F/d`` rises over the hump (d is smaller there);
* or as Hertz's sphere, ``F = C δ^{3/2}`` (Johnson 1985 eq. 4.22): then ``δ_i = (F_i/C)^{2/3}``
  and ``k* = (F₂ - F₁) / ((F₂/C)^{2/3} - (F₁/C)^{2/3})``, again independent of the hump.

The whole road: the controller (base reading and pressures only) sweeps the lane at two
set-points (:func:`palpate.control.sweep_lane.sweep_lanes`), the runs
(:func:`~palpate.control.sweep_lane.lane_runs`) go through the estimation stage
(:func:`palpate.estimation.estimate_runs`: the contact point and force from the base
reading, never the plant's truth) and the imaging's pair stage
(:func:`palpate.imaging.process_runs`). Ideal sensors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from controltest_util import SpringPlant

from palpate.control.controller import Phase
from palpate.control.settings import ControlSettings
from palpate.control.sweep_lane import lane_plan, lane_runs, sweep_lanes
from palpate.estimation import estimate_runs
from palpate.imaging import ImagingSettings, process_runs

H = 0.0935                       # nominal surface, base-frame z [m]
HUMP, Y0, W = 0.4e-3, 0.0, 1.5e-3  # hump height, centre, width [m] (the demo phantom's is 0.4 mm)
FORCES = (0.1, 0.3)
K = 500.0                        # [N/m], linear bed
C_HERTZ = 0.3 / (0.8e-3) ** 1.5  # [N/m^1.5]: 0.8 mm at 0.3 N


class HumpBed:
    """The tissue of the module docstring: normal force ``law(δ)`` [N] along z."""

    def __init__(self, law):
        self.law = law

    def force(self, c) -> float:
        z_s = H - HUMP * math.exp(-0.5 * ((float(c[1]) - Y0) / W) ** 2)
        return self.law(max(float(c[2]) - z_s, 0.0))

    def __call__(self, c, R) -> np.ndarray:
        return np.array([0.0, 0.0, -self.force(c), 0.0, 0.0, 0.0])


def _columns(plant: SpringPlant) -> dict[str, np.ndarray]:
    """The plant's steps as run-file columns (docs/file-formats.md; no slider: 0)."""
    B, P = np.array(plant.base), np.array(plant.pressure)
    n = len(B)
    cols = {"t": np.arange(1, n + 1) * 1e-3, "slider_y": np.zeros(n)}
    cols.update({f"p{j + 1}": P[:, j] for j in range(3)})
    cols.update({f"base_{k}": B[:, j] for j, k in enumerate(("fx", "fy", "fz", "mx", "my", "mz"))})
    return cols


def _kstar(robot, law):
    """(grid y [m], k* (B) from the pair, flat k_z (B) of each run) of one lane swept at FORCES."""
    plant = SpringPlant(robot, HumpBed(law))
    plan = lane_plan(0.0, (-5e-3, 5e-3), FORCES, H, repeats=1)
    rec = sweep_lanes(robot, plant, plan, settings=ControlSettings(tissue_stiffness=K))
    assert not rec.trace.vented and not rec.missed_lanes
    assert (rec.trace.phase == int(Phase.TRACK)).sum() > 2000
    runs = lane_runs(rec, _columns(plant), (0.0, 0.0))
    assert [r.info.scenario for r in runs] == ["sweep-0.1N", "sweep-0.3N"]
    # the bed's law acts at the axis point c (docs/model.md §7): the imaging compares it there
    s = ImagingSettings(stiffness={"contact_point": "axis"}, grid={"min_overlap": 0.006})
    est, _ = estimate_runs([r.record for r in runs], robot, s.for_estimation)
    core = process_runs(est, s, surface_height=H)
    (pair,) = [p for p in core.pairs if p.name == "sweep-0.1N-sweep-0.3N"]
    flat = [p.channels["kz_B"] for p in core.runs]
    return core.grid, pair.channels["kz_star_B"], flat


@pytest.fixture(scope="module")
def linear(robot):
    return _kstar(robot, lambda d: K * d)


@pytest.fixture(scope="module")
def hertz(robot):
    return _kstar(robot, lambda d: C_HERTZ * d ** 1.5)


def _on_hump(y):
    return np.abs(y - Y0) <= W  # the hump above 60 % of its height


def test_kstar_is_the_linear_beds_k_on_and_off_the_hump(linear):
    y, ks, flat = linear
    ok = np.isfinite(ks)
    assert ok.sum() > 20 and (ok & _on_hump(y)).sum() > 5
    np.testing.assert_allclose(np.median(ks[ok & _on_hump(y)]), K, rtol=0.03)
    np.testing.assert_allclose(np.median(ks[ok & ~_on_hump(y)]), K, rtol=0.03)
    assert np.nanmax(np.abs(ks[ok] / K - 1)) < 0.08
    # the flat k = F/d is faked by the hump: the deep run's d (0.6 mm) drops by most of 0.4 mm
    kz_deep = flat[1]
    rise = np.nanmedian(kz_deep[_on_hump(y)]) / np.nanmedian(kz_deep[np.abs(y - Y0) > 2.5 * W])
    assert rise > 1.5


def test_kstar_on_hertzian_tissue_is_the_closed_form_secant(hertz):
    y, ks, _ = hertz
    f1, f2 = FORCES
    expect = (f2 - f1) / ((f2 / C_HERTZ) ** (2 / 3) - (f1 / C_HERTZ) ** (2 / 3))
    ok = np.isfinite(ks)
    assert ok.sum() > 20 and (ok & _on_hump(y)).sum() > 5
    np.testing.assert_allclose(np.median(ks[ok & _on_hump(y)]), expect, rtol=0.04)
    np.testing.assert_allclose(np.median(ks[ok & ~_on_hump(y)]), expect, rtol=0.04)
