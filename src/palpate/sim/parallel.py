"""The runs of an experiment, simulated one after the other or on several processes.

A run is a pure function of the robot, the phantom, its :class:`~palpate.sim.runs.RunSpec`
and the seed (:mod:`palpate.sim.runs`), so the runs are independent and the worker count
changes nothing in the numbers: each run is simulated whole by one process, exactly as the
serial loop would, and the results come back in the order of the specs.

Workers are started with ``spawn`` (a fresh interpreter, safe whatever threads the caller
runs, e.g. a progress bar) and each loads the compiled kernels from numba's cache, or
compiles them if the cache is cold.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from ..config import RobotConfig
from .phantom import PhantomConfig
from .runs import RunResult, RunSpec, SimulationWarning, simulate_continuum_run, simulate_rigid_run

__all__ = ["available_cores", "resolve_workers", "simulate_runs"]

#: a progress callback gets (run index, samples of that run done)
SampleProgress = Callable[[int, int], None]

# the worker's copy of the experiment (set once per process by _init)
_JOB: dict = {}


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity; at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


def resolve_workers(workers: int | None, n_runs: int) -> int:
    """Processes to use: ``None`` = every available core; never more than the runs.

    Raises
    ------
    ValueError
        ``workers`` is not a positive integer or None.
    """
    if workers is None:
        k = available_cores()
    elif isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer or None (every core), got {workers!r}")
    else:
        k = workers
    return max(1, min(k, n_runs))


def _simulate(robot: RobotConfig, phantom: PhantomConfig, spec: RunSpec, seed: int, noise: bool,
              variation: bool, on_sample: Callable[[int], None] | None) -> RunResult:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)  # kept in the result's warnings
        if spec.probe == "rigid":
            return simulate_rigid_run(phantom, spec, seed=seed, noise=noise, variation=variation,
                                      on_sample=on_sample)
        return simulate_continuum_run(robot, phantom, spec, seed=seed, noise=noise,
                                      variation=variation, on_sample=on_sample)


def _init(robot, phantom, seed, noise, variation, ticks) -> None:
    _JOB.update(robot=robot, phantom=phantom, seed=seed, noise=noise, variation=variation,
                ticks=ticks)


def _work(index: int, spec: RunSpec) -> tuple[int, RunResult, list]:
    """One run in a worker; its other warnings are sent back to be shown by the caller."""
    ticks = _JOB["ticks"]

    def on_sample(k: int) -> None:
        if k % 25 == 0:
            ticks.put((index, k))

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = _simulate(_JOB["robot"], _JOB["phantom"], spec, _JOB["seed"], _JOB["noise"],
                        _JOB["variation"], on_sample)
    return index, res, [(str(w.message), w.category) for w in caught]


def simulate_runs(robot: RobotConfig, phantom: PhantomConfig, specs: Sequence[RunSpec], *,
                  seed: int = 0, noise: bool = True, variation: bool = True, workers: int = 1,
                  progress: SampleProgress | None = None) -> list[RunResult]:
    """Simulate ``specs``; return their results in the order of ``specs``.

    Parameters
    ----------
    robot, phantom, seed, noise, variation : as :func:`palpate.sim.run_experiment`
    specs : the runs (:func:`palpate.sim.plan_runs`)
    workers : processes (1: in this process, one run after the other). The results do
        not depend on it.
    progress : called as ``progress(run index, samples of that run done)`` now and then

    Raises
    ------
    RuntimeError
        A run cannot be simulated (as :func:`palpate.sim.runs.simulate_continuum_run`);
        the runs not yet started are cancelled.
    """
    specs = list(specs)
    if workers <= 1 or len(specs) <= 1:
        out = []
        for i, spec in enumerate(specs):
            cb = None if progress is None else (lambda k, i=i: progress(i, k))
            out.append(_simulate(robot, phantom, spec, seed, noise, variation, cb))
        return out
    ctx = mp.get_context("spawn")
    ticks = ctx.Queue()
    results: list[RunResult | None] = [None] * len(specs)
    # the continuum runs first, the slow scenarios (last in the plan) leading: a long run
    # started late would leave the other processes idle at the end
    order = sorted(range(len(specs)), key=lambda i: (specs[i].probe == "rigid", -i))
    n = phantom.setup.n_samples
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init,
                             initargs=(robot, phantom, seed, noise, variation, ticks)) as pool:
        pending = {pool.submit(_work, i, specs[i]) for i in order}
        try:
            while pending:
                done, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
                _drain(ticks, progress)
                for fut in done:
                    i, res, caught = fut.result()
                    results[i] = res
                    for msg, cat in caught:
                        warnings.warn(msg, cat, stacklevel=2)
                    if progress is not None:
                        progress(i, n)
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise
    return [r for r in results if r is not None]


def _drain(ticks, progress: SampleProgress | None) -> None:
    while True:
        try:
            i, k = ticks.get_nowait()
        except queue.Empty:
            return
        if progress is not None:
            progress(i, k)
