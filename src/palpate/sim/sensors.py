"""Sensor models of the twin: 6-axis F/T sensors (ATI Mini40 at the base, Nano17 at the
tip and on the rigid probe) and the WIKA A-10 pressure transmitters.

Each model is a pure function of the true signal, the sensor spec
(:mod:`palpate.sim.phantom`), a numpy ``Generator`` and the sample times. The chain,
per channel (docs/simulator.md §4):

``reading = clip(Q(true + bias + drift * t + noise))``

* ``bias``: one draw per run (the residual of taring / zero offset);
* ``drift``: a per-run linear rate (0 by default);
* ``noise``: white Gaussian, one draw per sample;
* ``Q``: quantisation to the resolution (the datasheet's smallest detectable change);
* ``clip``: saturation at the rated range; a sample beyond it is flagged.

``ideal=True`` (``--no-noise``) returns the true signal untouched except for the
saturation flag: no bias, drift, noise or quantisation. The random draws are made
in a fixed order from the generator passed in, so a seed fixes every reading.
"""

from __future__ import annotations

import numpy as np

from ..noise import NoiseConfig
from .phantom import FTSensorConfig, PressureSensorConfig, SensorsConfig

__all__ = ["ft_sensor", "pressure_transmitter", "quantise", "Quantiser", "noise_from_sensors"]


class Quantiser:
    """:func:`quantise` to a fixed ``step`` (scalar or per-column), its digits worked out
    once: a streaming sensor's (the twin's plant) quantises one sample at a time."""

    __slots__ = ("step", "digits", "groups")

    def __init__(self, step):
        self.step = np.asarray(step, dtype=float)
        digits = np.maximum(0, 8 - np.floor(np.log10(self.step)).astype(int))
        self.digits = int(digits) if digits.ndim == 0 else None
        # the columns that share a number of digits, rounded together (the same per element)
        self.groups = None if digits.ndim == 0 else [(int(d), digits == d) for d in np.unique(digits)]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        q = np.round(x / self.step) * self.step
        if self.groups is None:
            return np.round(q, self.digits) + 0.0
        if len(self.groups) == 1:
            return np.round(q, self.groups[0][0]) + 0.0
        out = np.empty_like(q)
        for d, cols in self.groups:
            out[..., cols] = np.round(q[..., cols], d)
        return out + 0.0


def quantise(x: np.ndarray, step) -> np.ndarray:
    """Round to the nearest multiple of ``step`` (scalar or per-column); NaN stays NaN.

    The product is rounded to 8 digits below the step so that a reading prints as the
    decimal it is (52242.4, not 52242.399999999994), and -0.0 becomes 0.0.
    """
    return Quantiser(step)(x)


def _times(t, n):
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.shape[0] != n:
        raise ValueError(f"t has {t.shape[0]} samples, the signal {n}")
    return t - t[0]


def ft_sensor(true: np.ndarray, spec: FTSensorConfig, rng: np.random.Generator | None,
              t: np.ndarray, ideal: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Reading of a 6-axis force/torque sensor.

    Parameters
    ----------
    true : (N,6) true wrench [Fx, Fy, Fz (N), Tx, Ty, Tz (N·m)] in the sensor's frame
        (NaN rows pass through as NaN)
    spec : the sensor's rated range, resolution and noise figures
    rng : random generator (unused when ``ideal``)
    t : (N,) sample times [s]
    ideal : no bias, drift, noise or quantisation

    Returns
    -------
    reading : (N,6) in the same frame and units
    saturated : (N,) bool, some axis beyond the rated range (reading clipped there)
    """
    true = np.asarray(true, dtype=float)
    n = true.shape[0]
    rated = np.asarray(spec.rated, dtype=float)
    if ideal:
        x = true.copy()
    else:
        if rng is None:
            raise ValueError("a noisy sensor needs a random generator (rng)")
        tt = _times(t, n)
        bias = rng.standard_normal(6) * np.asarray(spec.bias_std)
        drift = rng.standard_normal(6) * np.asarray(spec.drift_std)
        noise = rng.standard_normal((n, 6)) * np.asarray(spec.noise_std)
        x = true + bias + tt[:, None] * drift + noise
    with np.errstate(invalid="ignore"):
        saturated = (np.abs(x) > rated).any(axis=1)
    if not ideal:
        x = quantise(x, spec.resolution)
    # clip last: a saturated channel reads its rated value exactly
    x = np.clip(x, -rated, rated)
    return x, saturated


def pressure_transmitter(true: np.ndarray, spec: PressureSensorConfig,
                         rng: np.random.Generator | None,
                         ideal: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Readings of the three pressure transmitters.

    Parameters
    ----------
    true : (N,3) true gauge pressures of the chamber pairs [Pa]
    spec : range, accuracy (fraction of span), noise and DAQ step
    rng : random generator (unused when ``ideal``)
    ideal : no offset, noise or quantisation

    Returns
    -------
    reading : (N,3) [Pa]
    saturated : (N,) bool, some transmitter outside its measuring range (clipped)

    Notes
    -----
    The datasheet accuracy bounds the total error; we draw a per-run offset with
    standard deviation accuracy·span/2 (so ~95 % of runs are within the bound) and
    add white noise.
    """
    true = np.asarray(true, dtype=float)
    n = true.shape[0]
    if ideal:
        x = true.copy()
    else:
        if rng is None:
            raise ValueError("a noisy sensor needs a random generator (rng)")
        offset = rng.standard_normal(3) * (spec.accuracy * spec.span / 2.0)
        noise = rng.standard_normal((n, 3)) * spec.noise_std
        x = true + offset + noise
    with np.errstate(invalid="ignore"):
        saturated = ((x < spec.range_min) | (x > spec.range_max)).any(axis=1)
    if not ideal:
        x = quantise(x, spec.quantum)
    x = np.clip(x, spec.range_min, spec.range_max)
    return x, saturated


def noise_from_sensors(sensors: SensorsConfig) -> NoiseConfig:
    """The robot ``[noise]`` table that matches the twin's base and pressure sensor models.

    White part: noise plus quantisation, ``sqrt(noise_std² + step²/12)`` (a uniform
    rounding error of one step has variance step²/12). Bias part: the per-run offset,
    ``bias_std`` of the F/T sensor and ``accuracy·span/2`` of the transmitters (as drawn
    by :func:`pressure_transmitter`). Drift is not modelled (0 in the shipped phantom).
    """
    b, p = sensors.base, sensors.pressure
    base_std = np.sqrt(np.square(b.noise_std) + np.square(b.resolution) / 12.0)
    p_std = float(np.sqrt(p.noise_std**2 + p.quantum**2 / 12.0))
    return NoiseConfig(base_std=tuple(float(x) for x in base_std), pressure_std=(p_std,) * 3,
                       base_bias_std=tuple(float(x) for x in b.bias_std),
                       pressure_bias_std=(p.accuracy * p.span / 2.0,) * 3)
