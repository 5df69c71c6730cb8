"""Detection on synthetic phantoms whose nodule position and depth are drawn from a
seed, and on phantoms without one; and maps and pairs that follow where the tip went.

The tissue is the linear-spring phantom of ``tests``' synthetic runs. A nodule at depth
``δ`` below the surface shows as a local rise of ``k_z`` whose size falls and whose width
grows with depth (a buried inclusion seen through the layer above it), and, as the paper
found (§III, Fig. 9), a ``k_y`` rise just before it.
"""

from __future__ import annotations

import numpy as np
import pytest
from synthetic import gaussian_nodule, linear_spring_experiment, linear_spring_run

from palpate.imaging import ImagingSettings, process_runs

PASSES = (-0.004, 0.0, 0.004)
NOISE = dict(noise_force=0.01, noise_T=0.003, noise_pressure=300.0, noise_contact=2e-5)


def _phantom(seed: int):
    """(x0, y0, depth) drawn from ``seed``: x0 on or between the passes, y0 inside the
    scan, depth 1–4 mm."""
    rng = np.random.default_rng(seed)
    x0 = float(rng.uniform(-0.004, 0.004))
    y0 = float(rng.uniform(0.045, 0.075))
    depth = float(rng.uniform(1e-3, 4e-3))
    return x0, y0, depth


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_nodule_found_where_the_seed_put_it(seed):
    x0, y0, depth = _phantom(seed)
    rise = 0.6 * (1.5e-3 / depth) ** 0.5      # 37-73 %: deeper is fainter...
    width = 0.003 + 0.5 * depth               # ...and broader
    kz = gaussian_nodule(300.0, rise, x0, y0, width)
    ky = gaussian_nodule(90.0, 1.2 * rise, x0, y0 - 0.004, 0.7 * width)
    runs = linear_spring_experiment(kz=kz, ky=ky, passes=PASSES, repeats=3, seed=seed,
                                    t_contact=12.0, **NOISE)
    n = process_runs(runs, ImagingSettings(detection={"bootstrap": 10, "map": "paper"}),
                     true_nodule=(x0, y0)).nodule
    assert n.detected, (x0, y0, depth, n.reason)
    assert abs(n.centre[1] - y0) < 2e-3, (y0, n.centre)
    assert abs(n.centre[0] - x0) < 3e-3, (x0, n.centre)  # passes 4 mm apart
    assert n.ky_precedes
    assert n.centre_sigma is not None and max(n.centre_sigma) < 2e-3
    assert "bootstrap over the repeats" in n.centre_sigma_method


@pytest.mark.parametrize("seed", [21, 22])
def test_no_nodule_and_hump_only_give_no_detection(seed):
    rng = np.random.default_rng(seed)
    y0 = float(rng.uniform(0.045, 0.075))
    none = linear_spring_experiment(kz=300.0, passes=PASSES, repeats=3, seed=seed,
                                    t_contact=12.0, **NOISE)
    assert not process_runs(none, ImagingSettings(detection={"map": "paper"})).nodule.detected
    height = float(rng.uniform(0.2e-3, 0.5e-3))
    hump = lambda x, y: -height * np.exp(-((y - y0) / 0.004) ** 2)  # noqa: E731
    humped = linear_spring_experiment(kz=300.0, surface=hump, passes=PASSES, repeats=3,
                                      seed=seed, t_contact=12.0, **NOISE)
    n = process_runs(humped, ImagingSettings(detection={"map": "paper"})).nodule
    assert not n.detected, n.reason


def _pushed_experiment(push: float):
    """Scenario III of the middle pass is pushed sideways by ``push`` over the nodule
    (as the twin's appendage is by the nut's edge); the loads are those of the tissue
    where the tip really is."""
    x0, y0 = 0.0, 0.06
    kz = gaussian_nodule(300.0, 0.5, x0, y0, 0.004)
    ky = gaussian_nodule(90.0, 0.6, x0, y0 - 0.004, 0.003)
    runs = [r for r in linear_spring_experiment(kz=kz, ky=ky, passes=PASSES, repeats=3, seed=3,
                                                 t_contact=12.0, **NOISE)
            if not (r.scenario == "III" and r.pass_x == 0.0)]
    for rep in (1, 2, 3):
        n = int(round(14.0 * 50))
        y_t = 1e-3 + 0.007 * np.arange(n) / 50.0
        cx = push * np.exp(-((y_t - y0) / 0.006) ** 2)
        runs.append(linear_spring_run(f"III-r{rep}-x0", "III", rep, indentation=2e-3,
                                      contact_y=1e-3, contact_x=cx, pass_x=0.0, kz=kz, ky=ky,
                                      seed=100 + rep, t_contact=12.0, **NOISE))
    return runs


def test_maps_and_pairs_follow_the_tip():
    runs = _pushed_experiment(5e-3)
    follow = process_runs(runs, ImagingSettings(detection={"bootstrap": 0}))
    fixed = process_runs(runs, ImagingSettings(detection={"bootstrap": 0}, maps={"follow_tip": False}))
    # the map that follows the tip puts III's soft-tissue samples at x_t = +5 mm, so its
    # middle row over the nodule is the nodule's; the pass-line map mixes them in
    row_f = int(np.argmin(np.abs(follow.maps.x)))
    row_p = int(np.argmin(np.abs(fixed.maps.x)))
    y = follow.maps.y
    near = np.abs(y - 0.06) < 1e-3
    peak_f = np.nanmax(follow.maps.values["kz_B"][row_f][near])
    peak_p = np.nanmax(fixed.maps.values["kz_B"][row_p][near])
    assert peak_f > 1.05 * peak_p and abs(peak_f / 450.0 - 1) < 0.05
    # k* pairs compare III with I only where their tips were close in x_t
    p = next(p for p in follow.pairs if p.name == "I-III" and abs(p.pass_x) < 1e-3)
    assert np.isnan(p.channels["kz_star_B"][:, near]).all()
    far = np.abs(y - 0.06) > 0.02
    assert np.isfinite(p.channels["kz_star_B"][:, far]).mean() > 0.9
