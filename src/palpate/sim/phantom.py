"""Phantom and experiment configuration of the digital twin (``phantom.toml``).

One TOML file describes everything the twin needs beyond the robot: the tissue
block, the embedded nodule, the surface height map, the contact parameters, the
set-up of the paper's experiment (surface height ``h``, slider speed, sampling,
approach and pressure settling), the actuation scenarios, the rigid probe, the
sensor models and the run-to-run variation. SI units (m, s, Pa, N, N·m); angles
in degrees; pressures of the scenarios in atm, as the paper prints them.

Phantom coordinates are those of ``docs/interfaces.md``: ``x_t = c_x + pass_x``,
``y_t = c_y + s_y(t)``, with ``c`` the contact point in the base frame and
``s_y`` the slider displacement. Every model is frozen and validated when it is
built; every error names the file (when there is one) and the key.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from ..config import ConfigError, StrictModel, builtin_config_path, read_config_toml, validate_config
from .reality import RealityConfig

__all__ = [
    "TissueConfig",
    "NoduleConfig",
    "BumpConfig",
    "SurfaceConfig",
    "ContactConfig",
    "SetupConfig",
    "ScenarioConfig",
    "RigidProbeConfig",
    "FTSensorConfig",
    "PressureSensorConfig",
    "SensorsConfig",
    "VariationConfig",
    "PhantomConfig",
    "load_phantom",
    "builtin_phantom_path",
    "RIGID_SCENARIO",
    "check_rigid_probe_clearance",
]

#: one standard atmosphere [Pa]; the paper gives pressures in atm
#: the scenario name reserved for the rigid probe (paper scenario IV)
RIGID_SCENARIO = "IV"


Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]


_Strict = StrictModel


class TissueConfig(_Strict):
    """``[tissue]``: the silicone block (paper §II-C: 140 × 80 × 30 mm, Ecoflex 00-10).

    The block lies on a rigid container floor; its top face is the nominal surface.
    ``size`` is (x, y, thickness) and ``centre`` the block centre in phantom
    coordinates (x_t, y_t).
    """

    size: Vec3 = Field((0.080, 0.140, 0.030), description="[m] x, y extent and thickness")
    centre: Vec2 = Field((0.0, 0.100), description="[m] block centre (x_t, y_t)")
    youngs_modulus: float = Field(55e3, gt=0, description="E [Pa] of the tissue")

    @model_validator(mode="after")
    def _check(self) -> TissueConfig:
        for i, name in enumerate(("x extent", "y extent", "thickness")):
            if not self.size[i] > 0:
                raise ValueError(f"size: the {name} ({self.size[i]} m) must be positive")
        return self

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the block footprint in phantom coordinates [m]."""
        (sx, sy, _), (cx, cy) = self.size, self.centre
        return cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2


class NoduleConfig(_Strict):
    """``[nodule]``: a hard hexagonal nut embedded under the surface (paper: an M8 nut).

    Modelled as a rigid hexagonal prism with its axis vertical (the hexagon seen
    from above), its top face ``depth`` below the local surface. ``rotation`` = 0
    puts two corners on the ±y axis, so a pass at the nodule's x crosses it corner
    to corner. ``edge_width`` is the length over which the thin-layer correction
    blends in at the edges (smooth, so the shooting Newton sees a smooth law).

    ``model`` (docs/simulator.md §2.2): ``"embedded"`` (default) holds the nut in the
    silicone below and around it, so it sinks and slides back under the probe, with the
    flat-punch support stiffnesses times ``vertical_support_factor`` and
    ``lateral_support_factor``; ``"rigid_floor"`` fixes it in place (the thin layer over
    it lies on a rigid floor), the earlier law, for comparison.
    """

    enabled: bool = True
    centre: Vec2 = Field((0.0, 0.100), description="[m] (x_t, y_t) of the nut axis")
    depth: float = Field(0.002, gt=0, description="[m] top face below the surface")
    across_corners: float = Field(0.0144, gt=0, description="[m] circumscribed diameter")
    thickness: float = Field(0.0072, gt=0, description="[m] height of the prism")
    rotation: float = Field(0.0, description="[deg] about z; 0 = corners on ±y")
    edge_width: float = Field(0.002, gt=0, description="[m] blending length at the edges")
    model: Literal["embedded", "rigid_floor"] = Field(
        "embedded", description="embedded (the nut sinks and slides) or rigid_floor (fixed)")
    interface: Literal["bonded", "slip"] = Field(
        "slip", description="silicone bonded to the nut's top face, or free to slip on it")
    vertical_support_factor: float = Field(
        1.0, gt=0, description="times the flat-punch stiffness 2 a E* (twin)")
    lateral_support_factor: float = Field(
        2.0, gt=0, description="times the no-slip tangential stiffness 8 G a / (2 - nu) (twin)")

    @property
    def circumradius(self) -> float:
        return self.across_corners / 2.0

    @property
    def inradius(self) -> float:
        return self.across_corners / 2.0 * math.sqrt(3.0) / 2.0


class BumpConfig(_Strict):
    """One ``[[surface.bumps]]`` entry: a Gaussian hump (height > 0) or dip (height < 0)."""

    x_t: float = Field(description="[m] centre")
    y_t: float = Field(description="[m] centre")
    height: float = Field(description="[m] above the nominal plane (> 0: a hump)")
    width: float = Field(gt=0, description="[m] standard deviation of the Gaussian")


class SurfaceConfig(_Strict):
    """``[surface]``: irregularities of the free surface on top of the nominal plane."""

    bumps: tuple[BumpConfig, ...] = ()


class ContactConfig(_Strict):
    """``[contact]``: the sphere–tissue law (docs/simulator.md §2)."""

    friction: float = Field(0.2, ge=0, description="Coulomb coefficient mu")
    slip_velocity_scale: float = Field(
        5e-4, gt=0, description="[m/s] v_eps of the tanh regularisation of friction"
    )
    thin_layer: bool = Field(True, description="apply the bonded thin-layer correction")
    tip_velocity: bool = Field(
        False, description="include the tip's own velocity (backward difference) in the slip"
    )


class SetupConfig(_Strict):
    """``[setup]``: the probing experiment (paper §II-C, docs/model.md §9–§10)."""

    surface_height: float = Field(0.089, gt=0, description="h [m], base origin to the plane")
    slider_speed: float = Field(0.007, gt=0, description="V_y [m/s], phantom moves along -y")
    sample_rate: float = Field(50.0, gt=0, description="[Hz]")
    duration: float = Field(16.0, gt=0, description="[s] per run")
    approach_time: float = Field(1.0, ge=0, description="[s] phantom rises to h in this time")
    approach_distance: float = Field(0.012, ge=0, description="[m] start below h")
    settling_time: float = Field(0.5, gt=0, description="[s] time constant to p* after contact")
    pass_spacing: float = Field(0.004, gt=0, description="[m] between passes in x")

    @model_validator(mode="after")
    def _check(self) -> SetupConfig:
        if self.approach_time >= self.duration:
            raise ValueError(
                f"approach_time: {self.approach_time} s must be shorter than duration "
                f"({self.duration} s)"
            )
        if self.duration * self.sample_rate < 2:
            raise ValueError("duration: a run needs at least two samples (duration * sample_rate)")
        return self

    @property
    def n_samples(self) -> int:
        return int(round(self.duration * self.sample_rate)) + 1


class ScenarioConfig(_Strict):
    """``[scenarios.NAME]``: chamber-pair pressures [atm] before and after contact."""

    pressures_atm: Vec3
    settled_pressures_atm: Vec3


class RigidProbeConfig(_Strict):
    """``[rigid_probe]``: paper scenario IV, a rigid vertical probe with a tip F/T sensor.

    The probe's contact point (the bottom of its sphere) sits at ``position`` in the
    base frame's (x, y) and ``indentation`` below the nominal plane; the phantom
    slides under it exactly as in the continuum runs.
    """

    indentations: tuple[float, ...] = Field(
        (0.0004, 0.0008, 0.0012, 0.0016), description="[m] below the plane"
    )
    stroke: float = Field(0.006, gt=0, description="[m] vertical actuator stroke (L16-P)")
    sphere_radius: float = Field(0.005, gt=0, description="[m] knob radius")
    sensor_offset: float = Field(0.020, ge=0, description="[m] sensor origin above the contact")
    position: Vec2 = Field((0.0, 0.0), description="[m] (x, y) in the base frame")

    @model_validator(mode="after")
    def _check(self) -> RigidProbeConfig:
        if not self.indentations:
            raise ValueError("indentations: give at least one")
        for d in self.indentations:
            if not 0.0 < d <= self.stroke:
                raise ValueError(
                    f"indentations: {d} m is outside (0, stroke = {self.stroke} m]"
                )
        return self


class FTSensorConfig(_Strict):
    """``[sensors.base]`` / ``[sensors.tip]``: a 6-axis F/T sensor [Fx Fy Fz Tx Ty Tz].

    ``rated`` is the calibrated range (symmetric, saturation), ``resolution`` the
    datasheet resolution (used as the quantisation step), ``noise_std`` the white
    noise, ``bias_std`` the per-run offset and ``drift_std`` the per-run linear drift
    rate [unit/s] (0 = no drift). N and N·m.
    """

    model: str = ""
    rated: Vec6
    resolution: Vec6
    noise_std: Vec6
    bias_std: Vec6
    drift_std: Vec6 = (0.0,) * 6

    @model_validator(mode="after")
    def _check(self) -> FTSensorConfig:
        for key in ("rated", "resolution"):
            if any(not v > 0 for v in getattr(self, key)):
                raise ValueError(f"{key}: every axis must be positive")
        for key in ("noise_std", "bias_std", "drift_std"):
            if any(v < 0 for v in getattr(self, key)):
                raise ValueError(f"{key}: standard deviations cannot be negative")
        return self


class PressureSensorConfig(_Strict):
    """``[sensors.pressure]``: the three pressure transmitters (WIKA A-10), gauge Pa."""

    model: str = ""
    range_min: float = Field(description="[Pa] lower end of the measuring range")
    range_max: float = Field(description="[Pa] upper end of the measuring range")
    accuracy: float = Field(ge=0, description="fraction of span (0.005 = 0.5 %)")
    noise_std: float = Field(ge=0, description="[Pa] white noise")
    quantum: float = Field(gt=0, description="[Pa] DAQ step")

    @model_validator(mode="after")
    def _check(self) -> PressureSensorConfig:
        if not self.range_max > self.range_min:
            raise ValueError(
                f"range_max: {self.range_max} Pa must exceed range_min ({self.range_min} Pa)"
            )
        return self

    @property
    def span(self) -> float:
        return self.range_max - self.range_min


class SensorsConfig(_Strict):
    """``[sensors]``: base (Mini40), tip (Nano17, also on the rigid probe), pressure."""

    base: FTSensorConfig
    tip: FTSensorConfig
    pressure: PressureSensorConfig


class VariationConfig(_Strict):
    """``[variation]``: run-to-run differences of the physical set-up (not sensor noise).

    Drawn once per run from the run's seed. They keep the phantom registration
    exact (the slider reading is the true displacement), so the ground truth stays
    valid per sample.
    """

    pressure_std: float = Field(500.0, ge=0, description="[Pa] offset of each pair's pressure")
    surface_offset_std: float = Field(1e-4, ge=0, description="[m] phantom seated higher/lower")
    slider_start_max: float = Field(5e-4, ge=0, description="[m] s_y(0) ~ U(0, max)")
    settling_time_rel_std: float = Field(0.1, ge=0, description="relative spread of the settling")
    indentation_std: float = Field(2e-5, ge=0, description="[m] rigid probe height error")


class PhantomConfig(_Strict):
    """The whole twin set-up. Build it with :func:`load_phantom` or from a dict."""

    tissue: TissueConfig = TissueConfig()
    nodule: NoduleConfig = NoduleConfig()
    surface: SurfaceConfig = SurfaceConfig()
    contact: ContactConfig = ContactConfig()
    setup: SetupConfig = SetupConfig()
    scenarios: dict[str, ScenarioConfig]
    rigid_probe: RigidProbeConfig = RigidProbeConfig()
    sensors: SensorsConfig
    variation: VariationConfig = VariationConfig()
    # how the twin's true appendage and sensors differ from the robot config
    # (docs/simulator.md §7); the default changes nothing
    reality: RealityConfig = RealityConfig()

    @model_validator(mode="after")
    def _check(self) -> PhantomConfig:
        t, n = self.tissue, self.nodule
        if RIGID_SCENARIO in self.scenarios:
            raise ValueError(
                f"scenarios.{RIGID_SCENARIO}: the name is reserved for the rigid probe "
                "([rigid_probe])"
            )
        if n.enabled:
            x0, x1, y0, y1 = t.bounds
            r = n.circumradius
            cx, cy = n.centre
            if cx - r < x0 or cx + r > x1 or cy - r < y0 or cy + r > y1:
                raise ValueError(
                    f"nodule.centre: {n.centre} with across_corners {n.across_corners} m, "
                    f"the nodule lies (partly) outside the tissue block "
                    f"x_t in [{x0:.4g}, {x1:.4g}], y_t in [{y0:.4g}, {y1:.4g}] m"
                )
            if n.depth + n.thickness > t.size[2]:
                raise ValueError(
                    f"nodule.depth: depth + thickness ({n.depth + n.thickness:.4g} m) "
                    f"exceeds the tissue thickness ({t.size[2]} m): the nut sticks out "
                    "of the block"
                )
        if self.setup.approach_distance > 0 and self.setup.approach_time <= 0:
            raise ValueError("setup.approach_time: must be positive when approach_distance > 0")
        return self

    @property
    def scenario_names(self) -> tuple[str, ...]:
        """Continuum scenarios in file order, then the rigid probe."""
        return tuple(self.scenarios) + (RIGID_SCENARIO,)

    def to_dict(self) -> dict[str, Any]:
        """TOML-shaped dict (lists, no None), as stored in the manifest; without the
        ``reality`` table when it is ``none`` (the files stay as they were)."""
        return self.model_dump(mode="json", exclude_none=True,
                               exclude={"reality"} if self.reality.is_none else None)


def check_rigid_probe_clearance(phantom: PhantomConfig, source: str = "phantom") -> None:
    """Refuse rigid-probe indentations that reach the nodule (scenario IV would cut into it).

    Checked where the scenarios are known (planning an experiment with ``"IV"``), not
    when the config is built: a phantom whose nodule is shallower than the deepest
    indentation is fine for the continuum scenarios.

    Raises
    ------
    ConfigError
        Naming ``rigid_probe.indentations`` and the depths that reach the nodule.
    """
    n = phantom.nodule
    if not n.enabled:
        return
    deep = [d for d in phantom.rigid_probe.indentations if d >= n.depth]
    if deep:
        raise ConfigError(
            f"{source}: [rigid_probe.indentations] {deep} m reach nodule.depth ({n.depth} m); "
            f"the rigid probe (scenario {RIGID_SCENARIO}) would cut into the nut"
        )


def builtin_phantom_path(name: str = "phantom") -> Path:
    """Path of a phantom config shipped with the package (``phantom``)."""
    return builtin_config_path(name, "phantom", "phantom*.toml")


def load_phantom(path: str | Path = "phantom") -> PhantomConfig:
    """Load and validate a phantom TOML file.

    Parameters
    ----------
    path
        A file path, or the name of a built-in config (``"phantom"``, the paper's
        set-up).

    Raises
    ------
    ConfigError
        Missing file, TOML syntax error, or a key that is missing, out of range or
        physically impossible (a nodule outside the block, a negative modulus...);
        the message names the file and the key.
    """
    data, p = read_config_toml(path, "phantom")
    return validate_config(PhantomConfig, data, str(p))
