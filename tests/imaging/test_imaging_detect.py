"""The paper policy (`detection_map = "paper"`, kept as a named option) on linear-spring
tissue: Nodule detection on synthetic maps: a nodule is found and localised, the paper's
``k_y``-before-``k_z`` finding (§III, Fig. 9) is measured, and no nodule (noise only, or
a surface hump over homogeneous tissue) gives no detection."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic import gaussian_nodule, linear_spring_experiment

from palpate.imaging import ImagingSettings, detect_nodule, process_runs

PASSES = (-0.004, 0.0, 0.004)
NOISE = dict(noise_force=0.01, noise_T=0.003, noise_pressure=300.0, noise_contact=2e-5)


def _image(kz, ky=None, surface=0.0, seed=0, **kw):
    runs = linear_spring_experiment(kz=kz, ky=ky, passes=PASSES, repeats=3, surface=surface,
                                    seed=seed, t_contact=12.0, **NOISE, **kw)
    return process_runs(runs, ImagingSettings(detection={"map": "paper"}))


def test_nodule_detected_localised_and_ky_leads():
    x0, y0 = 0.0015, 0.058
    kz = gaussian_nodule(300.0, 0.4, x0, y0, 0.004)
    ky = gaussian_nodule(90.0, 0.5, x0, y0 - 0.005, 0.003)  # k_y peaks before, as in the paper
    core = _image(kz, ky)
    n = core.nodule
    assert n.detected, n.reason
    assert abs(n.centre[1] - y0) < 1e-3
    assert abs(n.centre[0] - x0) < 2e-3
    assert 0.005 < n.extent[1] < 0.03
    assert n.confidence > 0.8
    assert n.ky_precedes is True and 0.002 < n.ky_lead < 0.008


def test_ky_after_kz_is_reported_as_not_the_papers_finding():
    """k_y peaking after k_z is not the paper's signature (§III: k_y just before, k_z
    on top): the default detection declines it; k_z with k*_z alone still finds it and
    reports the lead as not the paper's."""
    kz = gaussian_nodule(300.0, 0.4, 0.0, 0.06, 0.004)
    ky = gaussian_nodule(90.0, 0.5, 0.0, 0.066, 0.003)
    runs = linear_spring_experiment(kz=kz, ky=ky, passes=PASSES, repeats=3, seed=0,
                                    t_contact=12.0, **NOISE)
    n = process_runs(runs, ImagingSettings(detection={"map": "paper"})).nodule
    assert not n.detected and "k_y" in n.reason
    n = process_runs(runs, ImagingSettings(detection={"map": "both"})).nodule
    assert n.detected and n.ky_precedes is False and n.ky_lead < 0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_nodule_no_detection(seed):
    n = _image(300.0, seed=seed).nodule
    assert not n.detected, n.reason
    assert n.confidence < 0.5


def test_surface_hump_without_nodule_no_detection():
    """A 0.4 mm hump raises the flat-surface k_z (less indentation needed for the same
    force) but not k*_z: the flat map alone would report a nodule, the default
    (both maps must agree) does not, and says why."""
    hump = lambda x, y: -0.4e-3 * np.exp(-((y - 0.06) / 0.004) ** 2)  # noqa: E731
    runs = linear_spring_experiment(kz=300.0, passes=PASSES, repeats=3, surface=hump,
                                    t_contact=12.0, **NOISE)
    core = process_runs(runs, ImagingSettings(detection={"map": "paper"}))
    assert not core.nodule.detected, core.nodule.reason
    assert "hump" in core.nodule.reason
    both = process_runs(runs, ImagingSettings(detection={"map": "both"})).nodule
    assert not both.detected and both.map_name == "kz_B+kz_star_B" and "hump" in both.reason
    flat_only = process_runs(runs, ImagingSettings(detection={"map": "kz"})).nodule
    assert flat_only.detected and abs(flat_only.centre[1] - 0.06) < 2e-3


def test_detect_nodule_on_plain_maps():
    y = np.linspace(0.02, 0.12, 401)
    x = np.array([-0.004, 0.0, 0.004])
    rng = np.random.default_rng(0)
    flat = 200 + 2 * rng.standard_normal((3, 401))
    assert not detect_nodule(flat, x, y).detected
    bump = flat + 60 * np.exp(-((y - 0.07) / 0.005) ** 2) * np.array([[0.5], [1.0], [0.5]])
    n = detect_nodule(bump, x, y)
    assert n.detected and abs(n.centre[1] - 0.07) < 5e-4 and abs(n.centre[0]) < 5e-4
    # a maximum on the edge of the scanned range is a trend, not a nodule
    ramp = flat + 80 * np.clip((y - 0.115) / 0.005, 0, 1)
    n = detect_nodule(ramp, x, y)
    assert not n.detected and "edge" in n.reason
    assert not detect_nodule(np.full((1, 3), np.nan), x[:1], y[:3]).detected
