"""The Hertz contact-coefficient fit (imaging/contact_coef.py) on a synthetic field with
a known answer: ``F = C (d − e)^1.5`` (Johnson, Contact Mechanics, eq. 4.22) with a step
of C along y_t and a surface hump (e < 0) elsewhere.

The fit must give C within 5 % on either side of the step, no step under the hump (the
hump moves e, not C), and e = −hump there.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from palpate.imaging.contact_coef import coef_map, fit_cells

C0 = 4000.0          # N/m^1.5
STEP_Y = 0.100       # C doubles... by half beyond this y_t [m]
HUMP = (0.0, 0.080, 0.4e-3, 4e-3)  # x, y, height, sigma [m]
DEPTHS = {"I": 0.4e-3, "II": 0.8e-3, "III": 1.3e-3}
LINES = (-0.004, 0.0, 0.004)


def _truth(x, y):
    x, y = np.broadcast_arrays(x, y)
    C = np.where(y >= STEP_Y, 1.5 * C0, C0)
    hx, hy, h, w = HUMP
    e = -h * np.exp(-((x - hx) ** 2 + (y - hy) ** 2) / (2 * w * w))
    return C, e


def _profiles(noise: float = 0.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    grid = np.arange(0.060, 0.120, 0.25e-3)
    out = []
    for rep in (1, 2):
        for k, lx in enumerate(LINES):
            for sc, d0 in DEPTHS.items():
                x = np.full(grid.size, lx) + 2e-4 * np.sin(grid * 300 + k)  # a wandering tip
                C, e = _truth(x, grid)
                d = np.full(grid.size, d0) + rng.normal(0, 1e-5, grid.size)
                F = C * np.clip(d - e, 0, None) ** 1.5 * (1 + noise * rng.standard_normal(grid.size))
                run = SimpleNamespace(probe="continuum", scenario=sc, repeat=rep)
                out.append(SimpleNamespace(used=True, run=run, pass_index=k,
                                           channels={"x": x, "d": d, "fz_B": -F}))
    return out, grid


def test_fit_cells_recovers_a_hertz_line_exactly():
    d = np.array([0.4e-3, 0.8e-3, 1.3e-3, 0.5e-3, 1.0e-3])
    cell = np.array([0, 0, 0, 1, 1])
    C_true, e_true = np.array([3000.0, 7000.0]), np.array([-0.3e-3, 0.2e-3])
    F = C_true[cell] * (d - e_true[cell]) ** 1.5
    C, e, n, prec = fit_cells(cell, d, F, 2, min_samples=2)
    np.testing.assert_allclose(C, C_true, rtol=1e-9)
    np.testing.assert_allclose(e, e_true, atol=1e-12)
    assert list(n) == [3, 2] and np.all(prec > 0)


def test_step_recovered_and_no_step_under_the_hump():
    prof, grid = _profiles(noise=0.01)
    cm = coef_map(prof, np.array(LINES), grid)
    assert cm is not None and cm.C.shape == (3, grid.size)
    C_true, e_true = _truth(cm.x_cell, cm.y[None, :])
    away = np.abs(cm.y - STEP_Y)[None, :] > 1e-3
    fin = np.isfinite(cm.C) & away
    assert fin.sum() > 0.9 * away.sum()  # every row has its three depths
    rel = np.abs(cm.C[fin] / C_true[fin] - 1)
    assert rel.max() < 0.05, rel.max()
    # under the hump (within 1 sigma of its centre, on its row): C flat, e = the hump
    hx, hy, h, w = HUMP
    row = int(np.argmin(np.abs(cm.x - hx)))
    under = np.abs(cm.y - hy) <= w
    c_hump = cm.C[row, under]
    assert np.all(np.abs(c_hump / C0 - 1) < 0.05), c_hump
    # no step: the C rise under the hump is far below the nut step's 50 %
    assert abs(np.median(c_hump) / np.median(cm.C[row, cm.y < 0.070]) - 1) < 0.02
    # 1 % force noise moves e by ~(2/3)·1 % of d - e per sample: 50 µm, an eighth of the hump
    np.testing.assert_allclose(cm.e[row, under], e_true[row, under], atol=5e-5)


def test_sigma_from_the_repeats_scales_with_the_noise():
    # the standard error comes from the repeats: ten times the force noise, ten times σ
    a = coef_map(*_profiles(noise=0.002, seed=1)[:1], np.array(LINES),
                 _profiles(noise=0.002, seed=1)[1])
    b = coef_map(*_profiles(noise=0.02, seed=1)[:1], np.array(LINES),
                 _profiles(noise=0.02, seed=1)[1])
    ra = np.nanmedian(a.sigma) / C0
    rb = np.nanmedian(b.sigma) / C0
    assert rb / ra == pytest.approx(10.0, rel=0.25)


def test_no_map_without_continuum_runs():
    prof, grid = _profiles()
    for p in prof:
        p.run.probe = "rigid"
    assert coef_map(prof, np.array(LINES), grid) is None


def test_fit_by_pass_keeps_a_pushed_tip_out_of_another_strip():
    """A cell with pass 0's two scenarios (two repeats each) on its own strip (e = 0), and
    pass 1's deep tip pushed into it (off a hump's flank) riding on a strip 0.4 mm higher.
    One line through all five reads the step as C (+51 %); fitted per pass, pass 1's lone
    depth gives no line and C is the true one."""
    from palpate.imaging.contact_coef import fit_by_pass

    C_true = 4000.0
    d = np.array([0.8e-3, 0.8e-3, 1.3e-3, 1.3e-3, 1.3e-3])
    e = np.array([0.0, 0.0, 0.0, 0.0, -0.4e-3])
    pas = np.array([0, 0, 0, 0, 1])
    F = C_true * (d - e) ** 1.5
    cell = np.zeros(5, int)
    mixed = fit_cells(cell, d, F, 1, min_samples=2)[0][0]
    assert mixed / C_true - 1 > 0.4                         # the step read as a stiffer C
    C, e_fit, n, prec = fit_by_pass(cell, pas, d, F, 1, min_samples=2)
    np.testing.assert_allclose(C, [C_true], rtol=1e-9)
    np.testing.assert_allclose(e_fit, [0.0], atol=1e-12)
    assert n[0] == 4 and prec[0] > 0                        # pass 1's sample is not used
    # two passes that each span two depths: their lines combine, both exact
    d2 = np.concatenate([d, [0.7e-3]])
    e2 = np.concatenate([e, [-0.4e-3]])
    F2 = C_true * (d2 - e2) ** 1.5
    C2, e2_fit, n2, _ = fit_by_pass(np.zeros(6, int), np.append(pas, 1), d2, F2, 1, min_samples=2)
    np.testing.assert_allclose(C2, [C_true], rtol=1e-9)
    assert n2[0] == 6 and -0.4e-3 < e2_fit[0] < 0.0         # the passes' e, weighted
