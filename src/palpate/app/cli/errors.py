"""The exit-code table, the exceptions that mean bad user input, and the one error printer.

Exit codes: 0 success; 1 a user error (bad input file, config, unit, setting, an output
that exists without ``--force``), printed as one line without a traceback; 2 wrong usage
(argparse); 3 ``solve`` did not converge; 130 interrupted.
"""

from __future__ import annotations

import re
import sys

from ...config import ConfigError
from ...io.errors import OutputDirectoryError, OutputExistsError, OutputWriteError, RunFileError
from ...io.manifest import ManifestError
from ...units import UnitError

__all__ = ["EXIT_OK", "EXIT_USER_ERROR", "EXIT_USAGE", "EXIT_NOT_CONVERGED", "EXIT_INTERRUPTED",
           "UserError", "user_errors", "print_error", "print_warning", "cli_message"]

EXIT_OK = 0
EXIT_USER_ERROR = 1
EXIT_USAGE = 2
EXIT_NOT_CONVERGED = 3
EXIT_INTERRUPTED = 130


class UserError(Exception):
    """Bad input found by a command itself: printed in one line, exit code 1."""


#: where the layers above io define their user-error classes: (module, class name)
_LAYER_ERRORS = (("palpate.calibration.fit", "CalibrationError"), ("palpate.imaging", "ImagingInputError"),
                 ("palpate.imaging", "ImagingSettingsError"), ("palpate.sim", "SimulationInputError"))


def user_errors() -> tuple[type[BaseException], ...]:
    """Exceptions that mean "the user gave us something we cannot use".

    Reported in one line, exit code 1. Anything else is a bug and keeps its traceback.
    A layer's own error class counts once that layer is imported (an error can only come
    from a module that is loaded): reporting a missing input file must not import the
    kernels.
    """
    found = [UserError, ConfigError, RunFileError, UnitError, OutputExistsError, OutputWriteError,
             ManifestError, OutputDirectoryError, FileExistsError, FileNotFoundError, IsADirectoryError,
             NotADirectoryError, PermissionError]
    for module, name in _LAYER_ERRORS:
        cls = getattr(sys.modules.get(module), name, None)
        if cls is not None:
            found.append(cls)
    return tuple(found)

# The library speaks Python ("pass force=True"); the command line speaks options.
_PYTHON_TO_CLI = (
    (re.compile(r"\bpass force=True\b"), "use --force"),
    (re.compile(r"\bpass skip_bad_rows=True\b"), "use --skip-bad-rows"),
)


def cli_message(msg: object) -> str:
    """One line of CLI wording: several lines joined with '; ', Python options as flags."""
    text = "; ".join(line.strip() for line in str(msg).splitlines() if line.strip())
    for pat, repl in _PYTHON_TO_CLI:
        text = pat.sub(repl, text)
    return text


def print_error(msg: object) -> None:
    """``palpate: error: <msg>`` on stderr, in one line (never wrapped)."""
    print(f"palpate: error: {cli_message(msg)}", file=sys.stderr)


def print_warning(msg: object) -> None:
    """``palpate: warning: <msg>`` on stderr, in one line."""
    print(f"palpate: warning: {cli_message(msg)}", file=sys.stderr)
