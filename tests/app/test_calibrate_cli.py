"""palpate calibrate / validate on the command line: errors name what is missing; TOML round trip."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from palpate.app.cli.main import main
from palpate.calibration.toml_out import robot_toml
from palpate.config import load_robot, robot_from_dict


def test_calibrate_without_usable_columns(tmp_path, capsys):
    p = tmp_path / "press.csv"
    p.write_text("t,p1,p2,p3\n0,0,0,0\n0.05,1,2,3\n")
    rc = main(["calibrate", str(p), "-o", str(tmp_path / "out.toml")])
    err = capsys.readouterr().err
    assert rc == 1
    assert "no usable column set" in err and "press: pressures only" in err
    assert not (tmp_path / "out.toml").exists()


def test_calibrate_refuses_to_overwrite(tmp_path, capsys):
    p = tmp_path / "press.csv"
    p.write_text("t,p1,p2,p3\n0,0,0,0\n")
    out = tmp_path / "out.toml"
    out.write_text("keep me")
    rc = main(["calibrate", str(p), "-o", str(out)])
    assert rc == 1 and "exists" in capsys.readouterr().err
    assert out.read_text() == "keep me"


def test_validate_missing_file(tmp_path, capsys):
    rc = main(["validate", str(tmp_path / "nope.csv"), "--robot", "stiff-flop"])
    assert rc == 1 and "nope.csv" in capsys.readouterr().err


def test_robot_toml_round_trip():
    r = load_robot("tmtdyn-stiff-flop")
    text = robot_toml(r, "header", {"youngs_modulus": (r.module.youngs_modulus, 800.0, "Pa")})
    assert "# fitted: youngs_modulus" in text
    r2 = robot_from_dict(tomllib.loads(text))
    assert r2 == r
    np.testing.assert_array_equal(r2.tracker.registration("NoLoad").offset, r.tracker.registration("NoLoad").offset)


def test_calibrate_warns_when_it_starts_from_the_paper_appendage(tmp_path, capsys):
    p = tmp_path / "press.csv"
    p.write_text("t,p1,p2,p3\n0,0,0,0\n0.05,1,2,3\n")
    rc = main(["calibrate", str(p), "-o", str(tmp_path / "out.toml")])
    err = capsys.readouterr().err
    assert rc == 1  # no usable columns, but the start was named first
    assert "no --robot given" in err and "50 mm" in err


def test_remount_must_name_a_recording(tmp_path, capsys):
    p = tmp_path / "press.csv"
    p.write_text("t,p1,p2,p3\n0,0,0,0\n0.05,1,2,3\n")
    rc = main(["calibrate", str(p), "--robot", "tmtdyn-authors", "--remount", "NoLoad", "-o", str(tmp_path / "o.toml")])
    err = capsys.readouterr().err
    assert rc == 1 and "--remount NoLoad: no recording with the file stem 'NoLoad' (given: press)" in err


def test_make_calibrate_real_writes_under_an_output_folder():
    # issue 16, case 1: the target must never write into the package or a tracked config
    from pathlib import Path

    make = (Path(__file__).resolve().parents[2] / "Makefile").read_text()
    block = make[make.index("calibrate-real: "):]
    block = block.split("\n\n")[0]
    assert "-o $(CALIBRATION_OUT)/" in block and "src/palpate" not in block and "configs/" not in block


def test_uncalibrated_tracker_round_trips():
    r = robot_from_dict({"module": {"length": 0.05, "outer_radius": 0.0125, "youngs_modulus": 1e5},
                         "environment": {"gravity": [0, 0, 9.81]},
                         "tracker": {"calibrated": False, "recordings": {"B": {"offset": [0.01, 0, 0]}}}})
    r2 = robot_from_dict(tomllib.loads(robot_toml(r)))
    assert r2.tracker.calibrated is False and r2.tracker.registration("B").offset == (0.01, 0.0, 0.0)


def test_calibrate_and_validate_help_describe_them(capsys):
    # issue 16 case 12: no description; calibrate --robot did not say its default
    for cmd, words in (("calibrate", ["Fit a real rig's set-up", "default 'stiff-flop'", "50 mm", "--remount"]),
                       ("validate", ["compare it with every", "--registration", "[mm]", "[N]", "never calibrated"])):
        rc = main([cmd, "--help"])
        out = " ".join(capsys.readouterr().out.split())
        assert rc == 0
        for w in words:
            assert w in out, (cmd, w)
        assert "``" not in out


def test_calibrate_records_what_it_was_fitted_on(tmp_path):
    from types import SimpleNamespace

    from palpate.app.calibrate import fitted_on
    from palpate.config import ConfigError, FittedOn
    from palpate.io.recording import file_sha256

    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("t,p1,p2,p3\n0,1,2,3\n")
    b.write_text("t,p1,p2,p3\n0,1,2,4\n")
    recs = [SimpleNamespace(path=a), SimpleNamespace(path=b)]
    f = fitted_on(None, recs, file_sha256)
    assert f.files == ("a.csv", "b.csv") and f.sha256 == (file_sha256(a), file_sha256(b))
    assert f.holds("renamed.csv", file_sha256(a)) and not f.holds("a.csv", "0" * 64)
    # refitted from a config fitted on a: a once, then b
    assert fitted_on(FittedOn(files=("a.csv",), sha256=(file_sha256(a),)), recs[1:], file_sha256) == f
    # a start without digests keeps its names, and matching falls back to names
    g = fitted_on(FittedOn(files=("old.csv",)), recs, file_sha256)
    assert g.files == ("old.csv", "a.csv", "b.csv") and g.sha256 == () and g.holds("old.csv", file_sha256(a))
    with pytest.raises(ConfigError, match=r"fitted_on.*sha256"):
        robot_from_dict({**tomllib.loads(robot_toml(load_robot("stiff-flop"))),
                         "fitted_on": {"files": ["a.csv"], "sha256": ["xyz"]}}, "r.toml")
    text = robot_toml(load_robot("stiff-flop").model_copy(update={"fitted_on": f}))
    assert robot_from_dict(tomllib.loads(text)).fitted_on == f  # written, read back
