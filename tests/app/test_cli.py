"""The ``palpate`` command line, in process via ``main([...])``, with a stand-in kernel.

The stand-in (``fake_rod``) makes these tests independent of the numba kernel and
lets them check the plumbing exactly: chunking, bad-row marking, units, no-overwrite,
exit codes and messages. ``test_cli_e2e.py`` runs the real kernel.
"""

import enum
import json
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import palpate.estimation.batch
import palpate.rod
from palpate.app.cli.main import main
from palpate.io import REQUIRED_COLUMNS, read_estimate, read_shape, write_run


class FakeStatus(enum.IntEnum):
    OK = 0
    BAD_INPUT = 1
    NO_STRETCH_ROOT = 2
    NOT_CONVERGED = 6

    @classmethod
    def describe(cls, code):
        return cls(int(code)).name.lower()


@pytest.fixture
def fake_rod(monkeypatch):
    """Replace the kernel: contact = pressures·1e-6, tip load = 2·base reading;
    a negative base_fz 'fails' with NO_STRETCH_ROOT."""
    calls = []

    def estimate(robot, base_wrench, pressures, rtol=1e-7, atol=1e-10, shape_points=0):
        calls.append(dict(n=len(base_wrench), rtol=rtol, atol=atol, shape_points=shape_points,
                          pressures=np.array(pressures)))
        n = len(base_wrench)
        fail = base_wrench[:, 2] < 0
        contact = pressures * 1e-6
        wrench = base_wrench * 2.0
        contact[fail] = wrench[fail] = np.nan
        status = np.where(fail, 2, 0).astype(np.int8)
        frame = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        shape = s = None
        if shape_points:
            s = np.linspace(0, robot.module.length, shape_points)
            shape = np.zeros((n, shape_points, 3))
            shape[:, :, 2] = s
        return types.SimpleNamespace(contact=contact, tip_wrench=wrench, tip_frame=frame,
                                     status=status, shape=shape, shape_s=s)

    def solve(robot, pressures, tip_wrench=None, contact_law=None, x0=None):
        calls.append(dict(pressures=np.array(pressures), tip_wrench=np.array(tip_wrench)))
        ok = tip_wrench[2] < 10  # "fails" for a huge push
        # one case: scalars, no sample axis (as rod.solve)
        return types.SimpleNamespace(
            base_wrench=np.asarray(tip_wrench) + 1.0, contact=np.array([0, 0, 0.091]),
            tip_frame=np.eye(3), tip_wrench=np.asarray(tip_wrench),
            converged=bool(ok), residual=1e-12 if ok else 1.0, iterations=4, status=0 if ok else 6)

    def tip_sensor_reading(robot, contact, tip_frame, tip_wrench):
        return np.asarray(tip_wrench) * 0.5

    monkeypatch.setattr(palpate.rod, "estimate", estimate, raising=False)
    monkeypatch.setattr(palpate.rod, "solve", solve, raising=False)
    monkeypatch.setattr(palpate.rod, "Status", FakeStatus, raising=False)
    monkeypatch.setattr(palpate.rod, "tip_sensor_reading", tip_sensor_reading, raising=False)
    # a stand-in has no compiled kernel to load before the run file is read
    monkeypatch.setattr(palpate.estimation.batch, "load_kernel", lambda robot: None)
    return calls


def make_run(path, n=10, **kw):
    t = np.arange(n) * 0.02
    p = np.column_stack([np.arange(n) * 1000.0, np.zeros(n), np.full(n, 500.0)])
    b = np.tile([0.01, 0.02, 0.3, 0.001, 0.002, 0.003], (n, 1))
    return write_run(path, t, p, b, **kw)


def run_cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(err, *words):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("palpate: error: ")
    assert "Traceback" not in err
    for w in words:
        assert str(w) in lines[0], (w, lines[0])


# --------------------------------------------------------------------------- help / usage

def test_top_level_help(capsys):
    rc, out, _ = run_cli(capsys, "--help")
    assert rc == 0
    for cmd in ("estimate", "solve", "simulate", "image", "demo"):
        assert cmd in out


@pytest.mark.parametrize("cmd, units", [
    ("estimate", ["[s]", "[N]", "[N·m]", "[m]", "Pa", "atm"]),
    ("solve", ["[N]", "[N·m]", "[m]", "Pa", "atm"]),
    ("demo", ["DIR"]),
])
def test_subcommand_help_has_units(capsys, cmd, units):
    rc, out, _ = run_cli(capsys, cmd, "--help")
    assert rc == 0
    for u in units:
        assert u in out, u


def test_usage_errors_exit_2(capsys):
    assert run_cli(capsys)[0] == 2                          # no command
    assert run_cli(capsys, "estimate", "x.csv")[0] == 2     # -o missing
    assert run_cli(capsys, "solve", "--pressure", "0", "0")[0] == 2
    assert run_cli(capsys, "estimate", "x.csv", "-o", "y", "--rtol", "-1")[0] == 2
    assert run_cli(capsys, "estimate", "x.csv", "-o", "y", "--rtol", "1.5")[0] == 2
    assert run_cli(capsys, "estimate", "x.csv", "-o", "y", "--atol", "nan")[0] == 2
    assert run_cli(capsys, "estimate", "x.csv", "-o", "y", "--bogus")[0] == 2
    rc, _, err = run_cli(capsys, "estimate", "x.csv", "-o", "y", "--pressure-unit", "furlong")
    assert rc == 2 and "unknown pressure unit" in err


def test_version(capsys):
    rc, out, _ = run_cli(capsys, "--version")
    assert rc == 0 and out.startswith("palpate ")


# --------------------------------------------------------------------------- estimate

def test_estimate_writes_output_and_summary(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv", n=10)
    out = tmp_path / "out.csv"
    rc, stdout, err = run_cli(capsys, "estimate", run, "-o", out, "--rtol", "1e-9")
    assert rc == 0, err
    est = read_estimate(out)
    np.testing.assert_allclose(est.t, np.arange(10) * 0.02)
    np.testing.assert_allclose(est.contact[:, 0], np.arange(10) * 1e-3)
    np.testing.assert_allclose(est.tip_wrench[0], [0.02, 0.04, 0.6, 0.002, 0.004, 0.006])
    assert (est.status == 0).all() and est.extra["status_name"] == ("ok",) * 10
    assert fake_rod[0]["rtol"] == 1e-9 and fake_rod[0]["atol"] == 1e-10  # kernel default kept
    assert "10 samples" in stdout and "ok 10" in stdout and str(out) in stdout


def test_estimate_in_chunks_with_progress(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv", n=10)
    rc, _, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv", "--chunk", "3",
                         "--progress", "always")
    assert rc == 0, err
    assert [c["n"] for c in fake_rod] == [3, 3, 3, 1]
    assert "10/10" in err  # the bar's final state


def test_estimate_never_overwrites(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv")
    out = tmp_path / "out.csv"
    out.write_text("keep me\n")
    rc, _, err = run_cli(capsys, "estimate", run, "-o", out)
    assert rc == 1
    assert_one_line_error(err, out, "already exists", "--force")
    assert out.read_text() == "keep me\n"
    assert fake_rod == []  # refused before doing any work
    rc, _, err = run_cli(capsys, "estimate", run, "-o", out, "--force")
    assert rc == 0 and read_estimate(out).t.shape == (10,)


def test_estimate_existing_shape_file_refused_early(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv")
    (tmp_path / "s.npz").write_bytes(b"old")
    rc, _, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv", "--shape", tmp_path / "s.npz")
    assert rc == 1 and "s.npz" in err and not (tmp_path / "o.csv").exists() and fake_rod == []


def test_estimate_bad_run_file_one_line_error(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv")
    lines = run.read_text().splitlines()
    lines[4] = lines[4].replace("0.3", "zero point three", 1)
    run.write_text("\n".join(lines) + "\n")
    rc, _, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv")
    assert rc == 1
    assert_one_line_error(err, run, "line 5 (data row 4)", "column 'base_fz'",
                          "expected a number", "--skip-bad-rows")
    assert not (tmp_path / "o.csv").exists()


def test_estimate_missing_column_and_missing_file(tmp_path, capsys, fake_rod):
    bad = tmp_path / "bad.csv"
    bad.write_text(",".join(c for c in REQUIRED_COLUMNS if c != "p3") + "\n" + ",".join(["0"] * 9) + "\n")
    rc, _, err = run_cli(capsys, "estimate", bad, "-o", tmp_path / "o.csv")
    assert rc == 1
    assert_one_line_error(err, bad, "missing required column 'p3'")
    rc, _, err = run_cli(capsys, "estimate", tmp_path / "none.csv", "-o", tmp_path / "o.csv")
    assert rc == 1
    assert_one_line_error(err, "none.csv", "not found")


def test_estimate_skip_bad_rows_marks_rows(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv", n=8)
    lines = run.read_text().splitlines()
    lines[3] = lines[3].replace("0.3", "nan", 1)      # data row 3
    lines[6] = "0.0" + lines[6][lines[6].index(","):]  # data row 6: time goes back
    run.write_text("\n".join(lines) + "\n")
    rc, out, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv", "--skip-bad-rows")
    assert rc == 0, err
    est = read_estimate(tmp_path / "o.csv")
    bad_input = int(FakeStatus.BAD_INPUT)
    np.testing.assert_array_equal(np.flatnonzero(est.status == bad_input) + 1, [3, 6])
    assert est.extra["status_name"][2] == "bad_input"
    assert np.isnan(est.tip_wrench[[2, 5]]).all() and np.isfinite(est.tip_wrench[[0, 1, 3, 4, 6, 7]]).all()
    assert sum(c["n"] for c in fake_rod) == 6  # bad rows never reach the kernel
    assert "bad_input 2" in out and "ok 6" in out
    assert "warning: 2 row(s)" in err and "data row 3" in err


def test_estimate_model_failure_is_a_status_not_an_error(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv", n=4)
    lines = run.read_text().splitlines()
    lines[2] = lines[2].replace("0.3", "-0.3", 1)
    run.write_text("\n".join(lines) + "\n")
    rc, out, _ = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv")
    assert rc == 0
    est = read_estimate(tmp_path / "o.csv")
    np.testing.assert_array_equal(est.status, [0, 2, 0, 0])
    assert "no_stretch_root 1" in out


@pytest.mark.parametrize("unit, factor", [("Pa", 1.0), ("kPa", 1e3), ("atm", 101325.0)])
def test_estimate_pressure_unit(tmp_path, capsys, fake_rod, unit, factor):
    run = make_run(tmp_path / "run.csv", n=3)
    rc, _, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv", "--pressure-unit", unit)
    assert rc == 0, err
    np.testing.assert_allclose(fake_rod[0]["pressures"][:, 2], 500.0 * factor)


def test_estimate_keep_columns_and_tip_frame(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv", n=3, slider_y=[0, 1e-4, 2e-4],
                   extra={"true_fz": ["", "1.5", "x"], "status": ["a", "b", "c"]})
    out = tmp_path / "o.csv"
    rc, _, err = run_cli(capsys, "estimate", run, "-o", out, "--keep-columns", "--tip-frame")
    assert rc == 0, err
    header = out.read_text().splitlines()[0].split(",")
    assert header[:11] == ["t", "px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz", "status"]
    assert header[12:21] == [f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
    assert header[21:] == ["p1", "p2", "p3", "base_fx", "base_fy", "base_fz", "base_mx",
                           "base_my", "base_mz", "slider_y", "true_fz", "input_status"]
    est = read_estimate(out)
    assert est.extra["true_fz"] == ("", "1.5", "x")  # untouched text
    assert est.extra["input_status"] == ("a", "b", "c")
    np.testing.assert_array_equal(est.tip_frame[0], np.eye(3))


def test_estimate_shape_file(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv", n=5)
    rc, out, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv",
                           "--shape", tmp_path / "s.npz", "--shape-points", "7", "--chunk", "2")
    assert rc == 0, err
    data = read_shape(tmp_path / "s.npz")
    assert data["s"].shape == (7,) and data["shape"].shape == (5, 7, 3)
    np.testing.assert_allclose(data["shape"][3, :, 2], data["s"])
    assert "s.npz" in out


def test_estimate_bad_robot_config(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv")
    cfg = tmp_path / "robot.toml"
    cfg.write_text("[module]\nlength = -1\nouter_radius = 0.01\nyoungs_modulus = 1e5\n"
                   "[environment]\ngravity = [0, 0, 9.81]\n")
    rc, _, err = run_cli(capsys, "estimate", run, "--robot", cfg, "-o", tmp_path / "o.csv")
    assert rc == 1
    assert_one_line_error(err, cfg, "[module.length]")
    rc, _, err = run_cli(capsys, "estimate", run, "--robot", "no-such-robot", "-o", tmp_path / "o.csv")
    assert rc == 1
    assert_one_line_error(err, "no-such-robot")


def test_quiet(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv")
    rc, out, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv", "-q")
    assert rc == 0 and out == "" and err == ""


# --------------------------------------------------------------------------- solve

def test_solve_json(capsys, fake_rod):
    rc, out, err = run_cli(capsys, "solve", "--pressure", "0.5atm", "20kPa", "-0.1atm",
                           "--tip-force", "0", "-1e-3", "-0.2", "--tip-moment", "0", "0", "1e-4",
                           "--json")
    assert rc == 0, err
    res = json.loads(out)
    for key in ("base_force", "base_moment", "contact", "tip_frame", "converged"):
        assert key in res
    assert res["converged"] is True
    assert res["base_force"] == pytest.approx([1.0, 1 - 1e-3, 0.8])
    assert res["base_moment"] == pytest.approx([1.0, 1.0, 1.0001])
    assert res["tip_frame"] == [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    assert res["tip_sensor"] == pytest.approx([0, -5e-4, -0.1, 0, 0, 5e-5])
    np.testing.assert_allclose(fake_rod[0]["pressures"], [50662.5, 20000.0, -10132.5])
    np.testing.assert_allclose(fake_rod[0]["tip_wrench"], [0, -1e-3, -0.2, 0, 0, 1e-4])


def test_solve_text_and_pressure_unit(capsys, fake_rod):
    rc, out, err = run_cli(capsys, "solve", "--robot", "stiff-flop", "--pressure", "0.25", "0", "-0.1",
                           "--pressure-unit", "atm", "--tip-force", "0", "0", "-0.1")
    assert rc == 0, err
    np.testing.assert_allclose(fake_rod[0]["pressures"], [25331.25, 0, -10132.5])
    assert "base reading" in out and "F_b [N]" in out and "contact point c [m]" in out
    assert "converged: yes" in out


def test_solve_not_converged_exit_3(capsys, fake_rod):
    rc, out, _ = run_cli(capsys, "solve", "--pressure", "0", "0", "0", "--tip-force", "0", "0", "50",
                         "--json")
    assert rc == 3 and json.loads(out)["converged"] is False


def test_solve_bad_pressure_text(capsys, fake_rod):
    rc, _, err = run_cli(capsys, "solve", "--pressure", "0.5atm", "lots", "0", "--tip-force", "0", "0", "0")
    assert rc == 1
    assert_one_line_error(err, "cannot read pressure 'lots'")
    assert fake_rod == []


# --------------------------------------------------------------------------- demo

def test_demo_passes_its_options(tmp_path, capsys, monkeypatch):
    import palpate.app.demo

    got = {}

    def run_demo(out_dir, force=False, **kw):
        got.update(out_dir=out_dir, force=force, **kw)
        return 0

    monkeypatch.setattr(palpate.app.demo, "run_demo", run_demo)
    rc, _, _ = run_cli(capsys, "demo", "-o", tmp_path / "d", "--force")
    assert rc == 0 and got == {"out_dir": tmp_path / "d", "force": True, "reality": None, "seed": 0, "passes": 3,
                               "repeats": 3, "progress": True, "workers": None, "sample_rate": None,
                               "figures": True}
    assert isinstance(got["out_dir"], Path)
    rc, _, _ = run_cli(capsys, "demo", "-o", tmp_path / "e", "--passes", "1", "--repeats", "2", "--seed", "4",
                       "--sample-rate", "10", "--no-figures", "--no-progress", "--workers", "1")
    assert rc == 0 and {k: got[k] for k in ("passes", "repeats", "seed", "sample_rate", "figures", "progress",
                                             "workers")} == {"passes": 1, "repeats": 2, "seed": 4, "sample_rate": 10.0,
                                                             "figures": False, "progress": False, "workers": 1}


# --------------------------------------------------------------------------- subprocess

def test_help_in_a_subprocess():
    res = subprocess.run([sys.executable, "-m", "palpate", "--help"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "estimate" in res.stdout and res.stderr == ""
    script = Path(sys.executable).with_name("palpate")
    if script.exists():  # the console script declared in pyproject
        res = subprocess.run([str(script), "estimate", "--help"],
                             capture_output=True, text=True, timeout=60)
        assert res.returncode == 0 and "--pressure-unit" in res.stdout


def test_user_error_exit_code_in_a_subprocess(tmp_path):
    res = subprocess.run([sys.executable, "-m", "palpate", "estimate", str(tmp_path / "x.csv"),
                          "-o", str(tmp_path / "o.csv")], capture_output=True, text=True, timeout=60)
    assert res.returncode == 1
    assert res.stderr.startswith("palpate: error: ") and "Traceback" not in res.stderr


# --------------------------------------------------------------------------- what a new user hit

def test_cli_says_use_force_not_python(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv")
    out = tmp_path / "o.csv"
    out.write_text("precious\n")
    rc, _, err = run_cli(capsys, "estimate", run, "-o", out)
    assert rc == 1
    assert_one_line_error(err, "use --force")
    assert "force=True" not in err


def test_pressures_in_atm_read_as_pa_warn(tmp_path, capsys, fake_rod):
    n = 5
    p = np.tile([0.25, 0.42, 0.5], (n, 1))  # atm values, written as if they were Pa
    b = np.tile([0.01, 0.02, 0.3, 0.001, 0.002, 0.003], (n, 1))
    run = write_run(tmp_path / "run.csv", np.arange(n) * 0.02, p, b)
    rc, out, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv")
    assert rc == 0
    assert "palpate: warning:" in err and "every pressure is below 3.15e+03 Pa" in err and "pressure unit" in err


def test_most_rows_ballooning_warn(tmp_path, capsys, fake_rod):
    # the stand-in kernel fails a negative base_fz with no_stretch_root
    n = 6
    p = np.tile([0.25, 0.42, 0.5], (n, 1))
    b = np.tile([0.01, 0.02, -0.3, 0.001, 0.002, 0.003], (n, 1))
    run = write_run(tmp_path / "run.csv", np.arange(n) * 0.02, p, b, pressure_unit="atm")
    rc, _, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv", "--pressure-unit", "atm")
    assert rc == 0
    assert "6 of 6 rows came back no_stretch_root" in err and "read as atm" in err


def test_a_plausible_run_prints_no_warning(tmp_path, capsys, fake_rod):
    rc, _, err = run_cli(capsys, "estimate", make_run(tmp_path / "run.csv"), "-o", tmp_path / "o.csv")
    assert rc == 0 and "warning" not in err


def test_speed_line_separates_estimation_from_start_up(tmp_path, capsys, fake_rod):
    rc, out, _ = run_cli(capsys, "estimate", make_run(tmp_path / "run.csv", n=10), "-o", tmp_path / "o.csv")
    assert rc == 0
    line = next(ln for ln in out.splitlines() if "samples estimated in" in ln)
    assert line.startswith("10 samples estimated in") and "samples/s" in line and "start-up" in line


def test_empty_spreadsheet_rows_are_a_note_not_a_failure(tmp_path, capsys, fake_rod):
    run = make_run(tmp_path / "run.csv", n=4)
    with open(run, "a") as f:
        f.write("," * (len(REQUIRED_COLUMNS) - 1) + "\n")
    rc, out, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv")
    assert rc == 0 and "4 samples" in out
    assert "palpate: warning:" in err and "skipped 1 row(s) whose cells are all empty" in err


def test_estimate_help_shows_the_kernel_defaults(capsys):
    from palpate.rod import DEFAULT_ATOL, DEFAULT_RTOL

    rc, out, _ = run_cli(capsys, "estimate", "--help")
    text = " ".join(out.split())
    assert rc == 0
    assert f"default: the kernel's, {DEFAULT_RTOL:g}" in text
    assert f"default: the kernel's, {DEFAULT_ATOL:g}" in text
    assert DEFAULT_RTOL == 1e-6 and DEFAULT_ATOL == 1e-9


@pytest.mark.parametrize("cmd", ["estimate", "solve", "simulate", "image", "demo", "study", "live", "sim-sensor",
                                 "import-bag"])
def test_help_has_no_restructuredtext(capsys, cmd):
    """Issue 16 case 12: ``study --help`` showed the docstring's reST backticks."""
    rc, out, _ = run_cli(capsys, cmd, "--help")
    assert rc == 0 and "``" not in out and ":func:" not in out and ":class:" not in out


def test_image_help_gives_the_window_default(capsys):
    from palpate.imaging import ImagingSettings

    rc, out, _ = run_cli(capsys, "image", "--help")
    text = " ".join(out.split())
    assert f"--window N smoothing window in samples (default {ImagingSettings().smoothing.window};" in text


def test_set_takes_a_bare_word_for_a_text_setting():
    """The README's ``--set smoothing.method=rts`` needs no JSON quotes."""
    from palpate.imaging.settings import parse_overrides

    assert parse_overrides(["smoothing.method=rts"]).smoothing.method == "rts"
    assert parse_overrides(['smoothing.method="kalman"']).smoothing.method == "kalman"
    assert parse_overrides(["smoothing.window=50"]).smoothing.window == 50


def test_pressures_in_kpa_read_as_pa_warn(tmp_path, capsys):
    """Issue 16 case 2: kPa values slipped past the 10 Pa floor, contact up to 43 mm off."""
    n = 5
    p = np.tile([25.3, 42.6, 50.7], (n, 1))  # kPa values, written as if they were Pa
    b = np.tile([0.01, 0.02, 0.45, 0.001, 0.002, 0.003], (n, 1))
    run = write_run(tmp_path / "run.csv", np.arange(n) * 0.02, p, b)
    rc, out, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv")
    assert rc == 0
    assert f"palpate: warning: {run}: every pressure is below 3.15e+03 Pa" in err
    assert "largest 50.7 Pa, read as Pa" in err and "kPa" in err


def test_a_huge_base_force_is_named(tmp_path, capsys):
    """Issue 16 case 7: base_fz = 1e6 gave no_stretch_root without a word naming it."""
    n = 5
    p = np.tile([25.3e3, 42.6e3, 50.7e3], (n, 1))
    b = np.tile([0.01, 0.02, 0.45, 0.001, 0.002, 0.003], (n, 1))
    b[2, 2] = 1e6
    run = write_run(tmp_path / "run.csv", np.arange(n) * 0.02, p, b)
    rc, out, err = run_cli(capsys, "estimate", run, "-o", tmp_path / "o.csv")
    assert rc == 0
    assert f"{run}: line 4 (data row 3), column 'base_fz': 1e+06 N is beyond any force this robot" in err
