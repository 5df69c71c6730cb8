"""Two-force presses at points chosen one at a time (docs/control.md §10).

:class:`PressController` is the hybrid controller of :mod:`.controller` with one cycle per
point: move in free air above it, approach until contact, ramp the normal force from
the contact force to ``force_high`` and hold it, lift off. While the force ramps, the
controller's own estimates (normal force ``F̂_n``, contact height ``ĉ_z``) are kept; the
press's tangent stiffness is the slope of their least-squares line over the samples with
``force_low ≤ F̂_n ≤ force_high``,

    k* = ΔF/Δd = 1 / (d ĉ_z / d F̂_n),

a difference at one spot, so the surface's height (a hump) cancels (issue 21 item 3).
Nothing of the twin's truth is read. After each press (or a point where no surface was
found) ``choose`` is called with every press so far and the time, and returns the next
point or None (the search is over: lift off and vent).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config import RobotConfig
from .controller import HybridController, Phase
from .settings import ControlSettings

__all__ = ["Press", "PressResult", "PressController", "press_stiffness"]


@dataclass(frozen=True)
class Press:
    """One point to press: ``start`` (x, y) base frame [m], the ramp's top ``force`` [N]
    (= force_high) and the low end of the stiffness window ``force_low`` [N]."""

    start: tuple[float, float]
    force: float
    force_low: float

    def __post_init__(self):
        if not (0 < self.force_low < self.force) or not np.all(np.isfinite(self.start)):
            raise ValueError(f"Press: need 0 < force_low ({self.force_low}) < force ({self.force}) "
                             f"and a finite point {self.start}")

    @property
    def end(self) -> tuple[float, float]:
        return self.start

    @property
    def length(self) -> float:
        return 0.0


@dataclass(frozen=True)
class PressResult:
    """What one press gave, from the controller's estimates only.

    xy (2,) [m]: mean estimated contact point over the window (base frame); k [N/m]
    (NaN when the window held too few samples, or no surface was found); samples in
    the window; contact_z [m] the estimated height where contact was detected; t_end
    [s] when the press ended; found False: the approach found no surface.
    """

    index: int
    target: tuple[float, float]
    xy: tuple[float, float]
    k: float
    samples: int
    contact_z: float
    t_end: float
    found: bool = True

    @property
    def ok(self) -> bool:
        return self.found and bool(np.isfinite(self.k)) and self.k > 0


def press_stiffness(force, contact, force_low: float, force_high: float, min_samples: int = 20):
    """k* [N/m] and the window's mean contact point from one press's estimates.

    Parameters
    ----------
    force : (N,) estimated normal force [N]
    contact : (N, 3) estimated contact point, base frame [m] (z down, into the tissue)
    force_low, force_high : [N] the window
    min_samples : fewer samples in the window (or no spread in force) give NaN

    Returns (k [N/m], xy (2,) [m], samples in the window).
    """
    F = np.asarray(force, float)
    c = np.asarray(contact, float).reshape(-1, 3)
    w = np.isfinite(F) & np.all(np.isfinite(c), axis=1) & (F >= force_low) & (F <= force_high)
    n = int(w.sum())
    if n < min_samples:
        return math.nan, (math.nan, math.nan), n
    Fw, z = F[w], c[w, 2]
    Fm = Fw.mean()
    sxx = float(np.sum((Fw - Fm) ** 2))
    if not sxx > 0:
        return math.nan, (math.nan, math.nan), n
    slope = float(np.sum((Fw - Fm) * (z - z.mean())) / sxx)  # compliance dz/dF [m/N]
    k = 1.0 / slope if slope > 0 else math.nan
    xy = c[w, :2].mean(axis=0)
    return k, (float(xy[0]), float(xy[1])), n


class _Plan:
    """The growing plan a :class:`PressController` works through (duck-types SweepPlan)."""

    def __init__(self, first: Press, surface_z: float):
        self.lanes: list[Press] = [first]
        self.surface_z = float(surface_z)


class PressController(HybridController):
    """Two-force presses at points given one at a time by ``choose``.

    Parameters
    ----------
    robot : the robot config
    first : the first point
    choose : ``choose(results: list[PressResult], t [s]) -> (x, y) or None``
    surface_z : [m] base-frame z where the surface is expected first; later approaches
        start ``settings.start_clearance`` above the last estimated contact height
    settings : :class:`ControlSettings` (``force_ramp_time``: the ramp; ``settle_time``: the hold)
    """

    def __init__(self, robot: RobotConfig, first: Press,
                 choose: Callable[[list[PressResult], float], tuple[float, float] | None],
                 surface_z: float, settings: ControlSettings | None = None):
        plan = _Plan(first, surface_z)
        super().__init__(robot, plan, settings)  # type: ignore[arg-type]
        self.choose = choose
        self.results: list[PressResult] = []
        self._pf: list[float] = []
        self._pc: list[np.ndarray] = []
        self._asked = -1  # the lane for which choose was called

    def _next(self, t: float) -> None:
        """Ask for the next point once per lane; append it to the plan."""
        if self._asked == self.lane:
            return
        self._asked = self.lane
        xy = self.choose(list(self.results), t)
        if xy is not None:
            cur = self.plan.lanes[self.lane]
            self.plan.lanes.append(Press((float(xy[0]), float(xy[1])), cur.force, cur.force_low))

    def _phase_targets(self, t, c, fn, touching):
        if self.phase == Phase.SETTLE:
            self._pf.append(fn)
            self._pc.append(c.copy())
            if t - self._t0 >= self.s.force_ramp_time + self.s.settle_time:
                lane = self.plan.lanes[self.lane]
                k, xy, n = press_stiffness(self._pf, self._pc, lane.force_low, lane.force)
                self.results.append(PressResult(self.lane, lane.start, xy, k, n, float(self._contact_z), t))
                if np.isfinite(self._contact_z):
                    self.plan.surface_z = float(self._contact_z)
                self._pf, self._pc = [], []
                self._next(t)
                self._begin(Phase.LIFT, t, c)
        missed = len(self.missed_lanes)
        out = super()._phase_targets(t, c, fn, touching)
        if len(self.missed_lanes) > missed:  # no surface under this point: ask on
            lane = self.plan.lanes[self.lane]
            self.results.append(PressResult(self.lane, lane.start, (math.nan, math.nan), math.nan, 0,
                                            math.nan, t, found=False))
            self._next(t)
        return out
