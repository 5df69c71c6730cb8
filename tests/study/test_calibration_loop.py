"""Calibration closes the loop on the twin (issue 18 items 4 and 5): the calibration coverage
test at a small size, and the map from the reality's parameters to the fit's.

The coverage draw keeps the ``tmtdyn`` preset's systematic effects that the calibration has
parameters for (the 3×3 base-force gain with its run spread, the moment gain, the mount's tilt
and yaw, E and β) on the twin's datasheet sensors, and switches off the rest: the pressure
lines, pressure gains and sync lag (no calibration parameter describes them), the mass beyond
the tip sensor (the model's body lacks it) and the preset's extra noise (under which the gain
stays biased even with the input noise weighed; docs/simulator.md §7.6). What is left the fit
must recover within its standard errors. Seed 101 was fixed before the first run and is not
among the benchmark's draws (1-20).
"""

from __future__ import annotations

import numpy as np
import pytest

from palpate.calibration.setup import vector_from_rotation
from palpate.config import load_robot
from palpate.sim import load_phantom
from palpate.sim.reality import load_reality
from palpate.study.calibration_loop import GROUPS, _rz, check_draw, coverage, gauge_yaw

OFF = {"line_force": (0.0, 0.0, 0.0), "line_force_std": 0.0, "pressure_gain_rel_std": 0.0, "sync_lag_max": 0.0,
       "tip_mass": 0.0, "tip_mass_std": 0.0, "base_noise_std": (0.0,) * 6, "pressure_noise_std": (0.0,) * 3}


def test_gauge_yaw_takes_the_mounts_z_component_out():
    rng = np.random.default_rng(0)
    for _ in range(20):
        v = np.radians([1.0, 1.0, 3.0]) * rng.standard_normal(3)
        from palpate.sim.reality import _rotation

        R = _rotation(*v)
        psi = gauge_yaw(R)
        assert abs(vector_from_rotation(_rz(psi) @ R)[2]) < 1e-12
        assert abs(psi + v[2]) < 0.01  # about minus the yaw for small tilts


@pytest.fixture(scope="module")
def draw():
    robot = load_robot("stiff-flop")
    real = load_reality("tmtdyn").model_copy(update=OFF)
    return check_draw(robot, real, load_phantom("phantom").sensors, 101, errors_in_variables=True)


def test_every_group_is_scored(draw):
    check, out, _ = draw
    assert check.pairs_ok
    have = set(check.names)
    for g, names in GROUPS.items():
        if g.startswith(("tip cap", "base force bias")):
            continue  # no cap shows in free air: the Nano17's mount comes from the pushes instead
        assert have & set(names), g
    assert {"tip_rx", "tip_ry", "tip_rz"} <= have
    assert len(check.names) >= 30 and np.all(np.isfinite(check.z)) and np.all(check.stderr > 0)


def test_coverage_at_two_standard_errors(draw):
    # a perfect estimator puts 95.4 % within 2 se; the target is 90 % (issue 18)
    check, _, _ = draw
    inside, n = coverage([check])["all"]
    assert inside / n >= 0.90, dict(zip(check.names, np.round(check.z, 1)))


def test_without_the_input_noise_the_gain_is_pulled_towards_zero():
    # the same recording, the fit as `palpate calibrate` without --input-noise: the noisy base
    # reading taken as exact shrinks the gain (measured: its diagonal 0.55-0.76 for 0.79-1.17)
    robot = load_robot("stiff-flop")
    real = load_reality("tmtdyn").model_copy(update=OFF)
    check, _, _ = check_draw(robot, real, load_phantom("phantom").sensors, 101)
    z = dict(zip(check.names, check.z, strict=True))
    diag = [z[f"base_gain_{a}{a}"] for a in "xyz"]
    assert all(d < -2.0 for d in diag), diag
    assert coverage([check])["base force gain (9)"][0] <= 4
