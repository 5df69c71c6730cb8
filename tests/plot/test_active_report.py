"""The active search's page (plot/active_report.py): the answer first in every case the
search can end in, and the presses-over-posterior figure drawn from a synthetic belief."""

from __future__ import annotations

import numpy as np

from palpate.plot.active_report import active_html, fig_active_map
from palpate.plot.figures import save_figure


def _doc(**nodule):
    base = {"detected": False, "centre_m": None, "error_mm": None, "centre_sigma_mm": None,
            "footprint_radius_mm": None, "contrast_lcb": 0.01, "baseline_k_N_per_m": 350.0,
            "peak_k_N_per_m": 360.0}
    return {"strategy": "active", "force_command_N": [0.1, 0.3], "stop": "budget", "budget_s": 30.0,
            "presses": 12, "probing_time_s": 31.2, "nodule": base | nodule, "path_error_mm": {"mean": 0.3},
            "control_step_us": {"median": 250.0, "p99": 900.0}}


def _answer(page: str) -> str:
    i = page.index("<p class='answer")
    return page[i:page.index("</p>", i)]


def test_the_answer_says_what_was_found_and_why_the_search_stopped():
    loc = _doc(detected=True, centre_m=[0.0012, 0.1034], error_mm=0.41, centre_sigma_mm=0.82)
    loc["stop"] = "localised"
    a = _answer(active_html(loc, {}))
    assert "answer ok" in a and "Nodule found at (x_t, y_t) = (1.2, 103.4) mm, centre σ 0.82 mm" in a
    assert "0.41 mm from the true centre" in a and "the centre σ reached the 1 mm goal" in a
    a = _answer(active_html(_doc(), {}))
    assert "answer ok" not in a and "No nodule. Stopped after 12 presses, 31.2 s of probing" in a
    assert "budget (30 s) was spent" in a
    a = _answer(active_html(_doc(detected=True), {}))
    assert "answer ok" in a and "detected" in a and "not localised" in a


def test_the_map_figure_draws_the_presses_over_the_posterior(tmp_path):
    xs, ys = np.arange(-0.009, 0.0091, 0.0005), np.arange(0.088, 0.1121, 0.0005)
    Y, X = np.meshgrid(ys, xs, indexing="ij")
    mean = np.log(350.0) + 0.4 * np.exp(-((X - 0.001) ** 2 + (Y - 0.102) ** 2) / (2 * 0.004 ** 2))
    sd = np.full_like(mean, 0.2)
    tg = np.array([[0.0, 0.1], [0.002, 0.104], [-0.004, 0.095]])
    me = tg + 1e-4
    me[2] = np.nan  # a failed press: target drawn, no contact point
    fig = fig_active_map(xs, ys, mean, sd, tg, me, (0.001, 0.102), (0.0012, 0.1021), 0.0008, 0.006)
    assert len(fig.axes) == 4  # two maps and their colour bars
    png = save_figure(fig, tmp_path / "map")[0]
    page = active_html(_doc(), {"map": png})
    assert page.count("src='data:image/png;base64,") == 1 and page.index("answer") < page.index("<img")
