"""The active search's decisions: where to press next, and when to stop (docs/control.md §10).

Pure functions of the presses so far (:class:`~palpate.control.press.PressResult`) and
:class:`SearchSettings`; the GP is :mod:`.gp`'s, over ``ln k*``.

* **Detection**: the nodule is there when the lower confidence bound of the contrast,
  ``max_x (μ_g(x) - z_d σ_g(x))``, exceeds ``ln(1 + detect_contrast)``: somewhere the
  surface is stiffer than the block by that ratio, with confidence.
* **Localisation**: a stiff disc (:mod:`.footprint`: centre, radius, edge, contrast,
  baseline) fitted to the presses; the centre's σ is the largest principal axis of its
  Gauss–Newton covariance. The GP's flexible prior cannot say where a plateau's middle
  is from a dozen presses (its draws wander in every gap); the disc's compact shape can.
* **Acquisition**: before a detection, the upper confidence bound ``μ + β σ``
  (Srinivas et al., ICML 2010): go where a nodule could most be. After it, the press
  that most reduces the centre's variance per second of probing (the disc's linearised
  update, :func:`.footprint.centre_gain`); until the disc can be fitted (8 presses), the
  straddle rule ``z_s σ - |μ - h|`` at the half-contrast level ``h`` (Bryan et al.,
  NIPS 2005). Ties
  (a flat prior) go to the nearest grid point.
* **Stop**: detected and centre σ ≤ ``centre_sigma``; or the probing time has reached
  ``budget``: then the answer is "no nodule" unless the detection holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .footprint import FootprintFit, centre_gain, fit_footprint
from .gp import GPPosterior, GPPrior, fit_gp
from .press import PressResult

__all__ = ["SearchSettings", "SearchState", "assess", "next_point", "Searcher"]


@dataclass(frozen=True)
class SearchSettings:
    """The active search's rule and thresholds (frozen before scoring; docs/control.md §10).

    Ranges are the contact point's in the base frame [m]; forces [N]; times [s].
    """

    x_range: tuple[float, float] = (-0.009, 0.009)
    y_range: tuple[float, float] = (-0.012, 0.012)
    grid_step: float = 0.0005
    force_low: float = 0.1
    force_high: float = 0.3
    prior: GPPrior = field(default_factory=GPPrior)
    beta: float = 2.0             #: UCB's exploration weight
    straddle_z: float = 1.96      #: the straddle rule's
    detect_contrast: float = 0.2  #: k* at least 20 % above the block's ...
    detect_z: float = 2.0         #: ... at this many σ (the lower confidence bound)
    centre_sigma: float = 0.001   #: [m] localised when the centre's σ is at most this
    budget: float = 30.0          #: [s] of probing, then stop
    first: tuple[float, float] = (0.0, 0.0)
    press_time: float = 1.1       #: [s] one press, lift-off and approach (the acquisition's cost)
    move_speed: float = 0.010     #: [m/s] the free-air move (the controller's free_speed)

    def __post_init__(self):
        for name in ("x_range", "y_range"):
            lo, hi = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
                raise ValueError(f"SearchSettings.{name}: need lo < hi, got {(lo, hi)}")
        if not 0 < self.force_low < self.force_high:
            raise ValueError(f"SearchSettings: need 0 < force_low ({self.force_low}) < force_high "
                             f"({self.force_high})")
        for name in ("grid_step", "beta", "straddle_z", "detect_contrast", "detect_z", "centre_sigma", "budget"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"SearchSettings.{name}: must be positive, got {v}")

    def grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(xs (nx,), ys (ny,), points (ny·nx, 2)) [m], row-major in y."""
        xs = np.arange(self.x_range[0], self.x_range[1] + 1e-12, self.grid_step)
        ys = np.arange(self.y_range[0], self.y_range[1] + 1e-12, self.grid_step)
        X, Y = np.meshgrid(xs, ys)
        return xs, ys, np.column_stack([X.ravel(), Y.ravel()])


@dataclass(frozen=True)
class SearchState:
    """The search's belief after some presses.

    detected : the contrast's lower confidence bound passes the threshold somewhere
    lcb_max : that bound's maximum over the grid [ln units]
    centre : (2,) [m] the fitted disc's centre (base frame), NaN before a fit
    centre_sigma : [m] its σ (largest principal axis), inf/NaN when not pinned
    baseline_k : [N/m] posterior mean k* at the reference spot (the pressed point of
        lowest posterior mean: the block away from the nodule)
    peak_k : [N/m] k* at the posterior mean's peak
    n : the presses used
    footprint : the fitted disc, or None
    """

    detected: bool
    lcb_max: float
    centre: tuple[float, float]
    centre_sigma: float
    baseline_k: float
    peak_k: float
    n: int
    posterior: GPPosterior
    footprint: FootprintFit | None = None

    @property
    def localised(self) -> bool:
        return bool(np.isfinite(self.centre_sigma))


def _data(results: list[PressResult]) -> tuple[np.ndarray, np.ndarray]:
    ok = [r for r in results if r.ok]
    return np.array([r.xy for r in ok], float).reshape(-1, 2), np.log([r.k for r in ok])


def _reference(post: GPPosterior) -> np.ndarray:
    """The block's reference spot (1, 2) [m]: the pressed point of lowest posterior mean."""
    if post.X.shape[0] == 0:
        return np.zeros((1, 2))
    mu, _ = post.predict(post.X)
    return post.X[[int(np.argmin(mu))]]


def assess(results: list[PressResult], s: SearchSettings) -> SearchState:
    """The belief after ``results`` (the failed presses are left out)."""
    X, y = _data(results)
    post = fit_gp(X, y, s.prior)
    _, _, pts = s.grid()
    ref = _reference(post)
    mu, sd = post.predict(pts)
    mu0, sd0 = post.predict(ref)
    # the contrast f(x) - f(ref) and its σ (the baseline cancels)
    sdd = np.sqrt(np.maximum(sd ** 2 + sd0[0] ** 2 - 2.0 * post.cov(pts, ref)[:, 0], 0.0))
    lcb = float(np.max(mu - mu0[0] - s.detect_z * sdd)) if len(y) else -math.inf
    detected = lcb > math.log1p(s.detect_contrast)
    fit, centre, csig = None, (math.nan, math.nan), math.nan
    if detected:
        j = int(np.argmax(mu))
        fit = fit_footprint(X, y, pts[j], float(mu0[0]), s.prior.noise_std)
        if fit is not None:
            centre = fit.centre
            # a disc without the contrast is no footprint of this nodule
            csig = fit.centre_sigma if fit.theta[1] > math.log1p(s.detect_contrast) else math.inf
    return SearchState(bool(detected), lcb, centre, csig, float(np.exp(mu0[0])), float(np.exp(mu.max())),
                       len(y), post, fit)


def next_point(state: SearchState, s: SearchSettings, here) -> tuple[float, float]:
    """The acquisition's choice (2,) [m] on the grid; ``here`` (2,) [m] breaks ties (nearest)."""
    _, _, pts = s.grid()
    mu, sd = state.posterior.predict(pts)
    d = np.hypot(*(pts - np.asarray(here, float)).T)
    if state.detected and state.footprint is not None and np.isfinite(state.centre_sigma):
        a = centre_gain(state.footprint, pts, s.prior.noise_std) / (s.press_time + d / s.move_speed)
    elif state.detected:
        a = s.straddle_z * sd - np.abs(mu - 0.5 * (mu.max() + math.log(state.baseline_k)))
    else:
        a = mu + s.beta * sd
    best = np.flatnonzero(a >= a.max() - 1e-9 * max(1.0, abs(a.max())))
    p = pts[best[int(np.argmin(d[best]))]]
    return float(p[0]), float(p[1])


class Searcher:
    """The ``choose`` callable of :class:`~palpate.control.press.PressController`: after
    each press, assess; stop when localised or out of budget, else the next point.
    Keeps every state (``states``) and the points chosen (``chosen``)."""

    def __init__(self, s: SearchSettings | None = None):
        self.s = s or SearchSettings()
        self.states: list[SearchState] = []
        self.chosen: list[tuple[float, float]] = [self.s.first]
        self.stop_reason: str | None = None

    def __call__(self, results: list[PressResult], t: float):
        st = assess(results, self.s)
        self.states.append(st)
        if st.detected and st.centre_sigma <= self.s.centre_sigma:
            self.stop_reason = "localised"
            return None
        if t >= self.s.budget:
            self.stop_reason = "budget"
            return None
        last = results[-1]
        here = last.xy if last.ok else last.target
        p = next_point(st, self.s, here)
        self.chosen.append(p)
        return p
