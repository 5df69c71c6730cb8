"""Axial stretch under pressure, and the failure statuses of a section that has failed.

The reference stretch is the docs/model.md §4 equation written out in rod_reference.Section
and solved by scipy brentq after an independent walk-out from lambda = 1.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rod_reference import ATM
from rod_reference import merge as _merge

from palpate.rod import EstimationError, ShootingError, Status, estimate, solve

ZERO_G = {"environment": {"gravity": [0.0, 0.0, 0.0]}}
NO_BRAID = {"environment": {"gravity": [0.0, 0.0, 0.0]}, "chambers": {"braid_angle": None}}
TIGHT = dict(rtol=1e-12, atol=1e-15)


def straight_length(sec, p_pair, f_axial):
    """Sensor origin → contact point of the straight module with equal pressure p in every
    chamber (no bending moment: sum_i r_i x e3 = 0) and axial force f (n = f e3, zero gravity).

    Caps: no chambers, lambda_c from (lam-1) E* a_m = f. Chambered section: S = 6 p.
    Length = l_b + 2 l_c lambda_c + (l_m - 2 l_c) lambda + l_t (docs/model.md §4, §5, §7).
    """
    lam_c = sec.stretch(f_axial, 0.0, chambered=False)
    lam = sec.stretch(f_axial, 6.0 * p_pair, chambered=True)
    assert lam is not None and lam_c is not None
    return sec.l_b + 2 * sec.l_c * lam_c + (sec.l_m - 2 * sec.l_c) * lam + sec.l_t, lam, lam_c


@pytest.mark.parametrize("variant", ["braid", "no braid"])
@pytest.mark.parametrize("p_atm", [-0.1, 0.1, 0.3, 0.5])
@pytest.mark.parametrize("f_axial", [0.0, 0.4, -0.3])
def test_axial_stretch_matches_independent_lambda(stiff_flop_dict, stiff_flop_variant, section,
                                                  variant, p_atm, f_axial):
    """STIFF-FLOP, zero gravity, equal pressures, pure axial tip force: the module stays
    straight and its length is 2 l_c lambda_c + (l_m - 2 l_c) lambda (docs/model.md §4)."""
    over = ZERO_G if variant == "braid" else NO_BRAID
    robot = stiff_flop_variant(over)
    sec = section(_merge(stiff_flop_dict, over))
    p = p_atm * ATM
    L, lam, lam_c = straight_length(sec, p, f_axial)
    # physically sensible: suction shortens, pressure lengthens (S dominates f here)
    assert (lam - 1) * p_atm > 0
    # tip load (0, 0, f) with no gravity: base reading (0, 0, f, 0, 0, 0)
    res = estimate(robot, [0, 0, f_axial, 0, 0, 0], [p, p, p], **TIGHT)
    assert res.status[0] == Status.OK
    np.testing.assert_allclose(res.contact[0, :2], 0.0, atol=1e-15)
    assert abs(res.contact[0, 2] - L) <= 1e-11, (res.contact[0, 2], L, lam)
    np.testing.assert_allclose(res.tip_frame[0], np.eye(3), atol=1e-13)
    np.testing.assert_allclose(res.tip_wrench[0], [0, 0, f_axial, 0, 0, 0], atol=1e-12)


def test_braid_and_no_braid_stretch_differ(stiff_flop_dict, section):
    """The braid rule matters: at 0.3 atm the braided module stretches more (lambda 1.129
    vs 1.107) than one whose chambers follow the hyperelastic rule (a_p shrinking as
    1/lambda; docs/model.md §4), so test (d) tells the two rules apart."""
    b = section(_merge(stiff_flop_dict, ZERO_G)).stretch(0.0, 6 * 0.3 * ATM)
    nb = section(_merge(stiff_flop_dict, NO_BRAID)).stretch(0.0, 6 * 0.3 * ATM)
    assert abs(b - nb) > 1e-3


# ---------------------------------------------------------------------------------------
# Failure statuses
# ---------------------------------------------------------------------------------------


def critical_equal_pressure(sec, N3=0.0):
    """Largest equal pair pressure p with a stretch root at axial tension N3: H_max(6p) = N3."""
    from scipy.optimize import brentq

    return brentq(lambda p: sec.H_max(6 * p) - N3, 0.0, 2 * ATM, xtol=1e-6)


def test_ballooning_is_no_stretch_root_for_that_sample_only(stiff_flop_dict, stiff_flop_variant, section):
    """Zero gravity, zero base reading → n = 0, (R^T n)_3 = 0 everywhere. Above the critical
    equal pressure (computed independently, ~0.57 atm) docs/model.md §4 has no root: that sample
    is NO_STRETCH_ROOT, its outputs NaN, and the others of the batch are exactly what they
    are alone."""
    sec = section(_merge(stiff_flop_dict, ZERO_G))
    p_crit = critical_equal_pressure(sec)
    assert 0.4 * ATM < p_crit < 0.8 * ATM
    assert sec.stretch(0.0, 6 * 1.02 * p_crit) is None
    assert sec.stretch(0.0, 6 * 0.98 * p_crit) is not None
    robot = stiff_flop_variant(ZERO_G)
    Pr = np.array([[0.1, 0.2, 0.0], [1.02, 1.02, 1.02], [0.98, 0.98, 0.98], [0.0, 0.3, 0.1]]) * p_crit
    W = np.array([[0.01, 0, 0.1, 0, 0.001, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0],
                  [0, -0.02, 0.05, 0.0005, 0, 0]])
    res = estimate(robot, W, Pr)
    assert list(res.status) == [Status.OK, Status.NO_STRETCH_ROOT, Status.OK, Status.OK]
    assert np.all(np.isnan(res.contact[1])) and np.all(np.isnan(res.tip_wrench[1]))
    for i in (0, 2, 3):
        alone = estimate(robot, W[i], Pr[i])
        assert np.array_equal(alone.contact[0], res.contact[i])
        assert np.array_equal(alone.tip_wrench[0], res.tip_wrench[i])


def test_ballooning_with_gravity_in_stiff_flop(stiff_flop):
    """The shipped config, hanging under its own weight, at 0.7 atm in every pair (the top of
    the working range): the section balloons (H_max(6·0.7 atm) < 0 < tension)."""
    res = estimate(stiff_flop, np.array([[0, 0, stiff_flop.total_mass * 9.81, 0, 0, 0]] * 2),
                   np.array([[0.7, 0.7, 0.7], [0.2, 0.2, 0.2]]) * ATM)
    assert list(res.status) == [Status.NO_STRETCH_ROOT, Status.OK]


@pytest.mark.parametrize("where", ["pressure", "wrench"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_bad_input(stiff_flop, where, bad):
    W = np.array([[0, 0, 0.36, 0, 0, 0]] * 3)
    Pr = np.zeros((3, 3))
    if where == "pressure":
        Pr[1, 2] = bad
    else:
        W[1, 4] = bad
    res = estimate(stiff_flop, W, Pr)
    assert list(res.status) == [Status.OK, Status.BAD_INPUT, Status.OK]
    assert np.all(np.isnan(res.contact[1]))
    assert np.array_equal(res.contact[0], res.contact[2])


def test_solve_non_finite_input_is_bad_input(stiff_flop):
    res = solve(stiff_flop, np.array([[0, 0, 0], [math.nan, 0, 0], [0, 0, 0]]),
                np.array([[0, 0.1, 0, 0, 0, 0], [0, 0.1, 0, 0, 0, 0], [0, 0, math.inf, 0, 0, 0]]))
    assert list(res.status) == [Status.OK, Status.BAD_INPUT, Status.BAD_INPUT]
    assert list(res.converged) == [True, False, False]


def test_throw_raises(stiff_flop):
    W = np.array([[0, 0, 0.36, 0, 0, 0], [0, 0, math.nan, 0, 0, 0]])
    with pytest.raises(EstimationError, match="bad_input"):
        estimate(stiff_flop, W, np.zeros((2, 3)), throw=True)
    with pytest.raises(EstimationError, match="no_stretch_root"):
        estimate(stiff_flop, W[:1], [0.7 * ATM] * 3, throw=True)
    estimate(stiff_flop, W[:1], np.zeros(3), throw=True)  # a good batch does not raise
    with pytest.raises(ShootingError):
        solve(stiff_flop, [math.nan, 0, 0], [0, 0, 0, 0, 0, 0], throw=True)
    with pytest.raises(ShootingError):
        solve(stiff_flop, [0.7 * ATM] * 3, [0, 0, 0, 0, 0, 0], throw=True)


def test_solve_reports_ballooning_as_no_stretch_root(stiff_flop_dict, stiff_flop_variant, section):
    """Zero gravity and zero tip load: any solution has n = 0, hence (R^T n)_3 = 0 at every s,
    and above the critical pressure docs/model.md §4 has no root there. So no solution exists and
    the cause is the section, which Status.NO_STRETCH_ROOT names ("the section failed")."""
    sec = section(_merge(stiff_flop_dict, ZERO_G))
    p = 1.05 * critical_equal_pressure(sec)
    assert sec.stretch(0.0, 6 * p) is None
    res = solve(stiff_flop_variant(ZERO_G), [p, p, p], np.zeros(6))
    assert not res.converged
    assert res.status == Status.NO_STRETCH_ROOT, Status.describe(res.status)
