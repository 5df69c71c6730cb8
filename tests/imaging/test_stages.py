"""The imaging stages' records: channel keys from the source enum, and the frozen
metrics record whose ``to_dict`` is the JSON shape of ``summary.json``/``imaging.json``."""

from __future__ import annotations

import dataclasses
import json

import pytest
from synthetic import gaussian_nodule, linear_spring_experiment

from palpate.imaging import ImagingSettings, Metrics, Source, process_runs


def test_source_keys():
    assert Source.B.key("kz") == "kz_B"
    assert Source.T.key("ky_star") == "ky_star_T"
    assert Source.TRUE.key(Source.R.key("kz")) == "kz_R_true"
    assert f"{Source.TRUE}" == "true" and Source("R") is Source.R


@pytest.fixture(scope="module")
def core():
    kz = gaussian_nodule(300.0, 0.4, 0.0, 0.058, 0.004)
    ky = gaussian_nodule(90.0, 0.5, 0.0, 0.053, 0.003)  # k_y peaks before k_z (paper §III)
    runs = linear_spring_experiment(kz=kz, ky=ky, passes=(-0.004, 0.0, 0.004), repeats=2,
                                    seed=0, t_contact=12.0, noise_force=0.01, noise_T=0.003,
                                    noise_pressure=300.0, noise_contact=2e-5)
    return process_runs(runs, ImagingSettings(detection={"map": "paper"}), true_nodule=(0.0, 0.058))


def test_metrics_is_frozen_and_its_dict_has_the_summary_keys(core):
    m = core.metrics
    assert isinstance(m, Metrics)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.nodule_error_mm = 0.0  # type: ignore[misc]
    d = m.to_dict()
    # the key order is part of the JSON output
    assert list(d)[:3] == ["tip_force_error_pct", "tip_force_error_pct_vs_T", "surface_error_mm"]
    assert list(d)[-4:] == ["excluded_samples", "paper_comparison",
                            "paper_comparison_ideal_sensors", "continuum_only"]
    assert d["continuum_only"]["detected"] is d["nodule_B"]["detected"]
    for key in ("kz_error_pct", "ky_error_pct", "stiffness_error_pct_by_scenario", "nodule",
                "nodule_error_mm", "nodule_B", "nodule_T"):
        assert key in d, key
    assert set(d["nodule"]) == {"detected", "centre_m", "extent_m", "confidence",
                                "true_centre_m", "ky_precedes_kz", "ky_lead_m", "map",
                                "reason", "probe", "centre_sigma_m", "centre_sigma_method"}
    assert set(d["kz_error_pct"]) == {"map", "map_kind", "flat_map", "pair_map",
                                      "flat_T_map", "rigid_map"}
    assert d["nodule"]["detected"] and d["nodule"]["probe"] == "B"
    # a detection with a known truth carries its error, in both forms
    assert d["nodule_error_mm"] == pytest.approx(m.probes["B"].error_mm)
    assert len(d["nodule_error_xy_mm"]) == 2
    json.dumps(d, default=float)  # JSON-ready apart from numpy scalars


def test_absent_quantities_are_left_out_of_the_dict(core):
    m = dataclasses.replace(core.metrics, indentation_error_mm=None, nodule_error_xy_mm=None)
    d = m.to_dict()
    assert "indentation_error_mm" not in d and "nodule_error_xy_mm" not in d
    assert "indentation_error_mm" in core.metrics.to_dict()
