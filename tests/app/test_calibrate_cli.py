"""palpate calibrate / validate on the command line: errors name what is missing; TOML round trip."""

from __future__ import annotations

import tomllib

import numpy as np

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
