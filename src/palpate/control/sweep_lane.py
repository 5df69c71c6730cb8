"""Sweeping lanes at force set-points, and the runs they give (docs/control.md §7).

The reusable step of every sweep strategy (the raster of ``palpate sweep``, an active
search): :func:`sweep_lanes` runs a :class:`~palpate.control.controller.HybridController`
over a plan on any plant (the loop of :mod:`.loop`) and returns what happened;
:func:`lane_runs` cuts the plant's record into one :class:`~palpate.io.RunData` per lane
sweep, tagged for the imaging: scenario ``sweep-<F>N`` (one per set-point), ``repeat``,
``line_x`` (the lane's phantom x). Two or more set-points over the same lane give the
imaging its same-point pairs, ``k* = ΔF/Δd`` (docs/model.md §9), and its Hertz
coefficient ``C``; two repeats give the spread that ``C``'s standard error needs.

:func:`lane_plan` orders one lane's sweeps so that each starts where the last ended
(directions alternate): per set-point one sweep along +y and one along −y, the +y ones
repeat 1 and the −y ones repeat 2 (within a repeat every set-point runs the same way, so
friction pushes the tip alike in each: a pair compares like with like).

Base frame, SI units. Never imports the twin: the plant is passed in.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..config import RobotConfig
from ..io.runs import RunData, RunInfo, run_from_columns
from .controller import ControlFlag, HybridController
from .loop import LoopTrace, Plant, run_loop
from .settings import ControlSettings, Lane, SweepPlan

__all__ = ["LaneTag", "TaggedPlan", "SweepRecord", "LaneRun", "lane_plan", "raster_lanes", "sweep_lanes",
           "lane_runs", "scenario_name", "lane_time"]


def scenario_name(force: float) -> str:
    """The imaging's scenario of a sweep at ``force`` [N]: ``"sweep-0.3N"``."""
    return f"sweep-{force:g}N"


@dataclass(frozen=True)
class LaneTag:
    """What one lane sweep of a plan is: its lane x [m] (base frame), set-point [N],
    repeat (from 1) and direction (+1: along +y)."""

    x: float
    force: float
    repeat: int
    direction: int


@dataclass(frozen=True)
class TaggedPlan:
    """A sweep plan and one :class:`LaneTag` per lane."""

    plan: SweepPlan
    tags: tuple[LaneTag, ...]

    def __post_init__(self):
        if len(self.tags) != len(self.plan.lanes):
            raise ValueError(f"{len(self.tags)} tags for {len(self.plan.lanes)} lanes")

    def __add__(self, other: TaggedPlan) -> TaggedPlan:
        return TaggedPlan(SweepPlan(self.plan.lanes + other.plan.lanes, self.plan.surface_z),
                          self.tags + other.tags)


def lane_plan(x: float, y_range: tuple[float, float], forces: Sequence[float], surface_z: float, *,
              repeats: int = 2, start_at_low: bool = True) -> TaggedPlan:
    """One lane at ``x`` [m] over ``y_range`` [m] (base frame), swept ``repeats`` times at
    every force of ``forces`` [N], in an order where each sweep starts where the last
    ended (module docstring). ``start_at_low``: the first sweep runs along +y (from
    ``y_range[0]``); else along −y. Repeat ``r`` runs along +y for odd ``r`` when
    ``start_at_low`` (and along −y for even ``r``)."""
    if repeats < 1:
        raise ValueError(f"repeats = {repeats}: at least one")
    if not forces:
        raise ValueError("at least one force set-point")
    y0, y1 = float(y_range[0]), float(y_range[1])
    lanes, tags = [], []
    k = 0
    for f in forces:
        for r in range(1, repeats + 1):
            up = (k % 2 == 0) == start_at_low
            a, b = ((x, y0), (x, y1)) if up else ((x, y1), (x, y0))
            lanes.append(Lane(a, b, float(f)))
            tags.append(LaneTag(float(x), float(f), r, 1 if up else -1))
            k += 1
    return TaggedPlan(SweepPlan(tuple(lanes), float(surface_z)), tuple(tags))


def raster_lanes(xs: Sequence[float], y_range: tuple[float, float], forces: Sequence[float],
                 surface_z: float, *, repeats: int = 2) -> TaggedPlan:
    """:func:`lane_plan` for each lane x of ``xs`` [m] in turn, each starting where the
    last ended (an odd number of sweeps per lane flips the next lane's start)."""
    out = None
    low = True
    for x in xs:
        p = lane_plan(float(x), y_range, forces, surface_z, repeats=repeats, start_at_low=low)
        if len(p.tags) % 2 == 1:
            low = not low
        out = p if out is None else out + p
    if out is None:
        raise ValueError("no lanes")
    return out


def lane_time(plan: SweepPlan, settings: ControlSettings) -> float:
    """A bound [s] on a plan's time: tare, and per lane its tracking time plus 6 s for
    the move, approach, settling and lift-off (the loop stops at it)."""
    return 1.0 + sum(ln.length / settings.sweep_speed + 6.0 for ln in plan.lanes)


@dataclass(frozen=True)
class SweepRecord:
    """What :func:`sweep_lanes` did: the loop's trace (one row per period), the plan it
    followed, the lanes the controller skipped (no surface), its latched flags, and the
    plant's clock at the start ``t0`` [s]."""

    trace: LoopTrace
    plan: TaggedPlan
    missed_lanes: tuple[int, ...]
    flags: ControlFlag
    t0: float
    #: the pressure transmitters' offsets the controller's tare read [Pa] (zeros: not tared)
    pressure_offsets: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def probing_time(self) -> float:
        """[s] from the start to the last period (tare, moves, approaches, lift-offs)."""
        return float(self.trace.t[-1] - self.t0) if self.trace.t.size else 0.0


def sweep_lanes(robot: RobotConfig, plant: Plant, plan: TaggedPlan, *,
                settings: ControlSettings | None = None, rate: float = 1000.0, t0: float = 0.0,
                on_step: Callable[[int], None] | None = None) -> SweepRecord:
    """Run one controller (it tares first) over ``plan`` on ``plant`` at ``rate`` [Hz].

    ``t0`` [s] is the plant's clock now (a plant stepped before, by an earlier call,
    reads later times). The controller vents at the end, so the probe is lifted off and
    the next call starts in free air. The loop is bounded by :func:`lane_time`.
    """
    s = settings or ControlSettings()
    ctl = HybridController(robot, plan.plan, s)
    trace = run_loop(ctl, plant, dt=1.0 / rate, max_time=lane_time(plan.plan, s), on_step=on_step, t0=t0)
    return SweepRecord(trace, plan, tuple(ctl.missed_lanes), ctl.flags_latched, float(t0),
                       tuple(float(v) for v in ctl.pressure_offsets))


@dataclass(frozen=True)
class LaneRun:
    """One lane sweep as a run: its run-file columns (name -> (N,)) and what a manifest
    says of it; :attr:`record` is the one run record the estimation stage takes."""

    columns: Mapping[str, np.ndarray]
    info: RunInfo

    @property
    def record(self) -> RunData:
        return run_from_columns(self.columns, self.info)


def lane_runs(rec: SweepRecord, plant_columns: Mapping[str, np.ndarray], origin: tuple[float, float],
              name: str = "sweep") -> list[LaneRun]:
    """One run per lane sweep of ``rec``: the plant's columns of those periods plus the
    controller's ``set_x``, ``set_y`` [m], ``set_fn`` [N] (NaN outside settling and
    tracking) and ``control_phase``.

    Parameters
    ----------
    rec : a :func:`sweep_lanes` record
    plant_columns : run-file columns of exactly the periods of ``rec.trace`` (N rows)
    origin : (x_t, y_t) [m] of the phantom point under the base axis (``pass_x`` =
        origin x; ``line_x`` = lane x + origin x)
    name : file-name stem

    Returns
    -------
    list of :class:`LaneRun` (file name ``<name>-l<k>-F<F>-r<r>.csv``, ``info`` filled;
    ``.record`` the :class:`RunData`), lanes with no rows left out.
    """
    tr = rec.trace
    n = tr.t.size
    cols = dict(plant_columns)
    bad = [k for k, v in cols.items() if len(v) != n]
    if bad:
        raise ValueError(f"plant columns {bad[:3]} have not the trace's {n} rows")
    cols["set_x"] = tr.target[:, 0]
    cols["set_y"] = tr.target[:, 1]
    cols["set_fn"] = np.where(tr.target_kind == 3, tr.target[:, 2], np.nan)
    cols["control_phase"] = tr.phase.astype(np.int64)
    out = []
    for i, tag in enumerate(rec.plan.tags):
        rows = tr.lane == i
        if not rows.any():
            continue
        fname = f"{name}-l{i + 1:02d}-F{tag.force:g}-r{tag.repeat}.csv"
        info = RunInfo(name=fname, probe="continuum", scenario=scenario_name(tag.force), repeat=tag.repeat,
                       pass_x=float(origin[0]), line_x=float(tag.x + origin[0]))
        out.append(LaneRun({k: np.asarray(v)[rows] for k, v in cols.items()}, info))
    return out
