"""Force regulation on a linear spring surface (closed form), and the safety vents.

The spring ``F = k (c_z - h)`` is the model's own tissue, so with ideal sensors the
integral loop must hold ``F = F*``, i.e. the depth ``F*/k`` (docs/control.md §5), while
the contact point follows the lane.
"""

from __future__ import annotations

import numpy as np
import pytest
from controltest_util import SpringPlant, SpringSurface

from palpate.control.controller import ControlFlag, HybridController, Phase
from palpate.control.loop import run_loop
from palpate.control.settings import ControlSettings, Lane, SweepPlan

H, K, F_SET = 0.0935, 500.0, 0.5
DT = 1e-3


def _run(robot, settings=None, force=F_SET, lost=None, max_time=4.0):
    plant = SpringPlant(robot, SpringSurface(H, K))
    if lost is not None:
        lost = lost(plant)
    plan = SweepPlan((Lane((0.0, -0.001), (0.0, 0.001), force),), H)
    ctl = HybridController(robot, plan, settings or ControlSettings(tissue_stiffness=K))
    trace = run_loop(ctl, plant, dt=DT, max_time=max_time, lost=lost)
    return ctl, plant, trace


@pytest.fixture(scope="module")
def swept(robot):
    return _run(robot)


def test_force_held_at_the_setpoint_on_a_spring(swept):
    ctl, plant, tr = swept
    assert ctl.phase == Phase.DONE and not tr.vented
    track = tr.phase == int(Phase.TRACK)
    assert track.sum() > 200
    F = np.asarray(plant.force)[track]
    rms = np.sqrt(np.mean((F - F_SET) ** 2))
    assert rms < 0.01 * F_SET  # ideal sensors, exact tissue model: within 1 %
    depth = np.asarray(plant.contact)[track, 2] - H
    np.testing.assert_allclose(np.mean(depth), F_SET / K, rtol=0.01)  # closed form: δ = F*/k


def test_contact_point_follows_the_lane(swept):
    _, plant, tr = swept
    track = tr.phase == int(Phase.TRACK)
    c = np.asarray(plant.contact)[track]
    err = np.hypot(c[:, 0] - tr.target[track, 0], c[:, 1] - tr.target[track, 1])
    assert np.max(err) < 2e-4  # 0.2 mm on a frictionless spring
    assert c[-1, 1] - c[0, 1] > 1.5e-3  # it did move along the 2 mm lane


def test_lifts_off_and_vents_when_done(swept):
    ctl, plant, tr = swept
    assert plant.force[-1] == 0.0
    np.testing.assert_array_equal(tr.command[-1], np.zeros(3))


def test_watchdog_vents_on_silence_without_samples(robot):
    plan = SweepPlan((Lane((0.0, 0.0), (0.0, 0.001), F_SET),), H)
    ctl = HybridController(robot, plan)
    ctl.start(1.0)
    assert ctl.tick(1.0195) is None
    out = ctl.tick(1.0205)
    assert out is not None and out.flags & ControlFlag.WATCHDOG
    assert ctl.phase == Phase.VENTED
    np.testing.assert_array_equal(out.command, np.full(3, ctl.pump.vent_pressure))
    # a late sample does not un-vent it
    assert ctl.update(1.03, np.zeros(6), np.zeros(3)).phase == Phase.VENTED


def test_lost_packets_in_contact_vent_within_the_watchdog(robot):
    """Samples stop arriving while the probe presses on the spring: vent after 20 ms."""
    first = []

    def lost(plant):  # from 50 samples after the force first passes 90 % of the set-point
        def f(k):
            if not first and plant.force and plant.force[-1] > 0.9 * F_SET:
                first.append(k + 50)
            return bool(first) and k >= first[0]
        return f

    ctl, plant, tr = _run(robot, lost=lost, max_time=2.5)
    k_drop = first[0]
    assert tr.phase[k_drop - 1] in (int(Phase.SETTLE), int(Phase.TRACK))
    assert plant.force[k_drop - 1] > 0.4
    assert tr.vented and ctl.flags_latched & ControlFlag.WATCHDOG
    t_last = tr.t[k_drop - 1]
    v = int(np.argmax(tr.phase == int(Phase.VENTED)))
    assert 0.020 < tr.t[v] - t_last <= 0.020 + DT + 1e-12
    np.testing.assert_array_equal(tr.command[v:], 0.0)
    p = np.asarray(plant.pressure)
    assert np.all(np.diff(p[v + 1:], axis=0) <= 1e-9)  # the pump vents: pressures fall


def test_over_force_vents(robot):
    ctl, _, tr = _run(robot, settings=ControlSettings(tissue_stiffness=K, max_force=0.3),
                      max_time=2.5)
    assert tr.vented and ctl.flags_latched & ControlFlag.OVER_FORCE
    assert np.nanmax(tr.force) <= 0.3 + 0.02
