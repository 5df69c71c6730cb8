"""An experiment on disk: ``manifest.json`` and its run files, read into run records.

:func:`read_experiment` reads the manifest (strictly: an unusable manifest raises) and
each run file it lists with :func:`~palpate.io.runs.read_run`, with the manifest's facts
of the run (:class:`~palpate.io.runs.RunInfo`). Nothing here stops at the first bad run:
a missing file or missing columns become :class:`~palpate.notices.Notices`, and the rest
is still read.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..notices import NoticeKind, Notices
from .errors import RunFileError
from .manifest import Manifest, ManifestRun, read_manifest
from .runs import RunData, RunInfo, read_run

__all__ = ["Experiment", "read_experiment", "run_info", "with_slider"]


@dataclass(frozen=True)
class Experiment:
    """A manifest and the run records read from it.

    Attributes
    ----------
    manifest : the validated manifest
    path : the ``manifest.json`` it was read from (None: built in memory)
    runs : the runs that could be read, in manifest order
    warnings : :class:`~palpate.notices.Notices` of what was skipped or assumed
    """

    manifest: Manifest
    path: Path | None
    runs: tuple[RunData, ...]
    warnings: Notices = Notices()

    def __post_init__(self) -> None:
        object.__setattr__(self, "warnings", Notices(self.warnings))


def run_info(entry: ManifestRun, source: Path | None = None) -> RunInfo:
    """The :class:`RunInfo` of a manifest run entry."""
    return RunInfo(name=entry.file, probe=entry.probe, scenario=entry.scenario,
                   repeat=entry.repeat, pass_x=entry.pass_x, line_x=entry.line_x,
                   indentation=entry.indentation, source=source)


def with_slider(run: RunData, speed: float | None) -> tuple[RunData | None, Notices]:
    """``run`` with a slider position: its own, else ``s_y = V_y (t - t0)`` (and a notice
    that says so); None (said) when it has none and no speed is known."""
    if run.slider_y is not None:
        return run, Notices()
    if speed is None:
        return None, Notices.one(NoticeKind.RUN_SKIPPED, f"{run.name}: no slider_y column and no slider_speed "
                                 "in the manifest or settings to reconstruct it; skipped", run=run.name)
    return replace(run, slider_y=speed * (run.t - run.t[0])), Notices.one(
        NoticeKind.ASSUMED, f"{run.name}: no slider_y column; used s_y = V_y (t - t0) with V_y = "
        f"{1e3 * speed:.2f} mm/s", run=run.name)


def read_experiment(manifest_path: str | Path, *, slider_speed: float | None = None,
                    progress=None) -> Experiment:
    """Read a manifest and its run files.

    Parameters
    ----------
    manifest_path : ``manifest.json`` or its directory
    slider_speed : V_y [m/s] for runs without a ``slider_y`` column (default: the
        manifest's ``slider_speed``)
    progress : called with each run's name after it is read

    Returns
    -------
    Experiment
        Rows with a bad cell are kept, marked ``bad`` (their values NaN) and counted in
        a warning; a run that cannot be read at all is skipped with a warning.

    Raises
    ------
    ManifestError
        The manifest itself cannot be used (missing, not JSON, a missing or bad key).
    """
    mpath = Path(manifest_path)
    if mpath.is_dir():
        mpath = mpath / "manifest.json"
    man, man_notes = read_manifest(mpath)
    notes = Notices.wrap(NoticeKind.INPUT, man_notes)
    speed = slider_speed or man.slider_speed
    runs: list[RunData] = []
    for i, entry in enumerate(man.runs):
        path = mpath.parent / entry.file
        try:
            run = read_run(path, skip_bad_rows=True, info=run_info(entry, path))
        except RunFileError as err:
            notes += Notices.one(NoticeKind.RUN_SKIPPED, f"run {entry.file} (manifest runs.{i}): {err}; skipped",
                                 run=entry.file)
        else:
            notes += Notices.wrap(NoticeKind.INPUT, run.notes, run=entry.file)
            n_bad = int(np.count_nonzero(run.bad & (run.sim_status == 0 if run.sim_status is not None
                                                    else True)))
            if run.problems:
                notes += Notices.one(NoticeKind.SAMPLES_EXCLUDED, f"{entry.file}: {n_bad} row(s) with a bad cell "
                                     f"read as NaN (excluded); first: {run.problems[0].describe(entry.file)}",
                                     run=entry.file, samples=n_bad)
            run, more = with_slider(run, speed)
            notes += more
            if run is not None:
                runs.append(run)
        if progress:
            progress(entry.file)
    return Experiment(man, mpath, tuple(runs), notes)
