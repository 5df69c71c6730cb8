"""The contact law's compiled form (sim/contact_c.py) in the shooting solver.

``solve(contact_law=bound)`` runs its Newton loop compiled, calling the law through its C
address (``BoundContactLaw.c_law``); a plain Python callable around the same law runs the
Python loop. Both must take the same decisions and reach the same equilibrium to roundoff,
far inside the solver's tolerance (1e-10 N), on the hard cases of the twin: the sphere on
the embedded nut's edge (the inner solve of the nut), Coulomb friction against the slide
and the tip's own velocity. The nut's warm start (``at(nut_guess=)``) changes the law by
roundoff only. And a short run of the twin over the nut gives the same columns both ways.
"""

from __future__ import annotations

import numpy as np
import pytest
from simtest_util import modified

from palpate.rod import solve
from palpate.sim import ContactLaw
from palpate.sim.contact import BoundContactLaw
from palpate.sim.contact_kernel import _UG
from palpate.sim.runs import RunSpec, simulate_continuum_run
from palpate.units import ATM

P_III = np.array([-0.1, 0.0, 0.05]) * ATM  # scenario III*, docs/model.md §10


def _python(bound):
    return lambda c, R: bound(c, R)


@pytest.fixture(scope="module")
def nut_laws(robot, phantom):
    """Consecutive samples of a slide over the nut's edge, friction and tip velocity on."""
    ph = modified(phantom, contact__tip_velocity=True)
    law = ContactLaw.from_phantom(ph, robot.tip.sphere_radius)
    assert ph.nodule.model == "embedded" and ph.contact.friction > 0
    su = ph.setup
    dt = 1.0 / su.sample_rate
    x = solve(robot, P_III, contact_law=law.at(slider_y=0.095)).base_wrench
    out, c_prev = [], None
    for k in range(12):
        b = law.at(slider_y=0.095 + su.slider_speed * k * dt, previous_contact=c_prev,
                   dt=dt if c_prev is not None else 0.0)
        r = solve(robot, P_III, contact_law=b, x0=x)
        assert r.converged
        out.append((b, x))
        x, c_prev = r.base_wrench, r.contact
    return out


def test_nut_and_friction_compiled_matches_python(robot, nut_laws):
    on_nut = 0
    for b, x0 in nut_laws:
        a = solve(robot, P_III, contact_law=b, x0=x0)
        p = solve(robot, P_III, contact_law=_python(b), x0=x0)
        assert a.converged and p.converged
        assert a.iterations == p.iterations and a.homotopy == p.homotopy
        assert np.abs(a.base_wrench - p.base_wrench).max() < 1e-12
        assert np.abs(a.contact - p.contact).max() < 1e-13
        assert np.abs(a.tip_wrench - p.tip_wrench).max() < 1e-12
        ev = b.evaluate(a.contact, a.tip_frame)
        on_nut += ev.nodule_weight > 0.01 and np.abs(ev.nodule_displacement).max() > 1e-6
        # the equilibrium carries the law's load (the residual the solver drove to 1e-10 N)
        assert np.abs(a.tip_wrench - ev.wrench).max() < 1e-9
    assert on_nut >= 3  # the cases exercise the nut's inner solve


def test_nut_warm_start_changes_roundoff_only(robot, phantom, nut_laws):
    law = ContactLaw.from_phantom(phantom, robot.tip.sphere_radius)
    for b, x0 in nut_laws[::3]:
        r = solve(robot, P_III, contact_law=b, x0=x0)
        ev = b.evaluate(r.contact, r.tip_frame)
        warm = BoundContactLaw(b.P.copy(), b.bumps)
        warm.P[_UG:_UG + 3] = ev.nodule_displacement * 1.3  # a start near, not at, the answer
        ew = warm.evaluate(r.contact, r.tip_frame)
        assert np.abs(ew.wrench - ev.wrench).max() < 1e-12
        assert np.abs(ew.nodule_displacement - ev.nodule_displacement).max() < 1e-15
        assert law.at(nut_guess=ev.nodule_displacement).P[_UG:_UG + 3].tolist() == ev.nodule_displacement.tolist()


def test_twin_run_same_both_ways(robot, phantom, monkeypatch):
    ph = modified(phantom, setup__duration=2.0)
    spec = RunSpec("III-r1-x0.csv", "III", 1, "continuum", ph.nodule.centre[0], (3, 1, 0))
    a = simulate_continuum_run(robot, ph, spec, seed=5)
    monkeypatch.setattr(BoundContactLaw, "c_law", property(lambda self: None))
    b = simulate_continuum_run(robot, ph, spec, seed=5)
    assert a.info["contact_samples"] > 20
    for name, col in a.columns.items():
        ref = b.columns[name]
        assert np.array_equal(np.isnan(col), np.isnan(ref)), name
        ok = ~np.isnan(col)
        scale = max(1.0, float(np.abs(ref[ok]).max())) if ok.any() else 1.0
        assert np.abs(col[ok] - ref[ok]).max() <= 1e-10 * scale, name
