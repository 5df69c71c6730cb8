"""The pump model of config/pump.py: first-order lag (exact), rate limit, pressure limits."""

import math

import numpy as np
import pytest

from palpate.config import ConfigError, PumpConfig, robot_from_dict, validate_config


def test_lag_is_exact_first_order():
    pump = PumpConfig(time_constant=0.05, max_rate=1e9)
    p = np.zeros(3)
    for _ in range(50):  # 50 steps of 1 ms = one time constant
        p = pump.step(p, [1000.0, 2000.0, 0.0], 1e-3)
    np.testing.assert_allclose(p, np.array([1000.0, 2000.0, 0.0]) * (1 - math.exp(-1)), rtol=1e-12)


def test_rate_limit_and_pressure_limits():
    pump = PumpConfig(time_constant=0.01, max_rate=2e5, min_pressure=0.0, max_pressure=9e4)
    p = pump.step(np.zeros(3), [1e6, -1e6, 5e4], 1e-3)
    assert p[0] == pytest.approx(200.0)      # 2e5 Pa/s for 1 ms, not the lag's jump
    assert p[1] == 0.0                       # never below min_pressure
    for _ in range(2000):
        p = pump.step(p, [1e6, -1e6, 5e4], 1e-3)
    np.testing.assert_allclose(p, [9e4, 0.0, 5e4], atol=1e-6)  # settles at the clipped command


def test_refuses_nan_commands_and_bad_limits():
    with pytest.raises(ValueError, match="not finite"):
        PumpConfig().step(np.zeros(3), [np.nan, 0, 0], 1e-3)
    with pytest.raises(ConfigError, match="max_pressure"):
        validate_config(PumpConfig, {"min_pressure": 1e4, "max_pressure": 1e3}, "pump.toml")
    with pytest.raises(ConfigError, match="vent_pressure"):
        validate_config(PumpConfig, {"vent_pressure": 2e5}, "pump.toml")


def test_robot_pump_table_is_strict():
    from palpate.config import load_robot

    d = load_robot("stiff-flop").model_dump(mode="json", exclude_none=True)
    d["pump"] = {"time_constant": 0.1, "max_rate": 1e5, "max_pressure": 8e4}
    assert robot_from_dict(d).pump.time_constant == 0.1
    d["pump"]["tau"] = 1.0
    with pytest.raises(ConfigError, match="pump"):
        robot_from_dict(d, "robot.toml")
