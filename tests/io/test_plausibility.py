"""Pressure-unit plausibility: a file read in the wrong unit is flagged, with the reason."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palpate.io import PressureUnitWarning, check_pressure_units
from palpate.io.plausibility import warn_pressure_units
from palpate.units import ATM


def test_atm_read_as_pa_is_flagged():
    p = np.array([[0.25, 0.42, 0.5], [0.1, 0.5, 0.7]])  # the paper's pressures [atm]
    notes = check_pressure_units(p, ["ok", "ok"], unit="Pa", source="run.csv")
    assert len(notes) == 1
    assert "run.csv" in notes[0] and "below 10 Pa" in notes[0] and "0.7 Pa" in notes[0]


def test_pa_read_as_atm_is_flagged_by_the_ballooning_rows():
    p = np.array([[0.25, 0.42, 0.5]]) * ATM * ATM  # Pa values multiplied by 101325 again
    names = ["no_stretch_root"] * 3 + ["ok"]
    notes = check_pressure_units(np.repeat(p, 4, axis=0), names, unit="atm")
    assert len(notes) == 1 and "3 of 4 rows came back no_stretch_root" in notes[0]
    assert "read as atm" in notes[0]


@pytest.mark.parametrize("p, names", [
    (np.array([[0.25, 0.42, 0.5]]) * ATM, ["ok"]),            # right unit
    (np.zeros((3, 3)), ["ok"] * 3),                           # unpressurised: nothing to say
    (np.array([[0.5, 0.5, 0.5]]) * ATM, ["ok", "no_stretch_root", "ok"]),  # a few failures
])
def test_plausible_runs_are_quiet(p, names):
    assert check_pressure_units(p, names) == []


def test_warns_with_its_own_category():
    with pytest.warns(PressureUnitWarning, match="below 10 Pa"):
        warn_pressure_units(np.full((2, 3), 0.5))


# --- against the robot's own working range (issue 16 cases 2, 4, 7) ----------------------

from palpate.config import ConfigError, builtin_robot_path, load_robot  # noqa: E402
from palpate.io.plausibility import check_base_wrench, working_range  # noqa: E402

ROBOT = load_robot("stiff-flop")
PAPER_P = np.array([[0.25, 0.42, 0.5], [0.1, 0.5, 0.7]]) * ATM  # the paper's pressures [Pa]


def test_working_range_of_the_stiff_flop_module():
    """E·A_m / (6 A_p) by hand from configs/stiff-flop.toml (docs/model.md §3–§4)."""
    a_m = np.pi * (0.0125**2 - 0.0045**2) - 6 * np.pi * 0.0025**2
    rng = working_range(ROBOT)
    assert rng.max_force == pytest.approx(120e3 * a_m)
    assert rng.stiffness_pressure == pytest.approx(120e3 * a_m / (6 * np.pi * 0.0025**2))
    assert rng.acting_pressure == pytest.approx(0.01 * rng.stiffness_pressure)


def test_kpa_read_as_pa_is_flagged_against_the_robot():
    """Case 2: kPa values (25-71) read as Pa passed the fixed 10 Pa floor."""
    as_kpa = PAPER_P / 1e3
    assert check_pressure_units(as_kpa, unit="Pa") == []  # the floor alone misses it
    notes = check_pressure_units(as_kpa, unit="Pa", source="run.csv", robot=ROBOT)
    assert len(notes) == 1 and notes[0].startswith("run.csv: every pressure is below 3.15e+03 Pa")
    assert "kPa" in notes[0] and "largest 70.9 Pa" in notes[0]
    assert check_pressure_units(PAPER_P, ["ok", "ok"], robot=ROBOT) == []  # the right unit


def test_ballooning_at_plausible_pressures_does_not_blame_the_unit():
    """Case 4: with the pressures in range, no_stretch_root points at the config or readings."""
    notes = check_pressure_units(PAPER_P, ["no_stretch_root"] * 2, robot=ROBOT)
    assert len(notes) == 1 and "not a pressure unit" in notes[0] and "modulus" in notes[0]
    notes = check_pressure_units(PAPER_P * ATM, ["no_stretch_root"] * 2, unit="atm", robot=ROBOT)
    assert len(notes) == 1 and "check its pressure unit" in notes[0]


def test_a_huge_base_reading_is_named_with_row_and_column():
    """Case 7: base_fz = 1e6 came back no_stretch_root without a word."""
    w = np.tile([0.0, 0.0, 0.45, 0.002, 0.0, 0.0], (5, 1))
    assert check_base_wrench(w, ROBOT) == []
    w[3, 2] = 1e6
    w[4, 4] = -50.0
    notes = check_base_wrench(w, ROBOT, source="run.csv", rows=np.arange(1, 6), lines=np.arange(2, 7))
    assert len(notes) == 1
    assert notes[0].startswith("run.csv: line 5 (data row 4), column 'base_fz': 1e+06 N is beyond any force")
    assert "2 rows hold such readings" in notes[0]


def test_a_modulus_in_kpa_written_as_pa_is_refused(tmp_path):
    """Case 4: youngs_modulus = 120 was accepted; every row came back no_stretch_root."""
    text = builtin_robot_path().read_text().replace("youngs_modulus = 120e3", "youngs_modulus = 120")
    (tmp_path / "soft.toml").write_text(text)
    with pytest.raises(ConfigError, match=r"soft\.toml: \[module\.youngs_modulus\] 120 Pa is implausibly soft"):
        load_robot(tmp_path / "soft.toml")
    (tmp_path / "ok.toml").write_text(text.replace("youngs_modulus = 120", "youngs_modulus = 20e3"))
    assert load_robot(tmp_path / "ok.toml").module.youngs_modulus == 20e3  # a soft silicone is fine


@pytest.mark.parametrize("name", ["stiff-flop", "tmtdyn-authors", "tmtdyn-stiff-flop"])
def test_shipped_robots_are_plausible(name):
    load_robot(name)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**16), cuts=st.lists(st.integers(0, 400), max_size=5),
       scale=st.sampled_from([1.0, 1e-4, 1e4]))
def test_tallies_added_block_by_block_give_the_whole_runs_notes(seed, cuts, scale):
    """Notes made from tallies of blocks, added up, are the notes of the whole array."""
    from palpate.config import load_robot
    from palpate.io.plausibility import (
        PressureTally,
        WrenchTally,
        base_wrench_notes,
        check_base_wrench,
        check_pressure_units,
        pressure_notes,
        tally_base_wrench,
        tally_pressures,
    )

    robot = load_robot("stiff-flop")
    rng = np.random.default_rng(seed)
    n = 400
    p = rng.uniform(0, 5e4, (n, 3)) * scale
    p[rng.random(n) < 0.05, 1] = np.nan
    w = rng.normal(0, 1, (n, 6)) * np.where(rng.random((n, 6)) < 0.01, 1e5, 1.0)
    names = np.where(rng.random(n) < rng.random(), "no_stretch_root", "ok")
    rows = np.arange(1, n + 1)
    edges = [0, *sorted(cuts), n]
    pt, wt = PressureTally(), WrenchTally()
    for lo, hi in zip(edges[:-1], edges[1:]):
        pt = pt + tally_pressures(p[lo:hi], no_root=int(np.count_nonzero(names[lo:hi] == "no_stretch_root")))
        wt = wt + tally_base_wrench(w[lo:hi], robot, rows=rows[lo:hi], lines=rows[lo:hi] + 1)
    assert pressure_notes(pt, source="f", robot=robot) == check_pressure_units(p, names, source="f", robot=robot)
    assert base_wrench_notes(wt, robot, source="f") == check_base_wrench(w, robot, source="f", rows=rows,
                                                                          lines=rows + 1)
