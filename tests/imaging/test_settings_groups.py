"""The grouped imaging settings (issue 16): one table per stage, dotted ``--set`` keys, the
old flat keys refused with their new name, errors naming the file and the key."""

import json

import pytest

from palpate.imaging.settings import (
    GROUPS,
    MOVED,
    ImagingSettings,
    ImagingSettingsError,
    load_settings,
    parse_overrides,
    settings_from_mapping,
)


def test_every_old_flat_key_names_an_existing_dotted_key():
    fields = {f"{g}.{f}" for g, m in GROUPS.items() for f in m.model_fields}
    assert set(MOVED.values()) <= fields
    assert len(set(MOVED.values())) == len(MOVED)  # no two old keys share a new one
    # every grouped key that existed before is listed (covariance is the stage's own, new
    # here; coef.by_pass came with the grouping's rule v2 of the detection and
    # coef.push_scale with its rule v4, issue 17; smoothing.sweep_length with the sweeps'
    # imaging, issue 21)
    assert fields - set(MOVED.values()) == {"estimation.covariance", "coef.by_pass",
                                            "coef.push_scale", "smoothing.sweep_length"}


def test_a_grouped_toml_file_is_read(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('preset = "paper"\n[smoothing]\nmethod = "rts"\nwindow = 50\n'
                 '[detection]\nmap = "paper"\n[trim]\nmanual = {"I-r1-x0.csv" = [1.0, 5.0]}\n')
    s = load_settings(p)
    assert (s.smoothing.method, s.smoothing.window, s.detection.map) == ("rts", 50, "paper")
    assert s.trim.manual == {"I-r1-x0.csv": (1.0, 5.0)}
    # the preset's definitions, untouched groups at their defaults
    assert s.stiffness.contact_point == "axis" and s.estimation.pressure_offsets is False
    assert s.grid.step == 0.25e-3
    assert s.for_estimation.covariance is True  # rts needs the per-sample covariance
    assert ImagingSettings().for_estimation.covariance is False


def test_an_old_flat_key_in_a_file_fails_naming_the_file_the_key_and_its_new_name(tmp_path):
    p = tmp_path / "old.toml"
    p.write_text("smoothing_window = 50\n")
    with pytest.raises(ImagingSettingsError) as err:
        load_settings(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}: [smoothing_window] ") and "smoothing.window" in msg
    p.write_text('smoothing = "rts"\n')  # the old key that is now a group's name
    with pytest.raises(ImagingSettingsError, match=r"\[smoothing\] .*smoothing\.method"):
        load_settings(p)


def test_a_misspelt_key_fails_naming_the_file_and_the_dotted_key(tmp_path):
    p = tmp_path / "typo.json"
    p.write_text(json.dumps({"detection": {"treshold": 3.0}}))
    with pytest.raises(ImagingSettingsError, match=rf"^{p}: \[detection\.treshold\] Extra inputs"):
        load_settings(p)
    with pytest.raises(ImagingSettingsError, match=r"^s: \[grid\.y_range\] .*first value must be smaller"):
        settings_from_mapping({"grid": {"y_range": [0.2, 0.1]}}, "s")


def test_set_takes_dotted_keys_and_names_the_new_key_for_an_old_one():
    s = parse_overrides(["smoothing.window=40", "detection.threshold=3.5", "confidence=true",
                         "coef.scenarios=null"])
    assert (s.smoothing.window, s.detection.threshold, s.confidence, s.coef.scenarios) == (40, 3.5, True, None)
    with pytest.raises(ImagingSettingsError, match=r"\[detection_map\] .*--set detection\.map=paper"):
        parse_overrides(["detection_map=paper"])
    with pytest.raises(ImagingSettingsError, match=r"\[detection\.mapp\] unknown setting; did you mean detection\.map"):
        parse_overrides(["detection.mapp=paper"])
    with pytest.raises(ImagingSettingsError, match=r"^--set: \[smoothing\.window\] "):
        parse_overrides(["smoothing.window=0"])


def test_a_new_preset_replaces_the_old_ones_definitions_but_not_explicit_keys():
    paper = parse_overrides(["preset=paper", "stiffness.surface_exponent=1.5"])
    assert paper.stiffness.contact_point == "axis" and paper.stiffness.surface_exponent == 1.5
    back = parse_overrides(["preset=default"], paper)
    assert back.stiffness.contact_point == "sphere" and back.estimation.pressure_offsets is True
    # a key of the same group that no preset fixes survives the switch
    kept = parse_overrides(["preset=default"], parse_overrides(["preset=paper", "stiffness.pair_max_dx=0.002"]))
    assert kept.stiffness.pair_max_dx == 0.002


@pytest.mark.parametrize("kw", [{}, {"preset": "paper"},
                                {"smoothing": {"method": "kalman"}, "trim": {"manual": {"a.csv": (0.5, 2.0)}}}])
def test_settings_json_is_a_settings_file_round_trip(kw):
    s = ImagingSettings(**kw)
    d = s.to_json_dict()
    assert set(d) == {"preset", "confidence", *GROUPS}
    assert settings_from_mapping(json.loads(json.dumps(d)), "settings.json") == s
