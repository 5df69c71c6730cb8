"""An on-disk cache of a study's simulated runs (``palpate study --cache DIR``).

The simulation is most of a phantom's cost (docs/study.md), and its runs depend only on
the phantom, the robot, the run's spec, the twin seed and the noise switch: re-imaging
the same phantoms with other imaging settings (a detector under development, a
threshold calibration) need not simulate them again. Each run is one ``.npz`` named by
the SHA-256 of everything that fixes it, written atomically (temporary file, then
rename), so workers that share a directory never read a half-written entry. A cache
entry that cannot be read is ignored and simulated again, never trusted.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["run_key", "load_run", "save_run", "simulate_specs"]

#: bump when the stored layout changes
_LAYOUT = 1


def run_key(phantom: dict[str, Any], robot: dict[str, Any], spec, seed: int, noise: bool,
            version: str) -> str:
    """Hex SHA-256 of everything that fixes one simulated run (JSON, sorted keys)."""
    blob = json.dumps({"layout": _LAYOUT, "phantom": phantom, "robot": robot,
                       "spec": [spec.file, spec.scenario, spec.repeat, spec.probe,
                                float(spec.line_x), list(spec.seed_key), spec.indentation],
                       "seed": int(seed), "noise": bool(noise), "version": version},
                      sort_keys=True, default=float)
    return hashlib.sha256(blob.encode()).hexdigest()


def load_run(cache: str | os.PathLike, key: str, spec):
    """The cached :class:`~palpate.sim.runs.RunResult` of ``key``, or None."""
    from ..sim.runs import RunResult

    path = Path(cache) / f"{key}.npz"
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            names = json.loads(str(z["__names__"]))
            info = json.loads(str(z["__info__"]))
            cols = {n: z[f"c{i}"] for i, n in enumerate(names)}
    except (OSError, ValueError, KeyError):
        return None
    return RunResult(spec, cols, info, [])


def save_run(cache: str | os.PathLike, key: str, res) -> None:
    """Store a run under ``key`` (atomic: a temporary file renamed into place)."""
    d = Path(cache)
    d.mkdir(parents=True, exist_ok=True)
    names = list(res.columns)
    arrays = {f"c{i}": np.asarray(res.columns[n]) for i, n in enumerate(names)}
    fd, tmp = tempfile.mkstemp(dir=d, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, __names__=json.dumps(names), __info__=json.dumps(res.info, default=float),
                     **arrays)
        os.replace(tmp, d / f"{key}.npz")
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def simulate_specs(phantom, robot, run_specs, seed: int, noise: bool,
                   robot_dict: dict[str, Any], cache: str | None = None) -> list:
    """Simulate ``run_specs`` on ``phantom`` (a :class:`~palpate.sim.PhantomConfig`) with
    the twin seed ``seed``, reading and filling the cache directory ``cache`` if given.

    Returns the :class:`~palpate.sim.runs.RunResult` of each spec, in order.
    """
    import warnings

    from .._version import __version__
    from ..sim import ContactLaw, SimulationWarning, simulate_continuum_run, simulate_rigid_run
    from ..sim.phantom import RIGID_SCENARIO

    law = None
    pdict = phantom.to_dict() if cache else None
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)
        for rs in run_specs:
            key = run_key(pdict, robot_dict, rs, seed, noise, __version__) if cache else None
            res = load_run(cache, key, rs) if cache else None
            if res is None:
                if rs.scenario == RIGID_SCENARIO:
                    res = simulate_rigid_run(phantom, rs, seed=seed, noise=noise)
                else:
                    law = law or ContactLaw.from_phantom(phantom, robot.tip.sphere_radius)
                    res = simulate_continuum_run(robot, phantom, rs, seed=seed, noise=noise, law=law)
                if cache:
                    save_run(cache, key, res)
            out.append(res)
    return out
