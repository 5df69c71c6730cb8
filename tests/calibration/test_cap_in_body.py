"""The cap beyond the tip sensor in the model's tip body (``palpate calibrate --cap-in-body``)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from palpate.calibration.pipeline import cap_in_tip_body
from palpate.config import load_robot
from palpate.rod import solve


def test_cap_adds_its_mass_and_moves_the_centre_by_the_lever_rule():
    robot = load_robot("stiff-flop")
    t = robot.tip
    cap = SimpleNamespace(mass=0.00375, com=np.array([0.0, 0.0, 0.003]))
    out = cap_in_tip_body(robot, cap)
    assert out.tip.mass == pytest.approx(t.mass + 0.00375)
    want = (t.mass * t.l_com + 0.00375 * (t.sensor_offset + 0.003)) / (t.mass + 0.00375)
    assert out.tip.l_com == pytest.approx(want)
    # the free-hanging base force is the whole weight, now with the cap's (docs/conventions.md)
    fz0 = solve(robot, np.zeros((1, 3)), np.zeros((1, 6))).base_wrench[0, 2]
    fz1 = solve(out, np.zeros((1, 3)), np.zeros((1, 6))).base_wrench[0, 2]
    assert fz1 - fz0 == pytest.approx(0.00375 * 9.81, rel=1e-6)


def test_cap_centre_stays_within_the_tip():
    robot = load_robot("stiff-flop")
    out = cap_in_tip_body(robot, SimpleNamespace(mass=1.0, com=np.array([0.0, 0.0, 1.0])))
    assert out.tip.l_com == pytest.approx(robot.tip.length)
