"""The batch estimator over one run in memory (:func:`estimate_run`), and what it and the
file job report (:class:`RunEstimate`, :class:`EstimateSummary`); used by
:mod:`.batch` (``palpate estimate``) and :mod:`.stream` (large files, block by block).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import RobotConfig, load_robot
from ..io.runs import RunData
from ..notices import Notices

__all__ = ["DEFAULT_CHUNK", "EstimateSummary", "RunEstimate", "estimate_run", "estimate_samples",
           "load_kernel", "status_name",
           "resolve_robot"]

#: Samples per call of the batch kernel: small enough for a progress bar to move,
#: large enough that the per-call overhead does not matter.
DEFAULT_CHUNK = 4000


@dataclass(frozen=True)
class EstimateSummary:
    """What :func:`estimate_file` did.

    Attributes
    ----------
    n_samples
        Data rows in the run file.
    n_estimated
        Rows handed to the estimator (all except bad input).
    status_counts
        Status name -> number of samples, for every status that occurred.
    elapsed
        Wall time of reading, estimating and writing [s].
    estimate_time
        Time in the estimator alone [s], without ``startup_time``; for a file streamed in
        blocks (where it overlaps the file work) the kernel's CPU seconds over the threads.
    output, shape_output
        Files written.
    problems
        Text of each bad-input problem (``skip_bad_rows``), in file order.
    startup_time
        Time of the warm-up call that loads the compiled kernel [s] (0 without warm-up);
        :func:`estimate_file` reads the run file meanwhile.
    warnings
        :class:`~palpate.notices.Notices`: the reader's (``INPUT``: empty spreadsheet rows
        skipped) and plausibility notices about the input against the robot's working range
        (``PLAUSIBILITY``: a wrong pressure unit, a base reading beyond any load the module
        carries), the latter also issued as
        :class:`~palpate.io.plausibility.PlausibilityWarning`.
    stages
        CPU seconds of each stage where the file was streamed (``parse``, ``estimate``,
        ``format``: summed over the threads); empty otherwise.
    """

    n_samples: int
    n_estimated: int
    status_counts: dict[str, int]
    elapsed: float
    estimate_time: float
    output: Path | None
    shape_output: Path | None = None
    problems: tuple[str, ...] = ()
    startup_time: float = 0.0
    warnings: Notices = field(default_factory=Notices)
    stages: dict[str, float] = field(default_factory=dict)

    @property
    def n_ok(self) -> int:
        return self.status_counts.get("ok", 0)


@dataclass(frozen=True)
class RunEstimate:
    """Per-sample results of :func:`estimate_run`, aligned with the run rows.

    Arrays: ``contact`` (N,3) [m], ``tip_wrench`` (N,6) [N, N·m], ``tip_frame`` (N,3,3),
    ``status`` (N,) int, ``shape`` (N,M,3) [m] or None with arc lengths ``shape_s`` (M,).
    Rows of bad input are NaN with status ``BAD_INPUT``. ``estimate_time`` [s] excludes
    ``startup_time`` [s], the warm-up call.
    """

    contact: np.ndarray
    tip_wrench: np.ndarray
    tip_frame: np.ndarray
    status: np.ndarray
    shape: np.ndarray | None
    shape_s: np.ndarray | None
    estimate_time: float
    startup_time: float = 0.0


def resolve_robot(robot: RobotConfig | str | Path) -> RobotConfig:
    return robot if isinstance(robot, RobotConfig) else load_robot(robot)


def estimate_run(run: RunData, robot: RobotConfig | str | Path = "stiff-flop", *,
                 rtol: float | None = None, atol: float | None = None, shape_points: int = 0,
                 chunk_size: int = DEFAULT_CHUNK,
                 progress: Callable[[int, int], None] | None = None,
                 warm_up: bool = False, estimator: Callable | None = None) -> RunEstimate:
    """Run the batch estimator (:func:`palpate.rod.estimate`) over the good rows of a run.

    Parameters
    ----------
    run
        From :func:`palpate.io.read_run`.
    robot
        Config, TOML path or built-in name.
    rtol, atol, shape_points, chunk_size, progress, warm_up, estimator
        See :func:`estimate_samples`.
    """
    return estimate_samples(robot, run.base_wrench, run.pressures, rows=np.flatnonzero(run.valid),
                            rtol=rtol, atol=atol, shape_points=shape_points, chunk_size=chunk_size,
                            progress=progress, warm_up=warm_up, estimator=estimator)


def estimate_samples(robot: RobotConfig | str | Path, base_raw: np.ndarray, pressures_raw: np.ndarray, *,
                     rows: np.ndarray | None = None, rtol: float | None = None, atol: float | None = None,
                     shape_points: int = 0, chunk_size: int = DEFAULT_CHUNK,
                     progress: Callable[[int, int], None] | None = None,
                     warm_up: bool = False, estimator: Callable | None = None) -> RunEstimate:
    """The one batch road from a rig's raw channels to estimates: the robot's set-up
    tables (:func:`palpate.calibration.setup.raw_to_model`), then the estimator, chunk by
    chunk (``palpate estimate``, ``palpate validate``, the imaging's stage).

    Parameters
    ----------
    robot
        Config, TOML path or built-in name.
    base_raw : (N, 6)
        Raw base F/T channels [N, N·m] (sensor frame; the model's base frame for a robot
        without set-up tables).
    pressures_raw : (N, 3)
        Raw pressure channels [Pa].
    rows
        Indices of the samples to estimate (default: all); the others are NaN with
        status ``BAD_INPUT``.
    rtol, atol
        Integrator tolerances; ``None`` uses the kernel's defaults.
    shape_points
        Number M of backbone points to return per sample (0 = none).
    chunk_size
        Samples per kernel call.
    progress
        Called as ``progress(done, total)`` before the first and after every chunk.
    warm_up
        First estimate one sample and throw it away, so that loading the compiled kernel
        is timed as ``startup_time`` and not as estimation.
    estimator
        Replaces :func:`palpate.rod.estimate` (same signature and result fields).
    """
    from .. import rod  # the kernel pulls in numba: import only when used
    from ..calibration.setup import raw_to_model

    robot = resolve_robot(robot)
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be at least 1, got {chunk_size}")
    n = len(base_raw)
    idx = np.arange(n) if rows is None else np.asarray(rows, dtype=int)
    contact = np.full((n, 3), np.nan)
    wrench = np.full((n, 6), np.nan)
    frame = np.full((n, 3, 3), np.nan)
    status = np.full(n, int(rod.Status.BAD_INPUT), dtype=np.int64)
    shape = np.full((n, shape_points, 3), np.nan) if shape_points else None
    shape_s = None
    kwargs = {}
    if rtol is not None:
        kwargs["rtol"] = rtol
    if atol is not None:
        kwargs["atol"] = atol
    total = idx.size
    t_up = time.perf_counter()
    estimate = estimator or rod.estimate
    if warm_up and total:
        estimate(robot, *raw_to_model(robot, base_raw[idx[:1]], pressures_raw[idx[:1]]), **kwargs)
    startup = time.perf_counter() - t_up
    if progress is not None:
        progress(0, total)
    t0 = time.perf_counter()
    for start in range(0, total, chunk_size):
        sel = idx[start:start + chunk_size]
        # a real rig's set-up tables ([mount], [bias], [pressure]) map the raw channels
        base_w, press = raw_to_model(robot, base_raw[sel], pressures_raw[sel])
        est = estimate(robot, base_w, press, shape_points=shape_points, **kwargs)
        contact[sel] = est.contact
        wrench[sel] = est.tip_wrench
        frame[sel] = est.tip_frame
        status[sel] = est.status
        if shape is not None and est.shape is not None:
            shape[sel] = est.shape
            shape_s = getattr(est, "shape_s", None)
        if progress is not None:
            progress(min(start + chunk_size, total), total)
    if shape is not None and shape_s is None:
        # Nothing was estimated (or the kernel gives no arc lengths): points are
        # evenly spaced along the module.
        shape_s = np.linspace(0.0, robot.module.length, shape_points)
    return RunEstimate(contact, wrench, frame, status, shape, shape_s,
                       time.perf_counter() - t0, startup)


def load_kernel(robot: RobotConfig) -> None:
    """Import and load the compiled batch kernel (the multi-threaded one where a run uses
    it) by estimating a throw-away batch."""
    from .. import rod
    from ..rod.forward import PARALLEL_MIN_SAMPLES as n

    rod.estimate(robot, np.zeros((n, 6)), np.zeros((n, 3)))


def status_name(code: int) -> str:
    """Lower-case name of a status code (``"ok"``, ``"bad_input"``, …)."""
    from ..rod import Status

    return Status.describe(int(code))
