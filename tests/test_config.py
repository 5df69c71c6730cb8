"""Robot config validation: every error names the file and the key, and bad values are refused."""

import re

import pytest

from palpate.config import ConfigError, RobotConfig, builtin_robot_path, load_robot

BUILTIN = builtin_robot_path("stiff-flop").read_text()


def variant(tmp_path, old, new, name="robot.toml"):
    """The shipped config with one line changed, written to ``tmp_path/name``."""
    assert re.search(old, BUILTIN, flags=re.M), old
    path = tmp_path / name
    path.write_text(re.sub(old, new, BUILTIN, count=1, flags=re.M))
    return path


def config_error(path) -> str:
    with pytest.raises(ConfigError) as exc:
        load_robot(path)
    msg = str(exc.value)
    assert str(path) in msg  # always names the file
    return msg


def test_builtin_loads_by_name_and_path():
    a = load_robot("stiff-flop")
    b = load_robot(builtin_robot_path())
    assert a == b and isinstance(a, RobotConfig)
    assert a.straight_length == pytest.approx(0.091)  # docs/model.md §10: 2 mm beyond h
    assert a.module.G == pytest.approx(40e3)


def test_unknown_builtin_name_lists_available():
    with pytest.raises(ConfigError, match="no built-in robot named 'nope'.*stiff-flop"):
        builtin_robot_path("nope")


def test_missing_file():
    with pytest.raises(ConfigError, match="nope.toml: robot config file not found"):
        load_robot("nope.toml")


def test_directory_and_binary(tmp_path):
    with pytest.raises(ConfigError, match="is a directory"):
        load_robot(tmp_path)
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00")
    assert "UTF-8" in config_error(tmp_path / "bin.toml")


def test_toml_syntax_error_names_line(tmp_path):
    msg = config_error(variant(tmp_path, r"^length = 0\.050.*$", "length == 0.050"))
    assert "not valid TOML" in msg and "line 7" in msg


@pytest.mark.parametrize(
    "old, new, key, words",
    [
        # negative radii
        (r"^outer_radius = 0\.0125", "outer_radius = -0.0125", "module.outer_radius", "greater than 0"),
        (r"^inner_radius = 0\.0045", "inner_radius = -0.001", "module.inner_radius", "greater than or equal to 0"),
        (r"^radius = 0\.0025", "radius = -0.0025", "chambers.radius", "greater than 0"),
        (r"^inner_radius = 0\.0045", "inner_radius = 0.02", "module.inner_radius", "smaller than outer_radius"),
        # chambers that do not fit in the section
        (r"^offset = 0\.0085", "offset = 0.0110", "chambers.offset", "do not fit"),
        (r"^radius = 0\.0025", "radius = 0.0045", "chambers.offset", "do not fit"),
        (r"^offset = 0\.0085", "offset = 0.0060", "chambers.offset", "cut the lumen"),
        (r"^pair_half_angle = 20\.3", "pair_half_angle = 5", "chambers.pair_half_angle", "overlap"),
        # braid locked at rest (and other impossible angles)
        (r"^braid_angle = 86\.2", "braid_angle = 0", "chambers.braid_angle", "locked at rest"),
        (r"^braid_angle = 86\.2", "braid_angle = -10", "chambers.braid_angle", "(0, 90]"),
        (r"^braid_angle = 86\.2", "braid_angle = 95", "chambers.braid_angle", "(0, 90]"),
        (r"^pair_half_angle = 20\.3", "pair_half_angle = 60", "chambers.pair_half_angle", "less than 60"),
        # other out-of-range or mistyped values
        (r"^cap_length = 0\.003", "cap_length = 0.03", "module.cap_length", "two caps"),
        (r"^youngs_modulus = 120e3", "youngs_modulus = 0", "module.youngs_modulus", "greater than 0"),
        (r"^youngs_modulus = 120e3", "youngs_modulus = inf", "module.youngs_modulus", "finite"),
        (r"^youngs_modulus = 120e3", 'youngs_modulus = "soft"', "module.youngs_modulus", "valid number"),
        (r"^density = 1070", "density = -1", "module.density", "greater than or equal to 0"),
        (r"^com_offset = 0\.010", "com_offset = 0.040", "tip.com_offset", "beyond tip.length"),
        (r"^mass = 0\.0135", "mass = -0.1", "tip.mass", "greater than or equal to 0"),
        (r"^gravity = .*$", "gravity = [0.0, 9.81]", "environment.gravity", "required"),
        (r"^length = 0\.050", "lenght = 0.050", "module.lenght", "not permitted"),
    ],
)
def test_impossible_config_names_file_and_key(tmp_path, old, new, key, words):
    msg = config_error(variant(tmp_path, old, new))
    assert f"[{key}" in msg, msg
    assert words in msg, msg


def test_error_shows_the_bad_value(tmp_path):
    msg = config_error(variant(tmp_path, r"^outer_radius = 0\.0125", "outer_radius = -0.0125"))
    assert "got -0.0125" in msg


def test_gravity_is_required(tmp_path):
    path = tmp_path / "nogravity.toml"
    path.write_text(BUILTIN.split("[environment]")[0])
    msg = config_error(path)
    assert "[environment] Field required" in msg


def test_plain_rod_without_chambers(tmp_path):
    path = tmp_path / "rod.toml"
    path.write_text(
        "[module]\nlength = 0.1\nouter_radius = 0.001\nyoungs_modulus = 1e9\n"
        "[environment]\ngravity = [0, 0, 0]\n")
    robot = load_robot(path)
    assert robot.chambers is None and robot.base.length == 0 and robot.tip.length == 0


def test_several_errors_are_all_reported(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text(
        "[module]\nlength = -1\nouter_radius = 0\nyoungs_modulus = 1e9\n"
        "[environment]\ngravity = [0, 0, 0]\n")
    msg = config_error(path)
    assert "[module.length]" in msg and "[module.outer_radius]" in msg
    assert len(msg.splitlines()) == 2


@pytest.mark.parametrize("name, close", [("stiff-flp", "stiff-flop"), ("tmtdyn", None)])
def test_mistyped_robot_name_lists_the_builtins(name, close):
    """Issue 16 case 12: a mistyped name said only "file not found"."""
    with pytest.raises(ConfigError) as err:
        load_robot(name)
    msg = str(err.value)
    assert msg.startswith(f"{name}: robot config file not found and no built-in robot of that name")
    assert "built-in robots: stiff-flop, tmtdyn-authors, tmtdyn-stiff-flop" in msg  # robots only
    assert (f"did you mean {close!r}" in msg) == (close is not None)


def test_missing_path_gets_no_builtin_list(tmp_path):
    with pytest.raises(ConfigError) as err:
        load_robot(tmp_path / "robot")
    assert "built-in" not in str(err.value)
