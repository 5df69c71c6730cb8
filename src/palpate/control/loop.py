"""The closed loop in one process: a controller and a plant stepped at a fixed period.

The plant is anything with :class:`Plant`'s ``step``: the twin (``palpate.sim.plant``,
wired up by the app), a test spring, or a remote pump and sensor. A lost sample (the
plant returns ``None`` readings) gives the controller no update; its watchdog is ticked
every period, so a silence longer than ``settings.watchdog`` vents. Every loop is
bounded in count (``max_time / dt`` steps).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .controller import HybridController, Phase

__all__ = ["Plant", "LoopTrace", "run_loop"]


class Plant(Protocol):
    """What the loop steps: apply ``command`` (3,) [Pa] for ``dt`` [s], then read.

    Returns (t [s], base reading (6,) [N, N·m] or None, pressures (3,) [Pa] or None);
    None readings are a lost sample."""

    def step(self, command: np.ndarray, dt: float) -> tuple[float, np.ndarray | None, np.ndarray | None]:
        ...


@dataclass(frozen=True)
class LoopTrace:
    """The loop's record, one row per period (N rows). Base frame, SI.

    t (N,) [s]; command (N, 3) [Pa] sent after the step; phase (N,) int; flags (N,) int;
    target (N, 3) and target_kind (N,) (2: the third column is z* [m], 3: F_n* [N]);
    contact (N, 3) [m] and force (N,) [N] the controller's estimate; lane (N,);
    received (N,) bool (False: the sample was lost); step_ns (N,) the controller's compute
    time per received sample [ns] (0 where none ran).
    """

    t: np.ndarray
    command: np.ndarray
    phase: np.ndarray
    flags: np.ndarray
    target: np.ndarray
    target_kind: np.ndarray
    contact: np.ndarray
    force: np.ndarray
    lane: np.ndarray
    received: np.ndarray
    step_ns: np.ndarray

    @property
    def vented(self) -> bool:
        return bool(np.any(self.phase == int(Phase.VENTED)))


def run_loop(controller: HybridController, plant: Plant, *, dt: float, max_time: float,
             lost=None, after: float = 0.05, on_step=None, t0: float = 0.0) -> LoopTrace:
    """Step ``plant`` and ``controller`` every ``dt`` [s] until the sweep is done or vented
    (and ``after`` [s] more, so the trace shows the venting), at most ``max_time`` [s].

    ``lost(k) -> bool`` marks sample ``k`` as lost (a dropped packet); ``on_step(k)`` is
    called after each period (progress); ``t0`` [s] is the plant's clock at the start (the
    watchdog's reference before the first sample: a plant already run reads later times).
    """
    if not dt > 0 or not max_time > 0:
        raise ValueError(f"dt ({dt} s) and max_time ({max_time} s) must be positive")
    n = int(np.ceil(max_time / dt))
    rows = {k: [] for k in ("t", "command", "phase", "flags", "target", "kind", "contact", "force",
                            "lane", "received", "ns")}
    cmd = controller.command.copy()
    end_at = None
    controller.start(t0)
    for k in range(n):
        t, base, pres = plant.step(cmd, dt)
        got = base is not None and pres is not None and not (lost is not None and lost(k))
        ns = 0
        out = controller.tick(t)
        if got and out is None:
            t0 = time.perf_counter_ns()
            out = controller.update(t, base, pres)
            ns = time.perf_counter_ns() - t0
        if out is not None:
            cmd = out.command
        rows["t"].append(t)
        rows["command"].append(cmd.copy())
        rows["phase"].append(int(controller.phase))
        rows["flags"].append(0 if out is None else int(out.flags))
        rows["target"].append(np.full(3, np.nan) if out is None else out.target)
        rows["kind"].append(0 if out is None else out.target_kind)
        rows["contact"].append(np.full(3, np.nan) if out is None else out.contact)
        rows["force"].append(np.nan if out is None else out.force)
        rows["lane"].append(controller.lane)
        rows["received"].append(got)
        rows["ns"].append(ns)
        if on_step is not None:
            on_step(k + 1)
        if end_at is None and controller.phase in (Phase.DONE, Phase.VENTED):
            end_at = t + after
        if end_at is not None and t >= end_at:
            break
    return LoopTrace(np.array(rows["t"]), np.array(rows["command"]), np.array(rows["phase"]),
                     np.array(rows["flags"]), np.array(rows["target"], dtype=float),
                     np.array(rows["kind"]), np.array(rows["contact"], dtype=float),
                     np.array(rows["force"], dtype=float), np.array(rows["lane"]),
                     np.array(rows["received"]), np.array(rows["ns"], dtype=np.int64))
