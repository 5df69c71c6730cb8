"""Study configuration (``study.toml``): the ranges random phantoms are drawn from, and
the size of each phantom's probing experiment.

Every model is frozen and validated when it is built; every error names the file
(when there is one) and the key, like the robot and phantom configs. SI units (m, Pa),
angles in degrees.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..config import StrictModel, builtin_config_path, read_config_toml, validate_config

__all__ = [
    "NUTS",
    "NutSize",
    "NoduleRanges",
    "AreaConfig",
    "TissueRanges",
    "HumpRanges",
    "ExperimentSize",
    "StudyConfig",
    "load_study_config",
]

Range = tuple[float, float]


class NutSize(BaseModel):
    """A hexagon nut, ISO 4032 (style 1) dimensions [m].

    ``across_flats`` = s (nominal), ``across_corners`` = e (minimum, the chamfered
    corners), ``thickness`` = m (maximum).
    """

    model_config = ConfigDict(frozen=True)
    across_flats: float
    across_corners: float
    thickness: float


#: ISO 4032:2012, Hexagon regular nuts (style 1), Table 1: s, e_min, m_max. The paper's
#: phantom holds an M8 nut (~14.4 mm across the corners, ~7.2 mm thick).
NUTS: dict[str, NutSize] = {
    "M6": NutSize(across_flats=0.010, across_corners=0.01105, thickness=0.0052),
    "M8": NutSize(across_flats=0.013, across_corners=0.01438, thickness=0.0068),
    "M10": NutSize(across_flats=0.016, across_corners=0.01777, thickness=0.0084),
}




def _check_range(key: str, r: Range, lo: float | None = None) -> None:
    if not r[0] <= r[1]:
        raise ValueError(f"{key}: the lower end {r[0]} exceeds the upper end {r[1]}")
    if lo is not None and r[0] < lo:
        raise ValueError(f"{key}: {r[0]} is below {lo}")


class NoduleRanges(StrictModel):
    """``[nodule]``: is there a nut, how deep, which size, how rotated."""

    rate: float = Field(0.5, ge=0, le=1, description="probability that a phantom has a nodule")
    depth: Range = Field((0.001, 0.004), description="[m] top face below the surface, uniform")
    sizes: tuple[str, ...] = Field(("M6", "M8", "M10"), description="nut sizes, drawn uniformly")
    rotation: Range = Field((0.0, 60.0), description="[deg] about z, uniform (a hexagon repeats at 60)")

    @model_validator(mode="after")
    def _check(self) -> NoduleRanges:
        _check_range("depth", self.depth)
        if not self.depth[0] > 0:
            raise ValueError(f"depth: must be positive, got {self.depth[0]} m")
        _check_range("rotation", self.rotation)
        if not self.sizes:
            raise ValueError("sizes: give at least one nut size")
        bad = [s for s in self.sizes if s not in NUTS]
        if bad:
            raise ValueError(f"sizes: unknown nut size(s) {', '.join(map(repr, bad))}; "
                             f"known: {', '.join(NUTS)}")
        return self


class AreaConfig(StrictModel):
    """``[area]``: the probed area; nodule and hump centres are uniform over it (x_t, y_t) [m]."""

    x: Range = (-0.004, 0.004)
    y: Range = (0.090, 0.110)

    @model_validator(mode="after")
    def _check(self) -> AreaConfig:
        _check_range("x", self.x)
        _check_range("y", self.y)
        return self


class TissueRanges(StrictModel):
    """``[tissue]``: Young's modulus = the phantom's times U(1 - r, 1 + r)."""

    modulus_rel: float = Field(0.2, ge=0, lt=1, description="relative half-range r")


class HumpRanges(StrictModel):
    """``[hump]``: a Gaussian surface hump (like the paper's ~0.4 mm one), or none."""

    rate: float = Field(0.5, ge=0, le=1, description="probability that a phantom has a hump")
    height: Range = Field((0.0002, 0.0005), description="[m], uniform")
    width: Range = Field((0.003, 0.005), description="[m] standard deviation, uniform")

    @model_validator(mode="after")
    def _check(self) -> HumpRanges:
        _check_range("height", self.height, 0.0)
        _check_range("width", self.width)
        if not self.width[0] > 0:
            raise ValueError(f"width: must be positive, got {self.width[0]} m")
        return self


class ExperimentSize(StrictModel):
    """``[experiment]``: the probing experiment run on every phantom (the default size).

    ``subsets`` are the scenario subsets each phantom is imaged with (from the same
    simulated runs); the full ``scenarios`` set is always imaged and is the headline.
    """

    scenarios: tuple[str, ...] = ("I", "II", "III")
    repeats: int = Field(2, ge=1)
    passes: int = Field(3, ge=1)
    duration: float = Field(12.0, gt=0, description="[s] per run (phantom setup.duration)")
    subsets: tuple[tuple[str, ...], ...] = (("I", "II"),)
    match_radius: float = Field(0.005, gt=0, description="[m] a detection farther from the "
                                "true centre than this is not a find")
    noise: bool = True
    second_look: int = Field(2, ge=0, le=2, description="extra passes through the best "
                             "candidate after the survey when it is undecided (0 = none)")
    null_twins: bool = Field(False, description="also image each nut phantom's null twin "
                             "(same draw and noise seed, nut off) and report the paired signal")
    null_only: bool = Field(False, description="image every phantom with its nut off: a "
                            "null-phantom calibration set for the detection threshold")

    @model_validator(mode="after")
    def _check(self) -> ExperimentSize:
        if not self.scenarios:
            raise ValueError("scenarios: give at least one scenario")
        if len(set(self.scenarios)) != len(self.scenarios):
            raise ValueError(f"scenarios: repeated names in {list(self.scenarios)}")
        for k, sub in enumerate(self.subsets):
            if not sub:
                raise ValueError(f"subsets: entry {k} is empty")
        return self


class StudyConfig(StrictModel):
    """The whole study configuration. Build it with :func:`load_study_config`."""

    phantom: str = Field("phantom", description="base phantom config (path or built-in name)")
    robot: str = Field("stiff-flop", description="robot config (path or built-in name)")
    nodule: NoduleRanges = NoduleRanges()
    area: AreaConfig = AreaConfig()
    tissue: TissueRanges = TissueRanges()
    hump: HumpRanges = HumpRanges()
    experiment: ExperimentSize = ExperimentSize()

    def subset_names(self) -> list[tuple[str, tuple[str, ...]]]:
        """(name, scenarios) of every imaged subset; the full set first. Names join with '+'."""
        full = tuple(self.experiment.scenarios)
        out = [("+".join(full), full)]
        for sub in self.experiment.subsets:
            ordered = tuple(s for s in full if s in sub)
            name = "+".join(ordered)
            if name not in [n for n, _ in out]:
                out.append((name, ordered))
        return out

    @model_validator(mode="after")
    def _check(self) -> StudyConfig:
        full = set(self.experiment.scenarios)
        for sub in self.experiment.subsets:
            extra = [s for s in sub if s not in full]
            if extra:
                raise ValueError(f"experiment.subsets: {list(sub)} names {', '.join(extra)}, "
                                 f"not among experiment.scenarios {list(self.experiment.scenarios)}")
        return self


def load_study_config(path: str | Path = "study") -> StudyConfig:
    """Load and validate a study TOML file (a path, or ``"study"`` for the shipped one).

    Raises
    ------
    ConfigError
        Missing file, TOML syntax error, or a key that is missing, out of range or
        inconsistent (a subset naming a scenario that is not simulated...); the message
        names the file and the key.
    """
    if str(path) == "study":
        path = builtin_config_path("study", "study", "study*.toml")
    data, p = read_config_toml(path, "study")
    return validate_config(StudyConfig, data, str(p))
