"""Argument checks of the public entry points, status codes in one place, the frame transforms."""

import warnings
from pathlib import Path

import numpy as np
import pytest

import palpate.rod.state as state
from palpate.estimation import tip_sensor_to_base
from palpate.rod import Estimator, Status, estimate, solve, tip_sensor_reading, tip_wrench_from_sensor
from palpate.rod.frames import (
    rigid_probe_load_from_reading,
    rigid_probe_reading_from_load,
    tip_load_from_sensor_reading,
    tip_sensor_reading_from_load,
)
from palpate.rod.params import L_S, L_T, pack_params

SRC = Path(__file__).resolve().parents[2] / "src" / "palpate"
W_HANG = [0.0, 0.0, 0.36, 0.0, 0.0, 0.0]


# ---------------------------------------------------------------- argument order

def test_estimator_update_with_swapped_arguments_names_the_argument_and_the_order(stiff_flop):
    est = Estimator(stiff_flop)
    with pytest.raises(ValueError) as err:
        est.update(0.0, W_HANG, [0.0, 0.0, 0.0])  # base reading where the pressures go
    msg = str(err.value)
    assert msg.startswith("pressures must have shape (3,); got (6,)")
    assert "Estimator.update(t, pressures, base_wrench)" in msg and "estimate(robot, base_wrench, pressures)" in msg
    # the failed call left no trace: the right order still works at t = 0
    assert est.update(0.0, [0.0, 0.0, 0.0], W_HANG).status == Status.OK


def test_estimator_update_wrong_width_without_a_swap_gets_no_order_hint(stiff_flop):
    with pytest.raises(ValueError) as err:
        Estimator(stiff_flop).update(0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.36, 0.0])
    assert str(err.value) == "base_wrench must have shape (6,); got (4,)"


def test_estimate_with_swapped_arguments_names_the_argument_and_the_order(stiff_flop):
    with pytest.raises(ValueError) as err:
        estimate(stiff_flop, np.zeros((4, 3)), np.tile(W_HANG, (4, 1)))
    msg = str(err.value)
    assert msg.startswith("base_wrench must have shape (N, 6) or (6,); got (4, 3)")
    assert "mind the argument order" in msg


def test_estimate_stream_and_batch_still_agree_after_the_checks(stiff_flop):
    rng = np.random.default_rng(3)
    p = rng.uniform(-0.1, 0.4, (5, 3)) * 101325.0
    w = np.tile(W_HANG, (5, 1)) + rng.normal(0, 0.02, (5, 6))
    batch = estimate(stiff_flop, w, p)
    est = Estimator(stiff_flop)
    for i in range(5):
        one = est.update(float(i), p[i], w[i])
        assert np.array_equal(one.tip_wrench, batch.tip_wrench[i], equal_nan=True)


def test_tip_sensor_reading_names_a_misshapen_argument(stiff_flop):
    with pytest.raises(ValueError, match=r"tip_frame must have shape \(\.\.\., 3, 3\); got \(2, 9\)"):
        tip_sensor_reading(stiff_flop, np.zeros((2, 3)), np.zeros((2, 9)), np.zeros((2, 6)))
    with pytest.raises(ValueError, match=r"tip_wrench must have shape \(\.\.\., 6\); got \(2, 3\)"):
        tip_sensor_reading(stiff_flop, np.zeros((2, 3)), np.tile(np.eye(3), (2, 1, 1)), np.zeros((2, 3)))


@pytest.mark.parametrize("kwargs, name", [
    ({"tol_force": 0.0}, "tol_force"),
    ({"tol_moment": float("nan")}, "tol_moment"),
    ({"max_iter": 0}, "max_iter"),
    ({"max_iter": 2.5}, "max_iter"),
    ({"atol": float("inf")}, "atol"),
    ({"rtol": float("nan")}, "rtol"),
])
def test_solve_settings_are_checked_naming_the_key(stiff_flop, kwargs, name):
    with pytest.raises(ValueError, match=f"^{name} must be"):
        solve(stiff_flop, [0.0, 0.0, 0.0], W_HANG, **kwargs)


# ---------------------------------------------------------------- absurd loads

def test_solve_with_an_absurd_tip_force_fails_with_a_status_and_no_numpy_warning(stiff_flop):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a leaked RuntimeWarning (overflow) fails the test
        res = solve(stiff_flop, [0.0, 0.0, 0.0], [0.0, 0.0, 1e300, 0.0, 0.0, 0.0])
    assert not res.converged
    assert res.status in (Status.NO_STRETCH_ROOT, Status.NOT_CONVERGED)
    assert np.all(np.isnan(res.base_wrench))


# ---------------------------------------------------------------- one source of truth

def test_kernel_status_constants_are_the_status_enum():
    """The kernels' own codes (ST_*) are the enum's values; the shooting-only NOT_CONVERGED
    has none (its aliases went out with the unused ST_* names)."""
    names = [n for n in dir(state) if n.startswith("ST_")]
    assert {"ST_OK", "ST_BAD_INPUT", "ST_NO_STRETCH_ROOT", "ST_STEP_UNDERFLOW", "ST_MAX_STEPS",
            "ST_NON_FINITE"} <= set(names)
    for n in names:
        value = getattr(state, n)
        assert isinstance(value, int) and value == int(Status[n[3:]])


def test_every_compiled_function_goes_through_the_one_jit_decorator():
    offenders = []
    for path in SRC.rglob("*.py"):
        if path.name == "_jit.py":
            continue
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            s = line.strip()
            if s.startswith("@njit") or s.startswith("@jit") or s.startswith("@numba.") or "from numba import" in s:
                offenders.append(f"{path.relative_to(SRC)}:{k}: {s}")
    assert offenders == []


def test_tip_sensor_transform_is_written_once():
    # the imaging's transform is the rod's, bit for bit, on random frames and loads
    rng = np.random.default_rng(7)
    q, _ = np.linalg.qr(rng.standard_normal((20, 3, 3)))
    reading = rng.standard_normal((20, 6))
    P = np.zeros(64)
    P[L_T], P[L_S] = 0.033, 0.0145
    a = tip_sensor_to_base(reading, q, 0.033, 0.0145)
    b = tip_wrench_from_sensor(P, q, reading)
    assert np.array_equal(a, b)


# ---------------------------------------------------------------- frames

def test_tip_sensor_reading_by_hand():
    # R = I, lever L along d3 = z: a pure force F = e1 at c reads tau = (c - o_s) x F = L e3 x e1 = L e2
    L = 0.02
    out = tip_sensor_reading_from_load(np.eye(3), [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], L)
    assert np.allclose(out, [1.0, 0.0, 0.0, 0.0, L, 0.0], rtol=0, atol=1e-15)
    # R = 90 deg about x: d2 = +z and d3 = -y in the base frame; F = e3 (base) = d2, so f = e2
    R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    out = tip_sensor_reading_from_load(R, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], L)
    # arm = L d3 = [0, -L, 0]; arm x e3 = [-L, 0, 0]; R^T [-L, 0, 0] = [-L, 0, 0]; R^T e3 = [0, 1, 0]
    assert np.allclose(out, [0.0, 1.0, 0.0, -L, 0.0, 0.0], rtol=0, atol=1e-15)


def test_frame_transforms_round_trip(stiff_flop):
    rng = np.random.default_rng(11)
    q, _ = np.linalg.qr(rng.standard_normal((30, 3, 3)))
    w = rng.standard_normal((30, 6))
    s = tip_sensor_reading_from_load(q, w, 0.0185)
    assert np.allclose(tip_load_from_sensor_reading(q, s, 0.0185), w, rtol=0, atol=1e-13)
    P = pack_params(stiff_flop)
    sens = tip_sensor_reading(stiff_flop, np.zeros((30, 3)), q, w)
    assert np.array_equal(sens, tip_sensor_reading_from_load(q, w, P[L_T] - P[L_S]))
    assert np.allclose(tip_wrench_from_sensor(stiff_flop, q, sens), w, rtol=0, atol=1e-13)
    r = rigid_probe_reading_from_load(w, 0.02)
    assert np.allclose(rigid_probe_load_from_reading(r, 0.02), w, rtol=0, atol=1e-14)
    # the rigid probe is the tip sensor with the base axes
    eye = np.broadcast_to(np.eye(3), (30, 3, 3))
    assert np.allclose(r, tip_sensor_reading_from_load(eye, w, 0.02), rtol=0, atol=1e-15)
