"""Recordings of a real rig: a run file whose sensor column sets are each optional.

A recording has ``t, p1, p2, p3`` (raw pressure channels, in recorded order) and any of:
the base F/T set ``base_fx … base_mz``, the tip F/T set ``tip_fx … tip_mz``, the tracked
tip ``em_tip_x, em_tip_y, em_tip_z`` (m, tracker frame) with optionally its orientation
``em_tip_qw, em_tip_qx, em_tip_qy, em_tip_qz`` (unit quaternion, scalar first), and the
tracked base ``em_base_x, em_base_y, em_base_z``. Each set comes whole or not at all
(docs/file-formats.md). Calibration and validation read runs with :func:`read_recording`;
the estimator's :func:`palpate.io.read_run`, which needs the base set, is unchanged.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .columns import (
    BASE_COLUMNS,
    PRESSURE_COLUMNS,
    TIME_COLUMN,
    TIP_COLUMNS,
    TRACKER_BASE_COLUMNS,
    TRACKER_QUAT_COLUMNS,
    TRACKER_TIP_COLUMNS,
)
from .errors import RowProblem, RunFileError
from .runs import _check_time
from .table import missing_column_message, parse_numeric, read_raw_table

__all__ = ["Recording", "read_recording", "file_sha256", "TRACKER_TIP_COLUMNS", "TRACKER_QUAT_COLUMNS",
           "TRACKER_BASE_COLUMNS", "quaternion_to_matrix"]

_SETS = {"base": BASE_COLUMNS, "tip": TIP_COLUMNS, "tracker": TRACKER_TIP_COLUMNS,
         "tracker orientation": TRACKER_QUAT_COLUMNS, "tracked base": TRACKER_BASE_COLUMNS}


@dataclass(frozen=True)
class Recording:
    """One recording; arrays have one row per sample, ``None`` for an absent column set.

    Attributes
    ----------
    path : file it came from; name : its stem (selects a per-recording tracker registration)
    t : (N,) [s]; pressures : (N, 3) raw channels p1..p3 [Pa]
    base : (N, 6) raw base F/T [N, N·m], sensor frame; tip : (N, 6) raw tip F/T, its frame
    tracker_tip : (N, 3) [m], tracker frame; tracker_quat : (N, 4) scalar-first
    tracker_base : (N, 3) [m], tracker frame
    """

    path: Path | None
    t: np.ndarray
    pressures: np.ndarray
    base: np.ndarray | None = None
    tip: np.ndarray | None = None
    tracker_tip: np.ndarray | None = None
    tracker_quat: np.ndarray | None = None
    tracker_base: np.ndarray | None = None

    @property
    def name(self) -> str | None:
        return self.path.stem if self.path is not None else None

    def __len__(self) -> int:
        return len(self.t)

    def columns(self) -> list[str]:
        """Names of the column sets present."""
        have = {"base": self.base, "tip": self.tip, "tracker": self.tracker_tip,
                "tracker orientation": self.tracker_quat, "tracked base": self.tracker_base}
        return [k for k, v in have.items() if v is not None]

    def subset(self, index) -> Recording:
        """The samples at ``index`` (an index array or a boolean mask)."""
        def pick(a):
            return None if a is None else a[index]
        return Recording(self.path, self.t[index], self.pressures[index], pick(self.base), pick(self.tip),
                         pick(self.tracker_tip), pick(self.tracker_quat), pick(self.tracker_base))

    def __post_init__(self):
        n = len(self.t)
        for name in ("pressures", "base", "tip", "tracker_tip", "tracker_quat", "tracker_base"):
            a = getattr(self, name)
            if a is not None and len(a) != n:
                raise ValueError(f"recording: {name} has {len(a)} rows but t has {n}")


def read_recording(path: str | Path) -> Recording:
    """Read a recording; errors name the file, line, row and column.

    Raises
    ------
    RunFileError
        Missing file, missing ``t``/``p1..p3``, a column set present in part, a bad cell,
        or time that does not increase.
    """
    tab = read_raw_table(path, what="recording")
    src = tab.source()
    required = (TIME_COLUMN, *PRESSURE_COLUMNS)
    for name in required:
        if name not in tab.columns:
            raise RunFileError(missing_column_message(tab, name, required), tab.path)
    present = {}
    for key, cols in _SETS.items():
        have = [c for c in cols if c in tab.columns]
        if have and len(have) != len(cols):
            missing = [c for c in cols if c not in tab.columns]
            raise RunFileError(f"{src}: header (line {tab.header_line}): the {key} columns come as a set "
                               f"({', '.join(cols)}); missing {', '.join(missing)}", tab.path)
        present[key] = bool(have)
    if tab.n_rows == 0:
        raise RunFileError(f"{src}: no data rows after the header (line {tab.header_line})", tab.path)
    problems: list[RowProblem] = list(tab.ragged)
    t, bad_t = parse_numeric(tab, TIME_COLUMN, problems=problems)
    _check_time(tab, t, bad_t, problems)

    def block(cols):
        return np.stack([parse_numeric(tab, c, problems=problems)[0] for c in cols], axis=1)

    arrays = {k: (block(c) if present[k] else None) for k, c in _SETS.items()}
    pressures = block(PRESSURE_COLUMNS)
    if problems:
        raise RunFileError(problems[0].describe(src) + (f" ({len(problems) - 1} more problems)"
                                                        if len(problems) > 1 else ""), tab.path, problems)
    return Recording(tab.path, t, pressures, arrays["base"], arrays["tip"], arrays["tracker"],
                     arrays["tracker orientation"], arrays["tracked base"])


def quaternion_to_matrix(q) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from quaternions (..., 4), scalar first; normalised first."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (64 lower-case hex digits): which recording a config was
    fitted on, whatever its name (:class:`palpate.config.FittedOn`)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
