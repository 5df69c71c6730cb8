"""One strict base for every config: unknown keys, inf and nan are errors that name the key."""

import re

import pytest
from pydantic import BaseModel

from palpate.config import ConfigError, StrictModel, load_robot, robot_from_dict
from palpate.imaging.settings import ImagingSettings, ImagingSettingsError, settings_from_mapping
from palpate.sim import phantom as phantom_module


def _models(module):
    return [v for v in vars(module).values()
            if isinstance(v, type) and issubclass(v, BaseModel) and v.__module__ == module.__name__]


def test_every_config_model_derives_from_the_one_strict_base():
    import palpate.config as robot_module

    models = _models(robot_module) + _models(phantom_module) + [ImagingSettings]
    assert len(models) > 10
    for m in models:
        assert issubclass(m, StrictModel), m.__name__
        cfg = m.model_config
        assert cfg["extra"] == "forbid" and cfg["frozen"] and cfg["allow_inf_nan"] is False, m.__name__


@pytest.mark.parametrize("key, value", [("stiffness.min_indentation", float("inf")),
                                        ("stiffness.surface_exponent", float("nan")),
                                        ("smoothing.windwo", 3), ("smoothing_windwo", 3)])
def test_imaging_settings_refuse_inf_nan_and_unknown_keys_naming_the_key(key, value):
    group, _, field = key.rpartition(".")
    data = {group: {field: value}} if group else {field: value}
    with pytest.raises(ImagingSettingsError, match=rf"^cli: \[{re.escape(key)}\] "):
        settings_from_mapping(data, "cli")


def test_robot_refuses_inf_naming_the_key():
    d = load_robot().model_dump()
    d["module"]["youngs_modulus"] = float("inf")
    with pytest.raises(ConfigError, match=r"^r.toml: \[module.youngs_modulus\] Input should be a finite number"):
        robot_from_dict(d, "r.toml")
