"""The public TMTDyn recordings end to end (decimated, to stay quick).

The data sits beside the repository, ``../shared/data/tmtdyn`` (override with the
environment variable PALPATE_TMTDYN); the tests skip, saying so, when it is absent.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from palpate.app.cli.main import main
from palpate.calibration.fit import CalibrationError, blocks_for, calibrate
from palpate.config import load_robot
from palpate.io.recording import read_recording

DATA = Path(os.environ.get("PALPATE_TMTDYN", Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "tmtdyn"))
pytestmark = pytest.mark.skipif(not (DATA / "Load1.csv").exists() or not (DATA / "NoLoad.csv").exists(),
                                reason=f"TMTDyn recordings not found in {DATA} (set PALPATE_TMTDYN)")


def _validate(capsys, *args):
    rc = main(["validate", *args, "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    return json.loads(out)


def test_load1_forward_with_shipped_config(capsys):
    m = _validate(capsys, str(DATA / "Load1.csv"), "--robot", "tmtdyn-stiff-flop", "--every", "4")
    assert m["mode"] == "forward" and m["samples"] == 278 and m["failed"] == 0
    for key in ("tip_position_error_mm", "tip_force_error_N", "tip_force_error_N_all", "tip_force_error_pct",
                "tip_orientation_error_deg", "tip_position_error_mm_loaded", "tip_force_error_along_N_loaded",
                "tip_force_error_across_N_loaded", "tip_force_error_base_frame_N_loaded",
                "tip_orientation_error_deg_loaded"):
        assert set(m[key]) == {"mean", "median", "p95", "max"}
    # the shipped config's figures on the whole run (docs/validation.md): position 2.0 mm
    assert m["tip_position_error_mm"]["mean"] < 3.0


def test_noload_shooting_at_the_tmtdyn_instants(capsys):
    m = _validate(capsys, str(DATA / "NoLoad.csv"), "--robot", "tmtdyn-stiff-flop", "--registration", "NoLoad",
                  "--at", "8.7", "15.15", "21.7", "26.2", "31.1", "35.1", "39.2", "44.6", "50.9")
    assert m["mode"] == "shooting" and m["samples"] == 9
    assert m["tip_force_error_N"] is None  # NoLoad has no tip sensor
    assert m["tip_position_error_mm"]["mean"] < 2.0  # TMTDyn's best model: 2.57 mm


def test_a_renamed_recording_of_the_rig_validates_the_same(tmp_path, capsys):
    # the rig's registration does not depend on the file name: a held-out recording of the
    # Load1 rig under another name validates with the shipped config as it is
    copy = tmp_path / "rig-2020-03-heldout.csv"
    copy.write_bytes((DATA / "Load1.csv").read_bytes())
    a = _validate(capsys, str(DATA / "Load1.csv"), "--robot", "tmtdyn-stiff-flop", "--every", "8")
    b = _validate(capsys, str(copy), "--robot", "tmtdyn-stiff-flop", "--every", "8")
    a.pop("recording"), b.pop("recording")
    assert a == b
    assert a["tip_position_error_mm"]["mean"] < 3.0


def test_an_unregistered_tracker_refuses(capsys):
    rc = main(["validate", str(DATA / "Load1.csv"), "--robot", "tmtdyn-authors", "--every", "20"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "Load1.csv has tracker columns" in err and "never calibrated" in err and "[tracker]" in err


def test_an_unknown_remount_is_named(capsys):
    rc = main(["validate", str(DATA / "NoLoad.csv"), "--robot", "tmtdyn-stiff-flop", "--registration", "Load2"])
    err = capsys.readouterr().err
    assert rc == 1 and "[tracker.recordings.Load2]" in err and "NoLoad" in err


def test_an_instant_outside_the_recording_is_an_error(capsys):
    rc = main(["validate", str(DATA / "NoLoad.csv"), "--robot", "tmtdyn-stiff-flop", "--registration", "NoLoad",
               "--at", "8.7", "100"])
    err = capsys.readouterr().err
    assert rc == 1 and "--at 100: outside the recording's time range 0 … 54.65 s" in err


def test_parameter_the_data_cannot_see_is_named():
    rec = read_recording(DATA / "NoLoad.csv")
    rec = rec.subset(np.arange(0, len(rec), 10))
    robot = load_robot("tmtdyn-stiff-flop")
    blocks = blocks_for([rec], shooting_samples=4)
    with pytest.raises(CalibrationError, match="no residual depends on tip_rx.*needs the tip F/T columns"):
        calibrate(robot, [rec], ["tip_rx"], blocks=blocks)


def test_a_recording_the_config_was_fitted_on_is_in_sample(tmp_path, capsys):
    # the shipped config records its recordings by content ([fitted_on]): Load1 under any
    # name is in-sample; the same rig with one sample fewer is not one of them
    m = _validate(capsys, str(DATA / "Load1.csv"), "--robot", "tmtdyn-stiff-flop", "--every", "20")
    assert m["in_sample"] is True and m["fitted_on"] == ["Load1.csv", "NoLoad.csv"]
    lines = (DATA / "Load1.csv").read_text().splitlines(keepends=True)
    other = tmp_path / "Load1.csv"
    other.write_text("".join(lines[:-1]))
    m = _validate(capsys, str(other), "--robot", "tmtdyn-stiff-flop", "--every", "20")
    assert m["in_sample"] is False
    rc = main(["validate", str(DATA / "Load1.csv"), "--robot", "tmtdyn-stiff-flop", "--every", "20"])
    out = capsys.readouterr().out
    assert rc == 0 and "In-sample" in out and " met" not in out.replace("claimed as met", "")
