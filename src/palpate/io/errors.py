"""Errors raised by the file readers and writers of :mod:`palpate.io`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["RunFileError", "OutputExistsError", "OutputWriteError", "RowProblem"]


@dataclass(frozen=True)
class RowProblem:
    """One bad cell or row of a CSV file.

    Attributes
    ----------
    line
        1-based line number in the file (the header is line 1 unless blank lines precede it).
    row
        1-based data row (the first row after the header is data row 1).
    column
        Column name, or ``None`` when the problem concerns the whole row.
    message
        What was wrong and what was expected.
    """

    line: int
    row: int
    column: str | None
    message: str

    def describe(self, source: str | Path | None = None) -> str:
        """``"<file>: line L (data row R), column 'c': <message>"``."""
        where = f"line {self.line} (data row {self.row})"
        if self.column is not None:
            where += f", column {self.column!r}"
        head = f"{source}: " if source is not None else ""
        return f"{head}{where}: {self.message}"

    def __str__(self) -> str:
        return self.describe()


class RunFileError(ValueError):
    """A run or estimate CSV that cannot be used.

    The message names the file and, where it applies, the line number, the 1-based data
    row and the column, and says what was expected.

    Attributes
    ----------
    path
        The file, or ``None`` for in-memory text.
    problems
        Every bad cell/row found (may be empty for file-level problems such as a
        missing column); the first one is the one in the message.
    """

    def __init__(self, message: str, path: str | Path | None = None,
                 problems: list[RowProblem] | None = None):
        super().__init__(message)
        self.path = Path(path) if path is not None else None
        self.problems = list(problems or [])

    @property
    def line(self) -> int | None:
        """Line number of the first problem, if any."""
        return self.problems[0].line if self.problems else None

    @property
    def row(self) -> int | None:
        """1-based data row of the first problem, if any."""
        return self.problems[0].row if self.problems else None

    @property
    def column(self) -> str | None:
        """Column of the first problem, if any."""
        return self.problems[0].column if self.problems else None


class OutputExistsError(FileExistsError):
    """The output file exists and ``force`` was not given; nothing was written."""

    def __init__(self, path: str | Path, hint: str = "pass force=True to overwrite it"):
        self.path = Path(path)
        super().__init__(f"{self.path}: output file already exists; {hint}")

    def __str__(self) -> str:  # FileExistsError would print "[Errno None] ..." otherwise
        return self.args[0]


class OutputWriteError(OSError):
    """An output file could not be written (its folder is read-only, missing or not a real
    file system, the disk is full …); the message names the user's path, never the
    temporary file the writer used."""

    def __init__(self, path: str | Path, err: OSError):
        super().__init__(err.errno, err.strerror)
        self.path = Path(path)
        self.message = f"{self.path}: cannot write the output file: {err.strerror or err}"

    def __str__(self) -> str:
        return self.message


class OutputDirectoryError(FileExistsError):
    """The output directory already holds files and ``force`` was not given."""
