"""``solve`` on one case returns scalars (no sample axis); on N cases, arrays (issue 16)."""

import numpy as np
import pytest

import palpate
from palpate.rod import Status, solve

P = np.array([[20e3, 0.0, 0.0], [0.0, 10e3, 0.0]])
T = np.array([[0.0, 0.0, -0.2, 0.0, 0.0, 0.0], [0.05, 0.0, -0.1, 0.0, 0.0, 0.0]])


def test_one_case_gives_scalars_and_the_batch_row(stiff_flop):
    batch = solve(stiff_flop, P, T, warm_start=False)
    assert batch.converged.shape == (2,) and batch.base_wrench.shape == (2, 6)
    for i in range(2):
        one = solve(stiff_flop, P[i], T[i])
        assert type(one.converged) is bool and one.converged
        assert type(one.residual) is float and type(one.iterations) is int
        assert type(one.homotopy) is bool and isinstance(one.status, Status) and one.status == Status.OK
        assert one.base_wrench.shape == (6,) and one.contact.shape == (3,)
        assert one.tip_frame.shape == (3, 3) and one.tip_wrench.shape == (6,)
        assert one.residual_wrench.shape == (6,)
        # the same numbers as the batch's row (both cold: the batch does not warm start)
        np.testing.assert_array_equal(one.base_wrench, batch.base_wrench[i])
        np.testing.assert_array_equal(one.contact, batch.case(i).contact)
        assert batch.case(i).converged is True


def test_public_solve_one_case_and_a_contact_law(stiff_flop):
    h, k = 0.089, 300.0

    def law(c, R):
        d = max(c[2] - h, 0.0)
        return np.array([0.0, 0.0, -k * d, 0.0, 0.0, 0.0])

    one = palpate.solve(stiff_flop, [0.0, 0.0, 0.0], contact_law=law)
    assert one.converged is True and one.contact.shape == (3,)
    # an (1, 3) input is a batch of one: arrays, as given
    many = palpate.solve(stiff_flop, np.zeros((1, 3)), contact_law=law)
    assert many.converged.shape == (1,) and many.contact.shape == (1, 3)
    np.testing.assert_array_equal(many.contact[0], one.contact)


def test_one_pressure_with_many_loads_is_a_batch(stiff_flop):
    res = solve(stiff_flop, P[0], T)
    assert res.converged.shape == (2,) and res.base_wrench.shape == (2, 6)


def test_a_failed_single_case_is_false_not_an_array(stiff_flop):
    res = solve(stiff_flop, [np.nan, 0.0, 0.0], np.zeros(6))
    assert res.converged is False and res.status == Status.BAD_INPUT
    assert np.isnan(res.base_wrench).all() and res.base_wrench.shape == (6,)
    with pytest.raises(ValueError, match="single-case"):
        res.case(0)
