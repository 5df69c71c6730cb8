"""The next lane to probe: a second look through the best candidate (issue 17).

After the survey, when the matched filter's best candidate is below the decision
threshold, or its centre is uncertain by more than ``second_look_sigma`` (1 mm), one or
two extra passes through it settle the question: the continuum scenario whose tips went
nearest the candidate, and (the C fit needs two depths at the same place) the fitted
scenario that indents most differently from it, both commanded along the candidate's
x_t. On the twin the study runs them (:mod:`palpate.study.second_look`); on a real rig
``palpate image`` writes them as a suggestion (``imaging.json`` → ``next_lanes``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from .settings import ImagingSettings
from .types import Source

if TYPE_CHECKING:
    from .core import ImagingCore

__all__ = ["Lane", "needs_second_look", "plan_lanes", "matched_json", "coef_arrays"]


@dataclass(frozen=True)
class Lane:
    """One suggested pass: scenario, commanded line x_t [m], the candidate it aims at
    (x_t, y_t) [m] and why."""

    scenario: str
    line_x: float
    target: tuple[float, float]
    reason: str

    def to_dict(self) -> dict:
        return asdict(self)


def _best(core: ImagingCore):
    rec = core.coef.get(Source.B)
    if rec is None:
        return None, None
    res = rec.result
    cand = res.best or (res.candidates[0] if res.candidates else None)
    return rec, cand


def needs_second_look(core: ImagingCore, s: ImagingSettings) -> tuple[bool, str]:
    """Whether the continuum probe's matched detection calls for a second look, and why."""
    rec, c = _best(core)
    if rec is None:
        return False, "no contact-coefficient map (detection.map is not matched)"
    if c is None:
        return False, "no candidate to look at"
    thr = rec.result.threshold
    if c.T < thr:
        return True, f"the best candidate's T = {c.T:.1f} is below the threshold {thr:.2f}"
    sig = max(c.sigma)
    if sig > s.detection.second_look_sigma:
        return True, (f"the centre's σ = {1e3 * sig:.1f} mm exceeds "
                      f"{1e3 * s.detection.second_look_sigma:g} mm")
    return False, f"decided (T = {c.T:.1f} ≥ {thr:.2f}, centre σ {1e3 * sig:.1f} mm)"


def plan_lanes(core: ImagingCore, s: ImagingSettings, lanes: int = 2) -> list[Lane]:
    """Up to ``lanes`` (1 or 2) passes through the best candidate (module docstring).

    The target is where the detection placed the nut when it declared one, else the
    candidate's disc centre. Returns [] without a candidate or a C map.
    """
    rec, c = _best(core)
    if rec is None or c is None or lanes < 1:
        return []
    target = rec.centre if rec.centre is not None else c.centre
    fit = s.coef.scenarios
    cont = [r for r in core.runs if r.used and r.run.probe == "continuum" and "x" in r.channels
            and (fit is None or r.run.scenario in fit)]
    y = np.asarray(core.grid, float)
    near = np.abs(y - target[1]) <= 2e-3
    dist: dict[str, float] = {}
    depth: dict[str, list[float]] = {}
    for r in cont:
        x = np.asarray(r.channels["x"], float)[near]
        x = x[np.isfinite(x)]
        if x.size:
            dist[r.run.scenario] = min(dist.get(r.run.scenario, math.inf),
                                       float(np.min(np.abs(x - target[0]))))
        depth.setdefault(r.run.scenario, []).append(float(np.nanmedian(r.channels["d"])))
    if not dist:
        return []
    first = min(dist, key=dist.get)
    out = [Lane(first, float(target[0]), (float(target[0]), float(target[1])),
                f"scenario {first}'s tips went nearest the candidate ({1e3 * dist[first]:.1f} mm) "
                f"at ({1e3 * target[0]:.1f}, {1e3 * target[1]:.1f}) mm, T = {c.T:.1f}")]
    others = [k for k in depth if k != first]
    if lanes >= 2 and others:
        d0 = float(np.nanmedian(depth[first]))
        second = max(others, key=lambda k: abs(float(np.nanmedian(depth[k])) - d0))
        out.append(Lane(second, float(target[0]), out[0].target,
                        f"scenario {second} indents most differently from {first} (the C fit "
                        "needs two depths at the same place)"))
    return out


def matched_json(core: ImagingCore) -> dict | None:
    """The matched detection of ``imaging.json``: threshold and its source, the budget,
    every candidate, the deflection localisation, whether a second look is due and the
    next lanes a rig should probe (None without a C map)."""
    rec = core.coef.get(Source.B)
    if rec is None:
        return None
    res = rec.result
    s = core.settings
    need, why = needs_second_look(core, s)
    d = rec.deflection
    return {
        "map": Source.B.key("C"), "threshold": res.threshold,
        "threshold_source": res.threshold_source, "false_alarm_rate": res.false_alarm_rate,
        "t_max": res.t_max if math.isfinite(res.t_max) else None, "detected": res.detected,
        "candidates": [{"centre_m": list(c.centre), "T": c.T, "size": c.size,
                        "radius_m": c.radius, "sigma_m": [v if math.isfinite(v) else None
                                                          for v in c.sigma],
                        "coverage": c.coverage, "tried": c.valid, "passed_over_because": c.why}
                       for c in res.candidates],
        "deflection": None if d is None else {
            "x_m": d.x, "y_m": d.y, "peak_m": d.peak, "scenario": d.scenario,
            "pushes_m": [list(p) for p in d.pushes]},
        "second_look": {"needed": need, "why": why,
                        "next_lanes": [ln.to_dict() for ln in plan_lanes(core, s)] if need else []},
        "sigma_one_repeat": rec.coef.sigma_one if rec.coef is not None else None,
    }


def coef_arrays(core: ImagingCore) -> dict[str, np.ndarray]:
    """The C maps for ``maps.npz``: ``coef_<src>_{x,y,C,e,sigma,Z,x_cell}``."""
    out = {}
    for src, rec in core.coef.items():
        cm = rec.coef
        if cm is None:
            continue
        k = f"coef_{src.value}_"
        out.update({k + "x": cm.x, k + "y": cm.y, k + "C": cm.C, k + "e": cm.e,
                    k + "sigma": cm.sigma, k + "x_cell": cm.x_cell})
        if rec.residual is not None:
            out[k + "Z"] = rec.residual
    return out
