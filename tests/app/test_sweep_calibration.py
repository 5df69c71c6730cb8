"""``palpate sweep --calibration FILE``: a bad file is a clear error before anything runs
(docs/control.md §2); the controller-side effect is tested in tests/control."""

from __future__ import annotations

import pytest

from palpate.app.cli.errors import EXIT_USER_ERROR
from palpate.app.cli.main import main


def _sweep(tmp_path, cal) -> list[str]:
    return ["sweep", "-o", str(tmp_path / "out"), "--calibration", str(cal), "--lanes", "1", "-q"]


def test_missing_calibration_file_names_it(tmp_path, capsys):
    cal = tmp_path / "nowhere.toml"
    assert main(_sweep(tmp_path, cal)) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "nowhere.toml" in err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.parametrize(("text", "key"), [
    ("[mount]\nforce_gain = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]\n", "force_gain"),
    ("[mount]\nforce_scle = 1.0\n", "force_scle"),
    ("[pressure]\npairs = [2, 1, 3]\n", "pairs"),
])
def test_bad_calibration_key_names_file_and_key(tmp_path, capsys, text, key):
    from palpate.config import builtin_config_path

    cal = tmp_path / "calibrated.toml"
    cal.write_text(builtin_config_path("stiff-flop", "robot").read_text() + "\n" + text)  # it has neither table
    assert main(_sweep(tmp_path, cal)) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "calibrated.toml" in err and key in err, err


def test_calibration_of_another_robot_is_refused(tmp_path, capsys):
    from palpate.config import builtin_config_path

    cal = tmp_path / "tmtdyn.toml"
    cal.write_text(builtin_config_path("tmtdyn-stiff-flop", "robot").read_text())
    assert main(_sweep(tmp_path, cal)) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "tmtdyn.toml" in err and "another robot" in err, err


def test_active_search_refuses_a_calibration_it_would_ignore(tmp_path, capsys):
    from palpate.config import builtin_config_path

    cal = tmp_path / "calibrated.toml"
    cal.write_text(builtin_config_path("stiff-flop", "robot").read_text())
    assert main([*_sweep(tmp_path, cal), "--strategy", "active"]) == EXIT_USER_ERROR
    assert "active search" in capsys.readouterr().err
