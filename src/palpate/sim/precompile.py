"""Compile the digital twin's kernels ahead of a first ``palpate simulate`` or ``demo``.

:func:`palpate.rod.precompile.precompile` fills numba's cache with the estimator's and
the shooting solver's kernels; the twin adds its contact law (the compiled kernel, the
embedded nut's inner solve and the law's C form for the shooting solver), ~11.6 s of
CPU that a first simulation would otherwise spend compiling, in every worker process
(docs/numerics.md, "The first run"). ``make install`` runs both.
"""

from __future__ import annotations

import time

__all__ = ["precompile"]


def precompile() -> float:
    """Compile (or load) the twin's kernels by simulating one short continuum run and
    one rigid-probe run of the shipped phantom (nothing is written). Returns the
    seconds it took."""
    import warnings

    from ..config import load_robot
    from .phantom import load_phantom
    from .runs import RunSpec, SimulationWarning, simulate_continuum_run, simulate_rigid_run

    t0 = time.perf_counter()
    robot = load_robot("stiff-flop")
    ph = load_phantom()
    ph = ph.model_copy(update={"setup": ph.setup.model_copy(update={"duration": 0.2})})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)  # 0.2 s never reaches the tissue
        simulate_continuum_run(robot, ph, RunSpec("I-r1-x0.csv", "I", 1, "continuum", 0.0,
                                                  (1, 1, 0, 0)))
        simulate_rigid_run(ph, RunSpec("IV-r1-d0.8.csv", "IV", 1, "rigid", 0.0, (4, 1, 0, 1),
                                       8e-4))
    return time.perf_counter() - t0
