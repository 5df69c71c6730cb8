"""The twin's second look (issue 17): after the survey, one or two extra passes through
the best candidate, then decide and localise from all passes.

:func:`palpate.imaging.next_lane.plan_lanes` chooses the lanes; here they are simulated
on the same phantom with the same twin seed (each extra run has its own seed key, so
the survey's runs are unchanged), estimated like the survey's, and the phantom is
imaged again from every run. The extra probing time is the extra runs' duration.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

from ..imaging.next_lane import Lane, needs_second_look, plan_lanes

__all__ = ["SecondLook", "second_look"]

#: seed-key offset of the extra runs (the survey's repeats are 1..R)
_LOOK_KEY = 1000


@dataclass(frozen=True)
class SecondLook:
    """What the second look did: why, the lanes run, the extra probing time [s], and the
    imaging of all passes (None when no look was needed)."""

    reason: str
    lanes: tuple[Lane, ...]
    extra_s: float
    core: object | None


def second_look(core, runs: list, phantom, robot, robot_dict: dict, settings, seed: int,
                noise: bool, duration: float, lanes: int, truth, cache: str | None = None,
                always: bool = False) -> SecondLook:
    """Run the second look on the twin when the survey's imaging ``core`` calls for it.

    Parameters
    ----------
    core : the survey's :class:`~palpate.imaging.types.ImagingCore`
    runs : its :class:`~palpate.imaging.types.RunData` (the survey's estimated runs)
    phantom, robot : configs; ``robot_dict`` the robot as a dict (the manifest's)
    settings : the imaging settings of the survey
    seed, noise : the twin seed and noise switch of the phantom
    duration : [s] one run's duration (the extra probing time per lane)
    lanes : extra passes, 1 or 2
    truth : (x_t, y_t) of the true nodule or None (for the metrics)
    always : look whatever the survey decided (a null-phantom calibration)
    """
    from ..estimation import estimate_runs
    from ..imaging import process_runs
    from ..sim.runs import RunSpec
    from .sim_cache import simulate_specs

    need, why = needs_second_look(core, settings)
    if not (need or always) or lanes < 1:
        return SecondLook(why, (), 0.0, None)
    plan = plan_lanes(core, settings, lanes)
    if not plan:
        return SecondLook(why + "; no lane to plan", (), 0.0, None)
    specs = [RunSpec(f"{ln.scenario}-look{k + 1}-x{1e3 * ln.line_x:.2f}.csv", ln.scenario, 1,
                     "continuum", ln.line_x, (zlib.crc32(ln.scenario.encode()), _LOOK_KEY + k, 0, 0))
             for k, ln in enumerate(plan)]
    sims = simulate_specs(phantom, robot, specs, seed, noise, robot_dict, cache)
    su = phantom.setup
    extra, _ = estimate_runs([r.record for r in sims], robot, settings.for_estimation)
    # keep the survey's map bins: the extra lines would otherwise change the bin width
    step = core.maps.x_step or settings.maps.x_step
    s2 = settings.model_copy(update={"maps": settings.maps.model_copy(update={"x_step": step})}) if step else settings
    core2 = process_runs(list(runs) + list(extra), s2, surface_height=su.surface_height,
                         true_nodule=truth)
    return SecondLook(why, tuple(plan), duration * len(plan), core2)
