"""Robot configuration: the appendage geometry, materials, rigid parts and gravity
(:mod:`.robot`), the set-up tables of a real rig (:mod:`.rig`), and the one strict base of
every config model with the config-file reader (:mod:`.base`)."""

from .base import (
    ConfigError,
    StrictModel,
    builtin_config_path,
    builtin_names,
    builtin_robot_path,
    format_validation,
    read_config_toml,
    validate_config,
)
from .pump import PumpConfig
from .rig import (
    BiasConfig,
    Mat3,
    MountConfig,
    PressureConfig,
    TrackerConfig,
    TrackerRegistration,
    UncalibratedTrackerError,
    Vec3,
    is_rotation,
)
from .robot import (
    MAX_WEIGHT_STRAIN,
    BaseConfig,
    ChambersConfig,
    EnvironmentConfig,
    ModuleConfig,
    NoiseConfig,
    RobotConfig,
    TipConfig,
    chamber_angles,
    check_modulus,
    load_robot,
    robot_from_dict,
)

__all__ = ["ConfigError", "StrictModel", "validate_config", "format_validation", "builtin_names",
           "builtin_config_path", "builtin_robot_path", "read_config_toml", "MountConfig",
           "PressureConfig", "BiasConfig", "TrackerRegistration", "TrackerConfig",
           "UncalibratedTrackerError", "is_rotation", "Vec3", "Mat3", "ModuleConfig",
           "ChambersConfig", "BaseConfig", "TipConfig", "EnvironmentConfig", "NoiseConfig",
           "RobotConfig", "chamber_angles", "robot_from_dict", "load_robot", "check_modulus",
           "MAX_WEIGHT_STRAIN", "PumpConfig"]
