"""Random phantoms of a study, its config, its summary figures and its results table."""

import math

import numpy as np
import pytest

from palpate.config import ConfigError, validate_config
from palpate.io.study_results import StudyResults, StudySettingsMismatch, settings_hash
from palpate.sim import load_phantom
from palpate.study import (
    NUTS,
    StudyConfig,
    auc,
    build_phantom,
    check_area,
    draw_phantom,
    load_study_config,
    roc_curve,
    summarise,
    wilson,
)

E0 = 55e3


@pytest.fixture(scope="module")
def cfg():
    return load_study_config("study")


@pytest.fixture(scope="module")
def base():
    return load_phantom("phantom")


# ----------------------------------------------------------------------------- draw

def test_draw_depends_only_on_seed_and_index(cfg):
    a = draw_phantom(cfg, 7, 3, E0)
    # other draws before it, in any order, change nothing
    for i in (5, 0, 9):
        draw_phantom(cfg, 7, i, E0)
    assert draw_phantom(cfg, 7, 3, E0) == a
    assert draw_phantom(cfg, 7, 4, E0) != a
    assert draw_phantom(cfg, 8, 3, E0) != a


def test_draws_cover_the_configured_ranges(cfg):
    ds = [draw_phantom(cfg, 1, i, E0) for i in range(400)]
    n = cfg.nodule
    assert all(cfg.area.x[0] <= d.x_t <= cfg.area.x[1] for d in ds)
    assert all(cfg.area.y[0] <= d.y_t <= cfg.area.y[1] for d in ds)
    assert all(n.depth[0] <= d.depth <= n.depth[1] for d in ds)
    assert all(n.rotation[0] <= d.rotation <= n.rotation[1] for d in ds)
    assert all(0.8 * E0 <= d.youngs_modulus <= 1.2 * E0 for d in ds)
    assert {d.size for d in ds} == set(n.sizes)
    # 400 Bernoulli(0.5): the fraction lies within 4 standard deviations (0.1)
    frac = np.mean([d.nodule for d in ds])
    assert abs(frac - 0.5) < 4 * math.sqrt(0.25 / 400)
    assert abs(np.mean([d.hump for d in ds]) - 0.5) < 4 * math.sqrt(0.25 / 400)


def test_rate_zero_and_one(cfg):
    data = cfg.model_dump(mode="json")
    data["nodule"]["rate"] = 0.0
    none = validate_config(StudyConfig, data)
    assert not any(draw_phantom(none, 0, i, E0).nodule for i in range(50))
    data["nodule"]["rate"] = 1.0
    assert all(draw_phantom(validate_config(StudyConfig, data), 0, i, E0).nodule for i in range(50))


def test_bad_seed_or_index(cfg):
    with pytest.raises(ValueError, match="seed"):
        draw_phantom(cfg, -1, 0, E0)
    with pytest.raises(ValueError, match="index"):
        draw_phantom(cfg, 0, 1.5, E0)


def test_iso_4032_nut_dimensions():
    # ISO 4032:2012 Table 1 (style 1): s nominal, e min, m max [mm]
    iso = {"M6": (10.0, 11.05, 5.2), "M8": (13.0, 14.38, 6.8), "M10": (16.0, 17.77, 8.4)}
    for name, (s, e, m) in iso.items():
        nut = NUTS[name]
        assert (1e3 * nut.across_flats, 1e3 * nut.across_corners, 1e3 * nut.thickness) == \
            pytest.approx((s, e, m), abs=1e-9)
        # chamfered corners: e lies below the sharp hexagon's 2 s / sqrt(3)
        assert nut.across_corners < 2 * nut.across_flats / math.sqrt(3)


def test_build_phantom_applies_the_draw(cfg, base):
    check_area(cfg, base)
    for i in range(12):
        d = draw_phantom(cfg, 3, i, base.tissue.youngs_modulus)
        p = build_phantom(base, d, duration=5.0)
        assert p.nodule.enabled == d.nodule
        assert p.nodule.centre == (d.x_t, d.y_t)
        assert p.nodule.across_corners == NUTS[d.size].across_corners
        assert p.nodule.thickness == NUTS[d.size].thickness
        assert p.tissue.youngs_modulus == d.youngs_modulus
        assert len(p.surface.bumps) == int(d.hump)
        assert p.setup.duration == 5.0
        if d.nodule:
            assert max(p.rigid_probe.indentations) < d.depth


# ----------------------------------------------------------------------------- config

@pytest.mark.parametrize("patch, key", [
    ({"nodule": {"sizes": ["M7"]}}, "[nodule.sizes]"),
    ({"nodule": {"depth": [0.004, 0.001]}}, "[nodule.depth]"),
    ({"nodule": {"rate": 1.5}}, "[nodule.rate]"),
    ({"tissue": {"modulus_rel": -0.1}}, "[tissue.modulus_rel]"),
    ({"hump": {"width": [0.0, 0.001]}}, "[hump.width]"),
    ({"experiment": {"subsets": [["I", "IX"]]}}, "[experiment.subsets]"),
    ({"experiment": {"repeats": 0}}, "[experiment.repeats]"),
    ({"areas": {}}, "[areas]"),
])
def test_config_errors_name_the_key(patch, key):
    with pytest.raises(ConfigError) as ei:
        validate_config(StudyConfig, patch, "s.toml")
    assert key in str(ei.value) and "s.toml" in str(ei.value)


def test_config_file_errors(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_study_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[nodule\nrate = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_study_config(bad)


def test_area_outside_the_block(base):
    cfg = validate_config(StudyConfig, {"area": {"x": [-0.04, 0.0]}})
    with pytest.raises(ValueError, match=r"area\.x"):
        check_area(cfg, base)


def test_subset_names():
    c = StudyConfig(experiment={"scenarios": ["I", "II", "III"], "subsets": [["II", "I"], ["III"]]})
    assert c.subset_names() == [("I+II+III", ("I", "II", "III")), ("I+II", ("I", "II")),
                                ("III", ("III",))]


# ----------------------------------------------------------------------------- summary

def test_wilson_interval():
    # Wilson (1927) score interval, z = 1.96, 8 of 10: (0.4902, 0.9433); 0 of 10: (0, 0.2775)
    assert wilson(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(0, 0) is None


def test_auc_and_roc():
    assert auc([0.9, 0.8], [0.1, 0.2]) == 1.0
    assert auc([0.1], [0.9]) == 0.0
    assert auc([0.5, 0.5], [0.5]) == 0.5          # ties count half
    # Mann-Whitney by hand: pairs (0.8>0.3, 0.8>0.6, 0.4>0.3, 0.4<0.6) -> 3/4
    assert auc([0.8, 0.4], [0.3, 0.6]) == 0.75
    assert auc([0.5], []) is None
    fpr, tpr, th = roc_curve([0.8, 0.4], [0.3, 0.6])
    assert (fpr[0], tpr[0]) == (0.0, 0.0) and (fpr[-1], tpr[-1]) == (1.0, 1.0)
    assert np.all(np.diff(fpr) >= 0) and np.all(np.diff(tpr) >= 0)
    # trapezoid area under the step curve equals the Mann-Whitney AUC (no ties)
    assert np.sum(np.diff(fpr) * tpr[1:]) == pytest.approx(0.75)


def _row(i, nodule, detected, found, score, err, depth=2.0, size="M8", hump=0):
    return {"index": i, "nodule": nodule, "depth_mm": depth, "size": size, "hump": hump,
            "status": "ok", "S:detected": detected, "S:found": found, "S:score": score,
            "S:error_mm": err}


def test_summary_counts():
    rows = [_row(0, 1, 1, 1, 0.9, 1.0, depth=1.5), _row(1, 1, 1, 0, 0.7, 9.0, depth=3.5, size="M6"),
            _row(2, 1, 0, 0, 0.2, math.nan, depth=2.5), _row(3, 0, 0, 0, 0.1, math.nan),
            _row(4, 0, 1, 0, 0.8, math.nan, hump=1),
            {**_row(5, 1, 0, 0, math.nan, math.nan), "status": "error: boom"}]
    s = summarise(rows, ["S"])
    assert s["phantoms"] == 6 and s["scored"] == 5 and s["errors"] == {5: "error: boom"}
    assert s["sensitivity"] == pytest.approx(1 / 3)
    assert s["specificity"] == pytest.approx(1 / 2)
    assert s["localisation_error_mm"]["median"] == pytest.approx(5.0)    # of 1 and 9 mm
    assert s["shallow"]["with_nodule"] == 2 and s["shallow"]["sensitivity"] == 0.5
    assert [b["with_nodule"] for b in s["by_depth"]] == [1, 1, 1]
    assert {b["size"]: b["with_nodule"] for b in s["by_size"]} == {"M6": 1, "M8": 2, "M10": 0}
    assert s["false_alarm_rate_by_hump"] == {"hump": 1.0, "no_hump": 0.0}
    # pos scores 0.9, 0.7, 0.2 vs neg 0.1, 0.8: 4 of 6 pairs ordered right
    assert s["auc"] == pytest.approx(4 / 6)


# ----------------------------------------------------------------------------- table

def test_results_table_idempotent_and_resumable(tmp_path):
    st = {"seed": 1, "config": {"a": 1}}
    t = StudyResults.open(tmp_path / "s", st)
    row = {"index": 2, "nodule": 1, "size": "M8", "S:detected": 1, "S:score": 0.25,
           "S:error_mm": math.nan, "status": "ok", "worker": "w:1"}
    assert t.append(row) is True
    assert t.append({**row, "S:score": 0.5}) is False          # counted once
    t2 = StudyResults.open(tmp_path / "s", st)
    assert list(t2.rows) == [2]
    assert t2.rows[2]["S:score"] == 0.25 and math.isnan(t2.rows[2]["S:error_mm"])
    # a line cut short by a crash is dropped on reopening
    with open(t2.path, "a") as fh:
        fh.write("3,0,M6,0,0.1")
    t3 = StudyResults.open(tmp_path / "s", st)
    assert list(t3.rows) == [2]
    assert t3.append({**row, "index": 3}) and len(t3.path.read_text().splitlines()) == 3


def test_results_table_refuses_other_settings(tmp_path):
    StudyResults.open(tmp_path / "s", {"seed": 1, "config": {"repeats": 3}})
    with pytest.raises(StudySettingsMismatch, match=r"config\.repeats: 3 there, 2 now"):
        StudyResults.open(tmp_path / "s", {"seed": 1, "config": {"repeats": 2}})
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(StudySettingsMismatch, match="not a study directory"):
        StudyResults.open(other, {"seed": 1})
    assert settings_hash({"a": 1, "b": 2}) == settings_hash({"b": 2, "a": 1})
