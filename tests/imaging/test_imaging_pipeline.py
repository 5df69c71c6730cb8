"""End-to-end tests of the imaging shell (manifest + CSVs -> tables, figures, report).

The runs come from the linear-spring tissue of ``tests/imaging/synthetic.py``, written
in the run-file format of docs/interfaces.md. The Cosserat estimator is replaced by a
test double (``fake_estimator``) that decodes the tip load and contact point we encoded
in the base columns, so these tests exercise the imaging alone and run without the
numba core. The tip-sensor columns are written with the forward map of docs/model.md §7
(R = I), so the shell's inverse transform is exercised too.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from synthetic import gaussian_nodule, linear_spring_experiment

from palpate.app.cli.main import main
from palpate.app.image import image_experiment
from palpate.config import builtin_robot_path
from palpate.imaging import ImagingSettings
from palpate.notices import NoticeKind

ROBOT = tomllib.loads(builtin_robot_path("stiff-flop").read_text())
L_T, L_S = ROBOT["tip"]["length"], ROBOT["tip"]["sensor_offset"]


def fake_estimator(robot, bw, p):
    """Test double of palpate.rod.estimate: base_f* = F_t, base_m* = contact point."""
    n = len(bw)
    return SimpleNamespace(contact=bw[:, 3:6].copy(),
                           tip_wrench=np.hstack([bw[:, :3], np.zeros((n, 3))]),
                           tip_frame=np.broadcast_to(np.eye(3), (n, 3, 3)).copy(),
                           status=np.zeros(n, np.int8))


def _write_csv(path: Path, cols: dict[str, np.ndarray]) -> None:
    names = list(cols)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for i in range(len(cols[names[0]])):
            w.writerow([repr(float(cols[k][i])) if k != "sim_status" else int(cols[k][i])
                        for k in names])


def write_experiment(root: Path, runs, nodule=None, skip=()) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    entries = []
    for r in runs:
        n = len(r.t)
        cols: dict[str, np.ndarray] = {"t": r.t}
        # tip-sensor reading in its own frame (R = I): f = F, tau = (c - o_s) x F (docs/model.md §7)
        FT = r.load_T[:, :3]
        lever = np.array([0.0, 0.0, L_T - L_S]) if r.probe == "continuum" else np.zeros(3)
        tau = np.cross(lever, FT)
        if r.probe == "continuum":
            for j in range(3):
                cols[f"p{j + 1}"] = r.pressures[:, j]
            for j, c in enumerate(("fx", "fy", "fz")):
                cols[f"base_{c}"] = r.load_B[:, j]
            for j, c in enumerate(("mx", "my", "mz")):
                cols[f"base_{c}"] = r.contact[:, j]
        else:
            for j, c in enumerate("xyz"):
                cols[f"probe_{c}"] = r.contact[:, j]
        for j, c in enumerate(("fx", "fy", "fz")):
            cols[f"tip_{c}"] = FT[:, j]
        for j, c in enumerate(("mx", "my", "mz")):
            cols[f"tip_{c}"] = tau[:, j]
        cols["slider_y"] = r.slider_y
        cols["sim_status"] = r.sim_status if r.sim_status is not None else np.zeros(n, int)
        cols.update(r.truth)
        if r.name not in skip:
            _write_csv(root / r.name, cols)
        e = {"file": r.name, "scenario": r.scenario, "repeat": r.repeat, "probe": r.probe,
             "pass_x": r.pass_x}
        if r.probe == "rigid":
            e["indentation"] = r.indentation
        entries.append(e)
    man = {"format": "palpate-experiment/1", "seed": 0, "noise": True, "robot": ROBOT,
           "phantom": None, "surface_height": 0.089, "slider_speed": 0.007,
           "sample_rate": 50.0, "nodule": nodule, "runs": entries}
    (root / "manifest.json").write_text(json.dumps(man))
    return root / "manifest.json"


NOD = (0.0, 0.06)


@pytest.fixture(scope="module")
def imaged(tmp_path_factory):
    """One imaging of a small noisy experiment with a nodule, a missing run file and
    invalid samples; shared by the tests below (the imaging is the slow part)."""
    root = tmp_path_factory.mktemp("exp")
    kz = gaussian_nodule(300.0, 0.5, NOD[0], NOD[1], 0.004)
    ky = gaussian_nodule(90.0, 0.5, NOD[0], NOD[1] - 0.005, 0.003)
    runs = linear_spring_experiment(kz=kz, ky=ky, repeats=2, passes=(-0.004, 0.0, 0.004),
                                    noise_force=0.005, noise_T=0.002, noise_contact=1e-5,
                                    rigid_indentations=(0.5e-3, 1.0e-3), t_contact=12.0)
    status = runs[0].sim_status.copy()
    status[400:410] = 3      # ten invalid samples, must be excluded and counted
    runs[0] = dataclasses.replace(runs[0], run=dataclasses.replace(runs[0].run, sim_status=status))
    man = write_experiment(root / "in", runs, nodule={"x_t": NOD[0], "y_t": NOD[1]},
                           skip=(runs[5].name,))
    out = root / "out"
    # tare off: the test double's base columns are not real base readings;
    # surface_exponent 1: the tissue is a linear spring, not Hertzian
    # PNG only: svg and pdf in tests/plot
    st = ImagingSettings(estimation={"tare": "none"}, stiffness={"surface_exponent": 1.0})
    res = image_experiment(man, out, st, progress=False, estimator=fake_estimator)
    return res, out, runs


def test_report_and_every_figure_written(imaged):
    res, out, _ = imaged
    assert res.complete
    html = (out / "index.html").read_text()
    assert "INCOMPLETE" not in html and "FAILED" not in html
    assert "Table I" in html and "Settings used" in html
    names = {"fig4_raw_run", "fig6_tip_force", "fig7_stiffness", "fig8_error_analysis",
             "fig9_surface_3d", "fig_maps", "fig_coef_map"}
    assert set(res.figures) == names, res.warnings
    for paths in res.figures.values():
        assert {p.suffix for p in paths} == {".png"}
        for p in paths:
            assert p.is_file() and p.stat().st_size > 1000, p
    assert html.count("data:image/png;base64,") == len(names)
    for f in ("table1.md", "table1.csv", "pairs.csv", "settings.json", "imaging.json",
              "maps.npz"):
        assert (out / f).stat().st_size > 0, f
    assert not list(out.rglob("*.tmp")), "temporary files left behind"
    # settings.json and imaging.json's settings block: grouped, and a valid settings file
    from palpate.imaging.settings import GROUPS, load_settings

    written = json.loads((out / "settings.json").read_text())
    assert set(written) == {"preset", "confidence", *GROUPS}
    assert written["estimation"]["tare"] == "none" and written["stiffness"]["surface_exponent"] == 1.0
    assert json.loads((out / "imaging.json").read_text())["settings"] == written
    assert load_settings(out / "settings.json") == res.core.settings


def test_missing_run_and_excluded_samples_reported(imaged):
    res, out, runs = imaged
    missing = runs[5].name
    assert any(missing in str(w) and "not found" in str(w) and w.run == missing
               for w in res.warnings.of(NoticeKind.RUN_SKIPPED))
    html = (out / "index.html").read_text()
    assert missing in html
    ex = res.summary()["excluded_samples"]
    assert ex["sim_status"] == 10
    first = next(p for p in res.core.runs if p.run.name == runs[0].name)
    assert first.n_excluded["sim_status"] == 10
    assert any("10 of" in str(w) and "sim_status" in str(w) and w.samples == 10
               for w in res.warnings.of(NoticeKind.SAMPLES_EXCLUDED))


def test_summary_fields_and_accuracy_on_linear_tissue(imaged):
    res, _, _ = imaged
    s = res.summary()
    json.dumps(s)  # JSON-ready
    for key in ("tip_force_error_pct", "tip_force_error_pct_vs_T", "surface_error_mm",
                "kz_error_pct", "ky_error_pct", "nodule", "nodule_error_mm"):
        assert key in s
    assert set(s["tip_force_error_pct"]) == {"I", "II", "III"}
    for d in s["tip_force_error_pct"].values():
        assert d["norm"] < 3.0
    assert s["surface_error_mm"]["map"] < 0.05
    assert s["nodule"]["detected"]
    assert s["nodule_error_mm"] < 1.5
    # T from the tip-sensor columns inverted exactly (docs/model.md §7): moments about c vanish
    p = next(p for p in res.core.runs if p.run.probe == "continuum" and p.used)
    assert np.nanmax(np.abs(p.run.load_T[:, 3:])) < 1e-12


def test_table1_layout(imaged):
    res, out, _ = imaged
    md = (out / "table1.md").read_text()
    assert "| quantity | I | II | III | IV |" in md
    for q in ("f_tyB [N]", "f_tzB [N]", "k_zB [N/m]", "k_yB [N/m]", "k*_zB [N/m]", "e_B [mm]"):
        assert q in md, q
    rows = list(csv.DictReader((out / "table1.csv").open()))
    kz = [r for r in rows if r["quantity"] == "k_zB" and r["scenario"] == "I"][0]
    assert kz["unit"] == "N/m" and float(kz["M"]) > 250


def _image_cli(capsys, *argv):
    rc = main(["image", *map(str, argv)])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    # bad input: exit 1 and one line "palpate: error: ...", like every other command
    assert rc == 1 and len(lines) == 1 and lines[0].startswith("palpate: error: "), (rc, err)
    return lines[0]


def test_cli_refuses_non_empty_dir_and_names_bad_setting(imaged, tmp_path, capsys):
    res, out, _ = imaged
    man = res.manifest_path
    before = (out / "index.html").stat().st_mtime_ns
    assert "--force" in _image_cli(capsys, man, "-o", out, "--no-progress")
    assert (out / "index.html").stat().st_mtime_ns == before
    assert "smoothing.window" in _image_cli(capsys, man, "-o", tmp_path / "o", "--set",
                                            "smoothing.window=0")
    # a flat key of before the grouping names its new dotted key
    assert "smoothing.window" in _image_cli(capsys, man, "-o", tmp_path / "o", "--set",
                                            "smoothing_window=5")
    assert "no_such_key" in _image_cli(capsys, man, "-o", tmp_path / "o", "--set", "no_such_key=1")
    assert "manifest not found" in _image_cli(capsys, tmp_path / "nope.json", "-o", tmp_path / "o")


def test_bad_inputs_give_messages_and_the_rest(tmp_path):
    """Equal indentations (no k*), a run without y_t overlap, NaN estimates."""
    runs = linear_spring_experiment(kz=300.0, repeats=2,
                                    indentations={"I": 2e-3, "II": 2e-3, "III": 1.2e-3},
                                    t_contact=8.0)
    # a run that starts 300 mm further along: no overlap with the others
    far = runs[-1].run
    runs[-1] = dataclasses.replace(runs[-1], run=dataclasses.replace(
        far, slider_y=far.slider_y + 0.3, info=dataclasses.replace(far.info, name="III-far.csv")))
    # a run whose estimates are all NaN
    nan_run = runs[0] = dataclasses.replace(runs[0], load_B=np.full_like(runs[0].load_B, np.nan))
    man = write_experiment(tmp_path / "in", runs)
    res = image_experiment(man, tmp_path / "out", ImagingSettings(estimation={"tare": "none"}), progress=False,
                           estimator=fake_estimator, figures=False)
    text = "\n".join(res.warnings.texts())
    assert "pair I-II" in text and "nearly equal" in text
    assert "III-far.csv" in text and "overlap" in text
    assert nan_run.name in text
    html = (tmp_path / "out" / "index.html").read_text()
    assert "nearly equal" in html and "III-far.csv" in html
    # the rest is still produced: I-III and II-III give k* = 300 N/m
    good = [r for r in res.core.pair_table if r.quantity == "k*_zB" and r.scenario == "II-III"]
    assert good and abs(good[0].stat.M - 300.0) < 1e-6


def test_no_usable_run_is_an_error_not_no_nodule(tmp_path, capsys):
    """Issue 16 case 3: every run missing warned, printed "no nodule detected" and exit 0."""
    runs = linear_spring_experiment(kz=300.0, repeats=1, t_contact=8.0)
    man = write_experiment(tmp_path / "in", runs)
    for r in runs:
        (tmp_path / "in" / r.name).unlink()
    line = _image_cli(capsys, man, "-o", tmp_path / "out", "--no-progress")
    assert f"{man}: nothing to image: none of its runs could be read" in line
    assert "no nodule" not in line
    html = (tmp_path / "out" / "index.html").read_text()
    assert "FAILED" in html and "nothing to image" in html


def test_failure_leaves_a_report_that_says_so(tmp_path):
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError):
        image_experiment(tmp_path / "in" / "manifest.json", tmp_path / "out", progress=False)
    html = (tmp_path / "out" / "index.html").read_text()
    assert "FAILED" in html and "not valid JSON" in html


def test_report_opens_with_the_answer_and_links_the_other_reports(imaged):
    """The page answers first (nodule found? where, which probe, confidence, the maps),
    then warnings and tables; related reports are linked; a preset report says so."""
    import dataclasses

    from palpate.plot.report_html import render_report

    res, out, _ = imaged
    html = (out / "index.html").read_text()
    answer = html.index("<h2>Answer</h2>")
    assert answer < html.index("<h2>Warnings") < html.index("Table I")
    assert "Nodule found" in html[answer:html.index("<h2>Warnings")]
    # the maps figure sits with the answer, not among the other figures
    assert answer < html.index("alt='fig_maps'") < html.index("<h2>Warnings")
    assert html.count("alt='fig_maps'") == 1
    res2 = dataclasses.replace(res, links=[("preset paper", "paper/index.html")],
                               core=dataclasses.replace(res.core,
                                                        settings=ImagingSettings(preset="paper")))
    page = render_report(res2)
    assert "href='paper/index.html'" in page
    assert "<title>palpate stiffness imaging — preset paper" in page


def test_report_renders_in_a_real_browser(imaged, tmp_path):
    """A headless Chromium renders the page to a screenshot (skipped without one)."""
    import shutil
    import subprocess

    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("no chromium on this machine")
    _, out, _ = imaged
    shot = tmp_path / "page.png"
    subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    "--window-size=1200,1600", f"--screenshot={shot}",
                    (out / "index.html").as_uri()], check=True, timeout=120,
                   capture_output=True)
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (w, h) == (1200, 1600) and len(data) > 20_000  # a page, not a blank


def test_cli_preset_paper_gives_the_model_md_section_9_definitions():
    import argparse

    from palpate.app import image as app_image

    ap = argparse.ArgumentParser()
    app_image.configure(ap)
    s = app_image._settings(ap.parse_args(["m.json", "-o", "out", "--preset", "paper"]))
    assert (s.preset, s.stiffness.contact_point, s.stiffness.surface_exponent, s.estimation.pressure_offsets) == (
        "paper", "axis", 1.0, False)
    s = app_image._settings(ap.parse_args(["m.json", "-o", "out", "--preset", "paper",
                                           "--set", "stiffness.surface_exponent=1.5"]))
    assert s.stiffness.contact_point == "axis" and s.stiffness.surface_exponent == 1.5  # --set wins
    d = app_image._settings(ap.parse_args(["m.json", "-o", "out"]))
    assert (d.preset, d.stiffness.contact_point, d.stiffness.surface_exponent, d.estimation.pressure_offsets) == (
        "default", "sphere", 1.5, True)


def test_answer_leads_with_the_continuum_probe_and_the_runs_table_shows_the_lane(imaged):
    """Issue 16 item 7: the answer box led with the rigid probe (the headline detection), and
    the per-run table's "x pass" showed the frame offset where the lane is meant."""
    import dataclasses

    from palpate.plot.report_html import _runs_html, render_report

    res, _, _ = imaged
    page = render_report(res)
    answer = page[page.index("<h2>Answer</h2>"):page.index("<h2>Warnings")]
    first = answer[answer.index("<p class='answer"):answer.index("</p>")]
    assert "continuum probe" in first and "rigid" not in first
    # it names the detection that decided, not the paper's (issue 16's review)
    if "Nodule found" in first:
        want = ("the matched detection" if res.core.settings.detection.map == "matched"
                else "the paper's detection")
        assert want in first and "the paper's method" not in first
    assert answer.index("the rigid probe (the comparison)") > answer.index("</p>")
    # a run that follows the line x_t = -4 mm from a frame 19.7 mm off
    p0 = res.core.runs[0]
    est = p0.run  # the estimated run; its record's info holds what the manifest says
    info = dataclasses.replace(est.run.info, pass_x=-0.0197, line_x=-0.004)
    moved = dataclasses.replace(p0, run=dataclasses.replace(est, run=dataclasses.replace(est.run, info=info)))
    table = _runs_html(dataclasses.replace(res, core=dataclasses.replace(res.core, runs=[moved])))
    assert "<th>lane x_t</th>" in table
    assert "-4 mm" in table and "-19.7" not in table


def test_fig9_draws_one_ribbon_per_lane_with_a_legend(imaged):
    """Issue 16 item 7: Fig. 9's continuum surfaces were blank over the nodule (tip-following
    bins there hold fewer than map_min_runs runs), its red dot had no legend."""
    from palpate.plot.surface3d import fig_surface_3d, lane_maps

    res, _, _ = imaged
    core = res.core
    lane = lane_maps(core)
    assert lane.values["kz_B"].shape[0] == len(core.passes)
    assert np.isfinite(lane.values["kz_B"]).sum() >= np.isfinite(core.maps.values["kz_B"]).sum()
    fig = fig_surface_3d(core)
    texts = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert any(t.startswith("true nodule centre") for t in texts), texts
    assert all(ax.get_xlabel() == "x_t [mm]" for ax in fig.axes if hasattr(ax, "get_zlabel"))


def test_fig9_draws_no_surface_where_a_cell_has_no_value():
    """Issue 16: a cell without k* or e is a grey floor under the gap, never a coloured quad;
    the quads join neighbouring cells that both have a value."""
    from palpate.plot.surface3d import _floor_polys, _lane_polys, _runs_of

    y = np.arange(10.0)
    z = np.array([0.0, 0.1, np.nan, np.nan, 0.3, np.nan, 0.5, 0.6, 0.7, np.nan])
    has = np.isfinite(z)
    assert [(sl.start, sl.stop) for sl in _runs_of(has)] == [(0, 2), (4, 5), (6, 9)]
    polys, cells = _lane_polys(0.0, 1.0, y, z, has, 1.0)
    assert cells == [0, 4, 6, 7]  # 0-1, the lone cell 4 as a tile, 6-7, 7-8
    assert all(np.isfinite(q).all() for q in polys)
    used_y = {float(v) for q in polys for v in q[:, 1]}
    assert not used_y & {2.0, 3.0, 5.0, 9.0}  # no quad reaches a cell without a value
    floors = _floor_polys(0.0, 1.0, y, ~has, -1.0, 1.0)
    spans = sorted((q[:, 1].min(), q[:, 1].max()) for q in floors)
    assert spans == [(1.5, 3.5), (4.5, 5.5), (8.5, 9.5)]
    assert all((q[:, 2] == -1.0).all() for q in floors)


def test_tips_apart_marks_where_no_two_scenarios_touch_the_same_point():
    """The pair stage's own mask (imaging.pairs.far_from_median): with the tips 4 mm apart no
    two of three runs lie within pair_max_dx / 2 of their median; 0.2 mm apart they do."""
    from palpate.imaging.pairs import far_from_median

    X = np.array([[0.0, 0.0], [0.0002, 0.004], [-0.0002, -0.004]])
    close = (~far_from_median(X, 1.5e-3)).sum(0)
    assert close.tolist() == [3, 1]
    assert not far_from_median(X, None).any()
