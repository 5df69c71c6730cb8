"""``palpate simulate``: simulate the paper's probing experiment and write it to a directory.

:func:`simulate_experiment` is the job: :func:`palpate.sim.run_experiment` simulates,
this module writes one CSV per run and ``manifest.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from ..config import RobotConfig
from ..io.atomic import write_atomic
from ..io.errors import OutputDirectoryError
from ..io.manifest import manifest_json
from ..io.table import write_table
from ..sim import RIGID_SCENARIO, PhantomConfig, RunResult, run_experiment
from .cli.argtypes import add_reality_option, int_at_least
from .cli.errors import EXIT_OK, print_warning
from .cli.progress import ProgressBar

__all__ = ["NAME", "HELP", "configure", "run", "ExperimentResult", "simulate_experiment"]

NAME = "simulate"
HELP = "simulate probing runs with the digital twin"
DESCRIPTION = (
    "Simulate the probing experiment of Sadati et al. (RA-L 2020) with the digital "
    "twin: a STIFF-FLOP appendage (or the rigid probe, scenario IV) sliding over a "
    "silicone phantom with an embedded nut. Writes one CSV per run and "
    "DIR/manifest.json, with ground-truth columns. The same --seed gives the same "
    "files bit for bit. See docs/simulator.md.")


@dataclass
class ExperimentResult:
    """What :func:`simulate_experiment` wrote.

    Attributes
    ----------
    out_dir : the directory
    manifest : the manifest as written (``out_dir / "manifest.json"``), as a dict
    files : run files written, in manifest order
    summary : counts over all runs (samples, invalid, solver failures, saturated, off the
        block, runs without contact)
    warnings : one line per problem met (no contact, off the block, ...)
    elapsed : wall time [s]
    runs : the :class:`~palpate.sim.RunResult` of each run (columns in memory)
    """

    out_dir: Path
    manifest: dict
    files: list[Path]
    summary: dict
    warnings: list[str] = field(default_factory=list)
    elapsed: float = 0.0
    runs: list[RunResult] = field(default_factory=list, repr=False)


def _check_out_dir(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"{out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise OutputDirectoryError(
            f"{out}: the output directory exists and is not empty; pass force=True "
            "to overwrite its run files and manifest")


def _stale_files(out: Path) -> list[Path]:
    """Run files listed by an old manifest in ``out`` (removed when forcing)."""
    m = out / "manifest.json"
    try:
        old = json.loads(m.read_text())
        return [out / r["file"] for r in old.get("runs", []) if isinstance(r, dict)
                and isinstance(r.get("file"), str) and "/" not in r["file"]]
    except (OSError, ValueError, AttributeError):
        return []


def simulate_experiment(out_dir, scenarios=("I", "II", "III", "IV"), repeats: int = 3,
                        passes: int = 1, seed: int = 0, noise: bool = True,
                        phantom: PhantomConfig | str | Path | None = None,
                        robot: RobotConfig | str | Path | None = None, progress: bool = True,
                        force: bool = False, variation: bool = True,
                        workers: int | None = 1, reality=None) -> ExperimentResult:
    """Simulate the paper's probing experiment and write it to ``out_dir``.

    Parameters
    ----------
    out_dir : directory for the run CSVs and ``manifest.json`` (created if missing)
    progress : show a progress bar (rich, on stderr)
    force : overwrite the run files and manifest of a non-empty ``out_dir``
    scenarios, repeats, passes, seed, noise, phantom, robot, variation, workers, reality
        See :func:`palpate.sim.run_experiment`.

    Returns
    -------
    ExperimentResult

    Raises
    ------
    OutputDirectoryError
        ``out_dir`` is not empty and ``force`` is false (checked before simulating).
    ConfigError, SimulationInputError
        See :func:`palpate.sim.run_experiment`.
    """
    t_start = time.perf_counter()
    out = Path(out_dir)
    _check_out_dir(out, force)
    bar = ProgressBar("always" if progress else "never", width=24)
    try:
        def tick(done: int, total: int, what: str) -> None:
            bar.update(done, total, description=what)

        exp = run_experiment(scenarios, repeats, passes, seed, noise, phantom, robot, variation,
                             progress=tick, workers=workers, reality=reality)
        bar.finish()
    finally:
        bar.close()

    out.mkdir(parents=True, exist_ok=True)
    if force:
        keep = {r.spec.file for r in exp.runs}
        for p in _stale_files(out):
            if p.name not in keep and p.is_file():
                p.unlink()
    files = [write_table(out / r.spec.file, r.columns, force=True) for r in exp.runs]
    text = manifest_json(exp.manifest)
    write_atomic(out / "manifest.json", text)
    return ExperimentResult(out, json.loads(text), files, exp.summary, exp.warnings,
                            time.perf_counter() - t_start, exp.runs)


# --------------------------------------------------------------------------- command

def configure(p: argparse.ArgumentParser) -> None:
    positive = int_at_least(1, "positive")
    p.add_argument("--out", "-o", required=True, metavar="DIR",
                   help="output directory (created; must be empty unless --force)")
    p.add_argument("--scenarios", nargs="+", default=["I", "II", "III", RIGID_SCENARIO],
                   metavar="S", help="scenarios to run: I II III (continuum appendage, keys "
                   "of the phantom config) and IV (rigid probe) (default: I II III IV)")
    p.add_argument("--repeats", type=positive, default=3, metavar="N",
                   help="repeats of each scenario and pass (default %(default)s)")
    p.add_argument("--passes", type=positive, default=1, metavar="N",
                   help="lateral passes per scenario, spaced setup.pass_spacing apart and "
                   "centred on the nodule, for 2D maps (default %(default)s)")
    p.add_argument("--seed", type=int_at_least(0, "non-negative"), default=0, metavar="S",
                   help="random seed (default %(default)s)")
    p.add_argument("--no-noise", dest="noise", action="store_false",
                   help="ideal sensors: no noise, bias, drift or quantisation")
    p.add_argument("--no-variation", dest="variation", action="store_false",
                   help="no run-to-run variation of the set-up (pressures, seating, start)")
    p.add_argument("--phantom", default="phantom", metavar="PHANTOM.toml",
                   help="phantom/experiment config: a TOML file or a built-in name "
                   "(default %(default)s, the paper's set-up)")
    p.add_argument("--robot", default="stiff-flop", metavar="ROBOT.toml",
                   help="robot config: a TOML file or a built-in name (default %(default)s)")
    add_reality_option(p)
    p.add_argument("--force", action="store_true",
                   help="overwrite the run files and manifest in a non-empty DIR")
    p.add_argument("--workers", type=positive, default=None, metavar="N",
                   help="processes simulating runs side by side (default: every core); the "
                   "files are the same whatever N")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar, no summary")


def run(args: argparse.Namespace) -> int:
    """Run ``palpate simulate``; 0 whenever the files were written.

    Problems of the data (a run without contact, invalid samples) are printed as warnings
    on stderr and counted in the manifest.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = simulate_experiment(
            args.out, scenarios=tuple(args.scenarios), repeats=args.repeats,
            passes=args.passes, seed=args.seed, noise=args.noise, phantom=args.phantom,
            robot=args.robot, progress=not args.quiet, force=args.force,
            variation=args.variation, workers=args.workers, reality=args.reality)
    for w in caught:
        print_warning(w.message)
    if not args.quiet:
        s = res.summary
        print(f"wrote {s['runs']} runs ({s['samples']} samples) and manifest.json to "
              f"{res.out_dir} in {res.elapsed:.1f} s")
        print(f"invalid samples: {s['invalid_samples']} (solver failures "
              f"{s['solver_failures']}, saturated {s['saturated_samples']}, off the block "
              f"{s['off_phantom_samples']}); runs without contact: "
              f"{s['runs_without_contact']}")
    sys.stdout.flush()
    return EXIT_OK
