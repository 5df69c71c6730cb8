"""``palpate estimate``'s job in the library: the batch estimator over a run, and a run file
in, the estimator output (and shapes) out.

:func:`estimate_file` is public as :func:`palpate.estimate_file`; :func:`estimate_run`
runs the batch kernel over the good rows of a run in memory.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..config import RobotConfig
from ..io.atomic import check_writable
from ..io.estimates import write_estimate, write_shape
from ..io.plausibility import (
    PressureUnitWarning,
    base_wrench_notes,
    pressure_notes,
    tally_base_wrench,
    tally_pressures,
    warn_notes,
)
from ..io.runs import RunData, read_run
from ..io.table import check_input_file
from ..notices import NoticeKind, Notices
from ..rod.state import Status
from . import stream
from .kernel import (
    DEFAULT_CHUNK,
    EstimateSummary,
    RunEstimate,
    estimate_run,
    load_kernel,
    resolve_robot,
    status_name,
)

__all__ = ["EstimateSummary", "RunEstimate", "estimate_run", "estimate_file", "status_name",
           "DEFAULT_CHUNK"]

def estimate_file(run_path: str | Path, out_path: str | Path | None,
                  robot: RobotConfig | str | Path = "stiff-flop", *,
                  shape_path: str | Path | None = None, shape_points: int = 51,
                  rtol: float | None = None, atol: float | None = None,
                  skip_bad_rows: bool = False, force: bool = False,
                  pressure_unit: str = "Pa", keep_columns: bool = False,
                  tip_frame: bool = False, chunk_size: int = DEFAULT_CHUNK,
                  progress: Callable[[int, int], None] | None = None,
                  warm_up: bool | None = None, estimator: Callable | None = None,
                  uncertainty: bool = False,
                  covariance_path: str | Path | None = None, smoothing: str = "none",
                  smooth_lag: float | None = None) -> EstimateSummary:
    """Estimate a whole run file and write the estimator output.

    Parameters
    ----------
    run_path
        Run CSV (``docs/file-formats.md``).
    out_path
        Estimator output CSV; ``None`` writes nothing (dry run).
    robot
        Config, TOML path or built-in name (default ``stiff-flop``).
    shape_path
        Also write backbone shapes (``.npz`` with ``s`` (M,), ``shape`` (N,M,3), ``t``,
        ``status``).
    shape_points
        M, points per shape (used only with ``shape_path``).
    rtol, atol
        Integrator tolerances (``None``: kernel defaults).
    skip_bad_rows
        Mark rows with bad input (status ``BAD_INPUT``, NaN results) instead of failing.
    force
        Replace existing output files.
    pressure_unit
        Unit of the run file's pressure columns.
    keep_columns
        Copy every run column except ``t`` into the output, untouched, after the
        estimator columns (a clashing name gets an ``input_`` prefix).
    tip_frame
        Add the tip frame R(l_m) as columns ``r11 … r33``.
    chunk_size, progress
        See :func:`estimate_run`.
    warm_up
        Load the compiled kernel first, while the run file is read (on another thread),
        and time that as ``startup_time``; None: when ``estimator`` is None (the
        compiled kernel: a stand-in has nothing to load).
    estimator
        Replaces :func:`palpate.rod.estimate` (same signature and result fields).
    uncertainty, covariance_path, smoothing, smooth_lag
        Add the σ columns (:data:`palpate.io.columns.UNCERTAINTY_COLUMNS`); write the
        per-sample covariance as Parquet (:mod:`palpate.io.covariance`); smooth the
        estimates over time (``kalman``, ``rts``; lag at most ``smooth_lag`` samples);
        see :mod:`palpate.filtering.runs`. Need the robot's ``[noise]`` table.

    Returns
    -------
    EstimateSummary

    Raises
    ------
    OutputExistsError
        An output exists and ``force`` is false; checked before any work is done.
    RunFileError, palpate.config.ConfigError, palpate.units.UnitError
        Bad run file, robot config or unit.

    Warns
    -----
    PlausibilityWarning
        The pressures look like they were given in the wrong unit, or a base reading is
        beyond what the robot can carry (see :mod:`palpate.io.plausibility`).
    """
    t_start = time.perf_counter()
    # Fail before the (possibly long) estimation, and before the kernel loads, rather than after it.
    check_input_file(run_path, "run file")
    if out_path is not None:
        check_writable(out_path, force)
    if covariance_path is not None:
        check_writable(covariance_path, force)
    if shape_path is not None:
        check_writable(shape_path, force)
        if shape_points < 2:
            raise ValueError(f"shape_points must be at least 2, got {shape_points}")
    robot = resolve_robot(robot)
    if (out_path is not None and shape_path is None and not keep_columns and not uncertainty
            and smoothing == "none" and covariance_path is None and estimator is None
            and Path(run_path).suffix.lower() == ".csv" and Path(run_path).stat().st_size >= stream.STREAM_MIN_BYTES):
        # larger than memory may be: block by block, the same bytes (docs/numerics.md)
        streamed = stream.estimate_file_blocks(run_path, out_path, robot, rtol=rtol, atol=atol,
                                               pressure_unit=pressure_unit, tip_frame=tip_frame, force=force,
                                               progress=progress, block_bytes=stream.BLOCK_BYTES)
        if streamed is not None:
            return streamed
    preload = 0.0
    if warm_up is None:
        warm_up = estimator is None
    if warm_up:
        # pyarrow parses the file without the GIL: read it while numba loads the kernel
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(1) as pool:
            reading = pool.submit(read_run, run_path, skip_bad_rows=skip_bad_rows, pressure_unit=pressure_unit)
            t_up = time.perf_counter()
            load_kernel(robot)
            preload = time.perf_counter() - t_up
            run = reading.result()
    else:
        run = read_run(run_path, skip_bad_rows=skip_bad_rows, pressure_unit=pressure_unit)
    res = estimate_run(run, robot, rtol=rtol, atol=atol,
                       shape_points=shape_points if shape_path is not None else 0,
                       chunk_size=chunk_size, progress=progress, estimator=estimator)
    res = replace(res, startup_time=res.startup_time + preload)
    extra = run.passthrough() if keep_columns else None
    if uncertainty or smoothing != "none" or covariance_path is not None:
        extra = apply_uncertainty(run, robot, res, extra, uncertainty=uncertainty, smoothing=smoothing,
                                  lag=smooth_lag, covariance_path=covariance_path, force=force,
                                  rtol=rtol, atol=atol, chunk_size=chunk_size)

    codes, counts = np.unique(res.status, return_counts=True)
    names = {int(c): status_name(int(c)) for c in codes}
    if out_path is not None:
        write_estimate(
            out_path, run.t, res.contact, res.tip_wrench, res.status,
            status_names=names,
            tip_frame=res.tip_frame if tip_frame else None,
            extra=extra, force=force)
    if shape_path is not None:
        write_shape(shape_path, res.shape_s, res.shape, t=run.t, status=res.status, force=force)
    valid = run.valid
    src = str(run_path)
    no_root = int(np.count_nonzero(res.status[valid] == int(Status.NO_STRETCH_ROOT)))
    notes = Notices.wrap(NoticeKind.INPUT, run.notes) + Notices.wrap(NoticeKind.PLAUSIBILITY, warn_notes(
        pressure_notes(tally_pressures(run.pressures[valid], no_root=no_root), unit=pressure_unit, source=src,
                       robot=robot), PressureUnitWarning))
    notes += Notices.wrap(NoticeKind.PLAUSIBILITY, warn_notes(base_wrench_notes(tally_base_wrench(
        run.base_wrench[valid], robot, rows=np.flatnonzero(valid) + 1, lines=np.asarray(run.lines)[valid]),
        robot, source=src)))
    return EstimateSummary(
        n_samples=run.n_samples,
        n_estimated=int(np.count_nonzero(run.valid)),
        status_counts={names[int(c)]: int(k) for c, k in zip(codes, counts)},
        elapsed=time.perf_counter() - t_start,
        estimate_time=res.estimate_time,
        output=Path(out_path) if out_path is not None else None,
        shape_output=Path(shape_path) if shape_path is not None else None,
        problems=tuple(p.describe(run.path) for p in run.problems),
        startup_time=res.startup_time,
        warnings=notes,
    )


def apply_uncertainty(run: RunData, robot: RobotConfig, res, extra, *, uncertainty: bool, smoothing: str,
                      lag, covariance_path, force: bool, rtol, atol, chunk_size: int):
    """Glue for :func:`estimate_file`: smooth ``res`` in place, write the covariance,
    return the extra output columns (σ columns first when ``uncertainty``)."""
    from ..filtering.runs import estimate_run_uncertainty

    ru = estimate_run_uncertainty(run, robot, rtol=rtol, atol=atol, smoothing=smoothing, lag=lag,
                                  chunk_size=chunk_size)
    if smoothing != "none":
        ok = res.status == 0  # a failed sample stays NaN: smoothing does not fill it in
        res.contact[ok] = ru.values[ok, :3]
        res.tip_wrench[ok] = ru.values[ok, 3:]
    if covariance_path is not None:
        from ..io.covariance import write_covariance

        write_covariance(covariance_path, run.t, ru.cov, res.status, force=force)
    cols: dict[str, object] = ru.columns() if uncertainty else {}
    if extra:
        cols.update(extra)
    return cols
