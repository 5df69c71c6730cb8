"""The validation report and the terminal summary: the answer first, targets with a verdict,
units everywhere, no raw JSON (issue 16)."""

from __future__ import annotations

import numpy as np

from palpate.calibration.validation import ValidationResult, error_metrics
from palpate.plot.validation_report import Targets, render_validation_html, summary_rows, summary_text


def _metrics():
    t = np.arange(6) * 0.1
    pos_m = np.zeros((6, 3))
    pos_e = np.array([[1e-3, 0, 0], [0, 2e-3, 0], [0, 0, 3e-3], [4e-3, 0, 0], [1e-2, 0, 0], [0, 0, 0]])
    f_m = np.array([[0, 0, 0.05], [0, 0, 0.2], [0.5, 0, 0], [0, 1.0, 0], [0, 0, 0.0], [0, 0, 0]])
    # pushed samples 1-3: errors of 0.02 N along the push and 0.04 N across it
    f_e = f_m + np.array([[0.01, 0, 0], [0, 0.04, 0.02], [0.02, 0.04, 0], [0, 0.02, 0.04], [0, 0, 0.05], [0, 0, 0]])
    res = ValidationResult("forward", t, np.zeros(6, int), pos_e, pos_m, f_e, f_m, np.arange(6.0))
    m = error_metrics(res)
    m["recording"] = "rig.csv"
    return m


def test_along_and_across_the_push():
    m = _metrics()
    assert m["loaded_samples"] == 3
    assert abs(m["tip_force_error_along_N_loaded"]["mean"] - 0.02) < 1e-12
    assert abs(m["tip_force_error_across_N_loaded"]["mean"] - 0.04) < 1e-12
    assert abs(m["tip_position_error_mm_loaded"]["mean"] - 3.0) < 1e-12  # 2, 3, 4 mm


def test_verdicts_against_targets():
    rows = {r.what: r for r in summary_rows(_metrics(), Targets(position_mm=3.0, force_N=0.04))}
    pos = rows["tip position (tracker)"]
    assert abs(pos.whole - 20 / 6) < 1e-12  # (1 + 2 + 3 + 4 + 10 + 0) / 6 mm
    assert pos.verdict() is False  # whole run 3.33 mm > 3 mm although pushed is 3.0 mm
    force = rows["tip force (tip sensor, tip frame)"]
    assert force.verdict() is False and abs(force.pushed - np.sqrt(0.04**2 + 0.02**2)) < 1e-12
    assert summary_rows(_metrics(), Targets(position_mm=3.5, force_N=0.06))[0].verdict() is True


def test_summary_names_the_pushed_figure():
    text = summary_text(_metrics())
    assert "pushed" in text and "whole run" in text and "tip force" in text
    assert "NOT met" in text and " mm" in text and " N" in text


def test_html_answer_first_no_raw_json():
    page = render_validation_html(_metrics(), [("time_series.png", "over time", "caption")], robot="rig.toml",
                                  acknowledgement="This product includes software developed by the S.M.Hadi Sadati.")
    assert "<style>" in page and "class='answer" in page
    assert page.index("Answer") < page.index("Figures against targets") < page.index("Details")
    assert '{"mean"' not in page and "&quot;mean&quot;" not in page
    assert "not met" in page and "≤ 3 mm" in page and "time_series.png" in page
    assert "S.M.Hadi Sadati" in page


def test_in_sample_figures_claim_no_target_met():
    # issue 19: a config validated on a recording it was fitted on reports training errors
    m = _metrics()
    m.update(in_sample=True, fitted_on=["rig.csv", "other.csv"])
    loose = Targets(position_mm=100.0, force_N=10.0)  # every figure would be "met"
    text = summary_text(m, loose)
    page = render_validation_html(m, [], targets=loose)
    for out in (text, page):
        assert "in-sample, not scored" in out and "rig.csv, other.csv" in out
        assert " met" not in out.replace("claimed as met", "")
    assert "class='answer ok'" not in page and "class='l ok'" not in page
    held_out = dict(m, in_sample=False)
    assert "met" in summary_text(held_out, loose) and "in-sample" not in summary_text(held_out, loose)


def test_a_config_that_does_not_say_what_it_was_fitted_on_is_said():
    m = dict(_metrics(), in_sample=None, fitted_on=None)
    assert "does not record what it was fitted on" in summary_text(m)
    assert "does not record what it was fitted on" in render_validation_html(m, [])
