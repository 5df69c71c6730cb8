"""The flat-k_z warning says what it costs and what the user can do about it."""

from types import SimpleNamespace

import numpy as np

from palpate.imaging import ImagingSettings
from palpate.imaging.profiles import check_profiles


def _profile(d_mm: float):
    g = 20
    run = SimpleNamespace(name="I-r1-x0.csv", probe="continuum")
    ch = {"fz_B": np.full(g, -0.2), "kz_B": np.full(g, np.nan), "d": np.full(g, d_mm * 1e-3)}
    return SimpleNamespace(run=run, channels=ch, used=True)


def _warn(d_mm: float, **settings) -> str:
    out: list[str] = []
    check_profiles([_profile(d_mm)], ImagingSettings(**settings), out)
    assert len(out) == 1
    return out[0]


def test_axis_point_above_plane_names_the_cause_and_the_remedy():
    w = _warn(-0.5, preset="paper")
    assert "100 % of the y_t grid" in w and "median d = -0.50 mm" in w
    assert "adds nothing to the flat k_z" in w and "every other quantity is unaffected" in w
    assert 'stiffness.contact_point = "sphere"' in w


def test_with_the_sphere_point_the_advice_changes():
    w = _warn(-0.5)  # the default contact point is already the sphere's lowest point
    assert 'contact_point = "sphere"' not in w and "experiment.surface_height" in w


def test_shallow_indentation_points_at_min_indentation():
    w = _warn(0.001, stiffness={"min_indentation": 1e-4})
    assert "stiffness.min_indentation" in w


def test_no_warning_when_k_z_is_mostly_defined():
    p = _profile(1.0)
    p.channels["kz_B"] = np.full(20, 200.0)
    out: list[str] = []
    check_profiles([p], ImagingSettings(), out)
    assert out == []
