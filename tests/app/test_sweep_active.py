"""The active search on the twin (docs/control.md §10): on the shipped phantom (seeded
sensors) it finds the embedded nut within 2 mm and stops when localised; on the same
phantom without its nut it ends by its budget with "no nodule". Scored against the
phantom's nut, which the search never reads."""

from __future__ import annotations

import math

import pytest

from palpate.app.sweep_active import active_experiment
from palpate.config import validate_config
from palpate.sim import PhantomConfig, load_phantom


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("active") / "demo"
    return out, active_experiment(out, seed=0, progress=False)


@pytest.fixture(scope="module")
def demo(demo_dir):
    return demo_dir[1]


def test_finds_the_demo_nut_within_2_mm(demo):
    nod = demo["nodule"]
    assert demo["stop"] == "localised" and nod["detected"]
    assert nod["centre_sigma_mm"] <= 1.0
    ph = load_phantom("phantom")
    err = 1e3 * math.hypot(nod["centre_m"][0] - ph.nodule.centre[0], nod["centre_m"][1] - ph.nodule.centre[1])
    assert err == pytest.approx(nod["error_mm"], abs=1e-3) and err <= 2.0
    assert demo["probing_time_s"] <= demo["budget_s"] + 3.0 and not demo["vented"]


def test_the_report_page_gives_the_answer_first(demo_dir):
    out, doc = demo_dir
    page = (out / "index.html").read_text()
    c = doc["nodule"]["centre_m"]
    answer = page.index("class='answer ok'")
    assert f"Nodule found at (x_t, y_t) = ({1e3 * c[0]:.1f}, {1e3 * c[1]:.1f}) mm" in page[answer:]
    assert page.index("the centre σ reached the 1 mm goal") < page.index("<img")
    assert page.count("src='data:image/png;base64,") == 2
    assert (out / "figures" / "active_map.png").stat().st_size > 10_000


def test_every_press_is_a_two_force_k_from_the_estimates(demo):
    pts = demo["points"]
    assert len(pts) == demo["presses"]
    # the block is ~330-400 N/m, over the nut ~500-600 N/m (the twin's tissue at 0.1-0.3 N)
    ks = [p["k_N_per_m"] for p in pts]
    assert min(ks) > 200 and max(ks) < 900 and max(ks) > 1.3 * min(ks)
    assert demo["force_rms_error_pct"] < 5.0


def test_no_nut_ends_by_the_budget_with_no_nodule(tmp_path):
    d = load_phantom("phantom").to_dict()
    d["nodule"]["enabled"] = False
    ph = validate_config(PhantomConfig, d, "test phantom without its nut")
    doc = active_experiment(tmp_path / "none", phantom=ph, seed=0, budget=8.0, progress=False)
    assert doc["stop"] == "budget" and doc["nodule"]["detected"] is False
    assert doc["nodule"]["centre_m"] is None and doc["nodule"]["error_mm"] is None
    assert 8.0 <= doc["probing_time_s"] <= 8.0 + 4.0
    page = (tmp_path / "none" / "index.html").read_text()
    assert "class='answer'>No nodule. Stopped after" in page and "budget (8 s) was spent" in page
