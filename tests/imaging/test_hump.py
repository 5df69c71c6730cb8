"""Telling a stiffer inclusion from a surface hump by the scenarios' indentations
(``palpate.imaging.hump``), and the detection's background taken outside the peak.

Reference: on the linear-spring tissue of ``synthetic`` (``F = k (d − e)``), a hump of
height η under a probe at depth d below the plane raises the flat-surface
``k = F/d`` by exactly ``η/d``; a stiffer region raises it by the same factor at every
indentation. So the depth test's log ratio is ``log(1 + η/d_deep) / log(1 + η/d_shallow)``
over a hump and 1 over a stiffer region, in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from synthetic import gaussian_nodule, linear_spring_experiment

from palpate.imaging import ImagingSettings, detect_nodule, process_runs, settings_from_mapping
from palpate.imaging.detect import _detect_one
from palpate.imaging.hump import depth_test
from palpate.imaging.types import Source

PASSES = (-0.004, 0.0, 0.004)
NOISE = dict(noise_force=0.01, noise_T=0.003, noise_pressure=300.0, noise_contact=2e-5)
#: deep scenario I, two shallow ones at the same depth (so their weighted mean is exact)
DEPTHS = {"I": 3.0e-3, "II": 1.0e-3, "III": 1.0e-3}
Y0 = 0.06


def _plateau(height: float, y0: float = Y0, half: float = 0.006):
    """A flat-topped hump (surface raised by ``height`` over |y − y0| < half, smooth
    edges): e = −height there, so the rise is η/d throughout the window."""
    return lambda x, y: -height / (1.0 + np.exp((np.abs(np.asarray(y) - y0) - half) / 4e-4))


def _core(kz=300.0, surface=0.0, seed=0, ky=None, **settings):
    runs = linear_spring_experiment(kz=kz, ky=ky, surface=surface, passes=PASSES, repeats=3,
                                    indentations=DEPTHS, seed=seed, t_contact=12.0, **NOISE)
    s = settings_from_mapping({"detection": {"map": "paper"}, **settings})  # the paper policy's test
    return process_runs(runs, s), s


def _depth(core, s):
    a = _detect_one(False, Source.B, core.runs, core.pairs, core.maps, s)
    assert a.detected, a.reason
    return depth_test(core.runs, core.maps, Source.B, a, s)


@pytest.mark.parametrize("eta", [0.2e-3, 0.3e-3, 0.5e-3])
def test_hump_ratio_is_the_linear_spring_closed_form(eta):
    core, s = _core(surface=_plateau(eta))
    dt = _depth(core, s)
    expect = math.log1p(eta / DEPTHS["I"]) / math.log1p(eta / DEPTHS["II"])
    assert dt.rises["I"][1] == pytest.approx(eta / DEPTHS["I"], rel=0.15)
    assert dt.ratio == pytest.approx(expect, abs=0.06), dt.text
    assert dt.verdict == "hump", dt.text


def test_stiffer_region_holds_at_depth():
    core, s = _core(kz=gaussian_nodule(300.0, 0.5, 0.0, Y0, 0.004))
    dt = _depth(core, s)
    assert dt.ratio == pytest.approx(1.0, abs=0.15), dt.text
    assert dt.verdict == "stiff", dt.text


def test_policy_uses_the_depth_test_where_kstar_has_no_pairs():
    """With no same-point pairs (pair_max_dx far below the tips' spread) k*_z has no
    value; the depth test then decides, both ways."""
    kz = gaussian_nodule(300.0, 0.5, 0.0, Y0, 0.004)
    ky = gaussian_nodule(90.0, 0.6, 0.0, Y0 - 0.004, 0.003)  # k_y just before (paper §III)
    nod, _ = _core(kz=kz, ky=ky, stiffness={"pair_max_dx": 1e-9})
    assert nod.nodule.detected, nod.nodule.reason
    assert "holds at depth" in nod.nodule.reason
    hump, _ = _core(surface=_plateau(0.3e-3), stiffness={"pair_max_dx": 1e-9})
    assert not hump.nodule.detected
    assert "fades with depth" in hump.nodule.reason
    # the k*-only rule cannot decide there, and declines
    kstar, _ = _core(kz=kz, ky=ky, stiffness={"pair_max_dx": 1e-9}, hump={"test": "kstar"})
    assert not kstar.nodule.detected and "no k*_z map" in kstar.nodule.reason


def test_one_depth_only_is_inconclusive():
    runs = linear_spring_experiment(kz=gaussian_nodule(300.0, 0.5, 0.0, Y0, 0.004),
                                    passes=PASSES, repeats=3, seed=1, t_contact=12.0,
                                    indentations={"I": 1.2e-3, "II": 1.2e-3, "III": 1.2e-3},
                                    **NOISE)
    s = ImagingSettings(stiffness={"pair_max_dx": 1e-9}, detection={"map": "paper"})
    core = process_runs(runs, s)
    a = _detect_one(False, Source.B, core.runs, core.pairs, core.maps, s)
    dt = depth_test(core.runs, core.maps, Source.B, a, s)
    assert dt.verdict == "inconclusive" and "differ enough" in dt.text
    assert not core.nodule.detected


def test_background_and_noise_from_outside_a_wide_inclusion():
    """A +40 % inclusion covering 40 % of the map would lift the map's median and
    spread; taken outside the peak's region they are the tissue's own."""
    rng = np.random.default_rng(5)
    y = np.linspace(0.0, 0.05, 201)
    x = np.array([-0.004, 0.0, 0.004])
    bump = 0.4 / (1.0 + np.exp((np.abs(y - 0.025) - 0.01) / 5e-4))
    K = 300.0 * (1.0 + bump[None, :] * np.array([0.6, 1.0, 0.6])[:, None])
    K = K + rng.normal(0.0, 3.0, K.shape)
    n = detect_nodule(K, x, y)
    assert n.background == pytest.approx(300.0, rel=0.01)
    assert n.noise == pytest.approx(3.0, rel=0.3)
    assert n.detected and abs(n.centre[1] - 0.025) < 1e-3
