"""The one atomic writer: no-clobber file output, for every layer that writes files.

A writer fills a temporary file next to the target and only then moves it into place,
so a crash or Ctrl-C never leaves a half-written output, and readers never see one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

from .errors import OutputExistsError, OutputWriteError

__all__ = ["check_writable", "atomic_output", "write_atomic", "write_bytes_atomic"]


def check_writable(path: str | Path, force: bool = False) -> Path:
    """Fail early, before any long computation, if ``path`` exists and ``force`` is false.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.
    IsADirectoryError
        ``path`` is a directory.
    """
    p = Path(path)
    if p.is_dir():
        raise IsADirectoryError(f"{p}: is a directory, expected an output file name")
    if p.exists() and not force:
        raise OutputExistsError(p)
    return p


@contextlib.contextmanager
def atomic_output(path: str | Path, *, force: bool = False, binary: bool = False,
                  newline: str | None = "") -> Iterator[IO]:
    """Open a temporary file that replaces ``path`` when the ``with`` block succeeds.

    Parameters
    ----------
    path
        Target file. Missing parent directories are created.
    force
        Replace an existing ``path``. Without it an existing file is never touched,
        even if it appears while the temporary file is being written.
    binary
        Open in ``"wb"`` instead of text mode (UTF-8).
    newline
        Passed to :func:`open` in text mode (``""`` for the :mod:`csv` module).

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false (checked before and after writing).
    """
    p = check_writable(path, force)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as err:  # the temporary file's name means nothing to the user
        raise OutputWriteError(p, err) from None
    tmp = Path(tmp_name)
    try:
        if binary:
            f = os.fdopen(fd, "wb")
        else:
            f = os.fdopen(fd, "w", encoding="utf-8", newline=newline)
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        _commit(tmp, p, force)
    except BaseException as err:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        if isinstance(err, OSError) and not isinstance(err, (OutputExistsError, OutputWriteError)) \
                and err.filename in (tmp_name, str(p)):
            raise OutputWriteError(p, err) from None
        raise


def _umask() -> int:
    # Read on each commit, never at import: os.umask can only be read by setting it.
    umask = os.umask(0o022)
    os.umask(umask)
    return umask


def _commit(tmp: Path, target: Path, force: bool) -> None:
    # mkstemp creates 0600 files; give the output the usual permissions (umask applied).
    os.chmod(tmp, 0o666 & ~_umask())
    if force:
        os.replace(tmp, target)
        return
    # link() fails if the target exists, which closes the race between the early
    # existence check and the move; fall back to a re-check where links are unsupported.
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise OutputExistsError(target) from None
    except OSError:
        if target.exists():
            raise OutputExistsError(target) from None
        os.replace(tmp, target)
        return
    tmp.unlink()


def write_bytes_atomic(path: str | Path, writer: Callable[[IO[bytes]], None],
                       force: bool = False) -> Path:
    """Run ``writer(fileobj)`` on a binary temporary file and move it to ``path``."""
    with atomic_output(path, force=force, binary=True) as f:
        writer(f)
    return Path(path)


def write_atomic(path: str | Path, data: str | bytes, *, force: bool = True) -> Path:
    """Write text (UTF-8) or bytes to ``path`` atomically; return the path.

    ``force`` defaults to True here: the imaging and the twin replace their own files in
    an output directory the command has already checked.
    """
    binary = isinstance(data, bytes)
    with atomic_output(path, force=force, binary=binary, newline="") as f:
        f.write(data)
    return Path(path)
