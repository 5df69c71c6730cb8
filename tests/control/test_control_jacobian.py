"""The controller's Jacobian ∂(c, F_n)/∂p against central differences of the shooting
solution (docs/control.md §3), and its estimate against the estimator's."""

from __future__ import annotations

import numpy as np
import pytest
from controltest_util import SpringSurface

from palpate.control import ContactModel
from palpate.rod import Estimator, solve
from palpate.units import ATM

RTOL = 1e-9  # tight, so the comparison sees the Jacobian, not the integration error


def _equilibrium(robot, law, p, x0=None):
    r = solve(robot, p, contact_law=law, x0=x0, rtol=RTOL, atol=1e-12)
    assert r.converged
    return r


@pytest.mark.parametrize("case", [
    dict(p=(0.30, 0.20, 0.25), h=0.094, k=400.0, mu_s=(0.0, 0.0, 0.0), lever=(0.0, 0.0, 0.0)),
    dict(p=(0.35, 0.10, 0.25), h=0.093, k=800.0, mu_s=(0.0, -0.2, 0.0), lever=(0.0, 0.0, -0.005)),
    dict(p=(0.05, 0.05, 0.05), h=1.0, k=0.0, mu_s=(0.0, 0.0, 0.0), lever=(0.0, 0.0, 0.0)),
])
def test_jacobian_matches_shooting_differences(robot, case):
    p0 = np.array(case["p"]) * ATM
    h = case["h"]  # k = 0: free air, the plane far below
    law = SpringSurface(h, case["k"] if case["k"] > 0 else 1.0, case["mu_s"], case["lever"])
    r0 = _equilibrium(robot, law, p0)
    if case["k"] > 0:
        assert law.depth(r0.contact) > 2e-4  # in contact, so the tissue is in the loop
    m = ContactModel(robot, rtol=RTOL, atol=1e-12)
    st = m.update(p0, r0.base_wrench, case["k"], np.array([0.0, 0.0, 1.0]),
                  np.asarray(case["mu_s"], float), np.asarray(case["lever"], float))
    assert st == 0
    np.testing.assert_allclose(m.contact, r0.contact, atol=1e-9)
    dp = 20.0  # Pa; central differences, O(dp²) truncation
    G_fd = np.empty((4, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = dp
        rp = _equilibrium(robot, law, p0 + e, r0.base_wrench)
        rm = _equilibrium(robot, law, p0 - e, r0.base_wrench)
        cp, cm = rp.contact, rm.contact
        G_fd[:3, j] = (cp - cm) / (2 * dp)
        G_fd[3, j] = case["k"] * (law.depth(cp) - law.depth(cm)) / (2 * dp)
    # each row against its own scale: m/Pa for the position rows, N/Pa for the force row
    for i in range(4):
        scale = np.max(np.abs(G_fd[i])) + 1e-30
        np.testing.assert_allclose(m.G[i], G_fd[i], rtol=0, atol=2e-4 * scale,
                                   err_msg=f"row {i} of dG")
    assert np.max(np.abs(G_fd[:3])) > 1e-8  # the pressures do move the tip


def test_estimate_is_the_estimators(robot):
    """The model's estimate is the estimator's kernel, bit for bit."""
    p = np.array([0.3, 0.1, 0.2]) * ATM
    b = solve(robot, p, tip_wrench=np.array([0.01, -0.02, -0.4, 0, 0, 0])).base_wrench
    m = ContactModel(robot)
    m.update(p, b, 500.0, np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3))
    e = Estimator(robot).update(0.0, p, b)
    assert np.array_equal(m.contact, e.contact)
    assert np.array_equal(m.tip_wrench, e.tip_wrench)
