"""``palpate simulate``: the command-line front of :func:`palpate.sim.simulate_experiment`.

Wired into ``palpate.cli`` through :func:`add_simulate_parser` / :func:`run_simulate`;
:data:`USER_ERRORS` lists the exceptions that mean bad user input (one-line error,
exit code 1).
"""

from __future__ import annotations

import argparse
import sys
import warnings

from ..config import ConfigError
from .experiment import OutputDirectoryError, SimulationInputError, simulate_experiment
from .phantom import RIGID_SCENARIO

__all__ = ["add_simulate_parser", "run_simulate", "USER_ERRORS"]

#: bad input: reported by palpate.cli in one line with exit code 1
USER_ERRORS = (ConfigError, OutputDirectoryError, SimulationInputError)


def _int_at_least(low: int, what: str):
    """argparse type: an integer >= ``low``, with an error naming what was expected."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = low - 1
        if v < low:
            raise argparse.ArgumentTypeError(f"expected a {what} integer, got {text!r}")
        return v

    return parse


_positive_int = _int_at_least(1, "positive")
_seed = _int_at_least(0, "non-negative")


def add_simulate_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``simulate`` subcommand to an argparse ``subparsers`` object; return it."""
    p = subparsers.add_parser(
        "simulate",
        help="simulate probing runs with the digital twin",
        description=(
            "Simulate the probing experiment of Sadati et al. (RA-L 2020) with the digital "
            "twin: a STIFF-FLOP appendage (or the rigid probe, scenario IV) sliding over a "
            "silicone phantom with an embedded nut. Writes one CSV per run and "
            "DIR/manifest.json, with ground-truth columns. The same --seed gives the same "
            "files bit for bit. See docs/simulator.md."),
    )
    p.add_argument("--out", "-o", required=True, metavar="DIR",
                   help="output directory (created; must be empty unless --force)")
    p.add_argument("--scenarios", nargs="+", default=["I", "II", "III", RIGID_SCENARIO],
                   metavar="S", help="scenarios to run: I II III (continuum appendage, keys "
                   "of the phantom config) and IV (rigid probe) (default: I II III IV)")
    p.add_argument("--repeats", type=_positive_int, default=3, metavar="N",
                   help="repeats of each scenario and pass (default %(default)s)")
    p.add_argument("--passes", type=_positive_int, default=1, metavar="N",
                   help="lateral passes per scenario, spaced setup.pass_spacing apart and "
                   "centred on the nodule, for 2D maps (default %(default)s)")
    p.add_argument("--seed", type=_seed, default=0, metavar="S",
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
    p.add_argument("--force", action="store_true",
                   help="overwrite the run files and manifest in a non-empty DIR")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar, no summary")
    p.set_defaults(_handler=run_simulate)
    return p


def run_simulate(args: argparse.Namespace) -> int:
    """Run ``palpate simulate``; return the exit code.

    0 whenever the files were written. Problems of the data (a run without contact,
    invalid samples) are printed as warnings on stderr and counted in the manifest.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = simulate_experiment(
            args.out, scenarios=tuple(args.scenarios), repeats=args.repeats,
            passes=args.passes, seed=args.seed, noise=args.noise, phantom=args.phantom,
            robot=args.robot, progress=not args.quiet, force=args.force,
            variation=args.variation)
    for w in caught:
        print(f"palpate: warning: {w.message}", file=sys.stderr)
    if not args.quiet:
        s = res.summary
        print(f"wrote {s['runs']} runs ({s['samples']} samples) and manifest.json to "
              f"{res.out_dir} in {res.elapsed:.1f} s")
        print(f"invalid samples: {s['invalid_samples']} (solver failures "
              f"{s['solver_failures']}, saturated {s['saturated_samples']}, off the block "
              f"{s['off_phantom_samples']}); runs without contact: "
              f"{s['runs_without_contact']}")
    return 0
