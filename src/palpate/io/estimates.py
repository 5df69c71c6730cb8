"""Estimator output files (CSV) and backbone shape files (``.npz``).

Estimator output columns, in this order::

    t, px, py, pz, fx, fy, fz, mx, my, mz, status

``(px, py, pz)`` is the contact point c [m] and ``(fx … mz)`` the tip load
``[F_t (N), M_t (N·m)]``, both in the base frame, moment about the contact point;
``status`` is the per-sample code of :class:`palpate.rod.Status` (0 = OK). Optional
columns follow: ``status_name``, the tip frame ``r11 … r33`` (R(l_m) row-major, so
``r13, r23, r33`` is the tip tangent d3) and any columns copied from the run file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .arrow import labels_column
from .atomic import write_bytes_atomic
from .columns import CONTACT_COLUMNS, ESTIMATE_COLUMNS, TIP_FRAME_COLUMNS, TIP_LOAD_COLUMNS
from .errors import RowProblem, RunFileError
from .table import missing_column_message, parse_numeric, read_raw_table, write_table

__all__ = [
    "ESTIMATE_COLUMNS",
    "CONTACT_COLUMNS",
    "TIP_LOAD_COLUMNS",
    "TIP_FRAME_COLUMNS",
    "EstimateTable",
    "write_estimate",
    "estimate_columns",
    "read_estimate",
    "write_shape",
    "read_shape",
]

STATUS_NAME_COLUMN = "status_name"


@dataclass
class EstimateTable:
    """An estimator output file read back.

    Attributes
    ----------
    t : (N,) float
        Time [s].
    contact : (N, 3) float
        Contact point c, base frame [m]; NaN for samples without an estimate.
    tip_wrench : (N, 6) float
        Tip load ``[F_t, M_t]`` [N, N·m], base frame, moment about c.
    status : (N,) int
        Per-sample status code (0 = OK).
    tip_frame : (N, 3, 3) float or None
        R(l_m), when the ``r11 … r33`` columns are present.
    extra
        Every other column as text (e.g. ``status_name`` and copied run columns).
    """

    path: Path | None
    t: np.ndarray
    contact: np.ndarray
    tip_wrench: np.ndarray
    status: np.ndarray
    tip_frame: np.ndarray | None = None
    extra: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t)


def write_estimate(path: str | Path, t, contact, tip_wrench, status, *,
                   status_names: Sequence[str] | Mapping[int, str] | None = None, tip_frame=None,
                   extra: Mapping[str, object] | None = None, force: bool = False) -> Path:
    """Write an estimator output CSV, atomically and never over an existing file unless ``force``.

    Parameters
    ----------
    path
        Output file.
    t : (N,) float
        Time [s].
    contact : (N, 3) float
        Contact point c [m], base frame.
    tip_wrench : (N, 6) float
        Tip load ``[F_t (N), M_t (N·m)]``, base frame, moment about c.
    status : (N,) int
        Status codes.
    status_names : (N,) str, or a mapping status code -> name, optional
        Written as a ``status_name`` column (with a mapping: the name of each row's code,
        made without one Python string per row).
    tip_frame : (N, 3, 3) float, optional
        R(l_m), written as ``r11 … r33`` (row-major).
    extra
        More columns, name -> (N,) array or sequence of strings (written untouched). A
        name that clashes with an output column is written as ``input_<name>``.
    force
        Replace an existing file.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false. Nothing is written.
    """
    cols = estimate_columns(t, contact, tip_wrench, status, status_names=status_names, tip_frame=tip_frame,
                            extra=extra)
    return write_table(path, cols, force=force)



def estimate_columns(t, contact, tip_wrench, status, *, status_names=None, tip_frame=None,
                     extra: Mapping[str, object] | None = None) -> dict[str, object]:
    """The output columns of :func:`write_estimate` (same arguments), name -> (N,) column,
    in file order: what a block writer writes block by block."""
    t = np.asarray(t, dtype=float).reshape(-1)
    n = t.shape[0]
    c = np.asarray(contact, dtype=float).reshape(n, 3)
    w = np.asarray(tip_wrench, dtype=float).reshape(n, 6)
    st = np.asarray(status).reshape(n).astype(np.int64)
    cols: dict[str, object] = {"t": t}
    cols.update({name: c[:, k] for k, name in enumerate(CONTACT_COLUMNS)})
    cols.update({name: w[:, k] for k, name in enumerate(TIP_LOAD_COLUMNS)})
    cols["status"] = st
    if isinstance(status_names, Mapping):
        cols[STATUS_NAME_COLUMN] = labels_column(st, status_names)
    elif status_names is not None:
        cols[STATUS_NAME_COLUMN] = [str(s) for s in status_names]
    if tip_frame is not None:
        r = np.asarray(tip_frame, dtype=float).reshape(n, 9)
        cols.update({name: r[:, k] for k, name in enumerate(TIP_FRAME_COLUMNS)})
    for name, col in (extra or {}).items():
        out_name = name
        while out_name in cols:
            out_name = f"input_{out_name}"
        cols[out_name] = col if isinstance(col, (list, tuple)) else np.asarray(col).reshape(n)
    return cols


def read_estimate(path: str | Path) -> EstimateTable:
    """Read an estimator output CSV written by :func:`write_estimate` (or by hand).

    NaN is allowed in the contact and load columns (samples without an estimate);
    ``t`` must be numeric and ``status`` an integer in every row.

    Raises
    ------
    RunFileError
        Missing file or column, or a bad cell (names file, line, data row, column).
    """
    tab = read_raw_table(path, what="estimate file")
    src = tab.source()
    for name in ESTIMATE_COLUMNS:
        if name not in tab.columns:
            raise RunFileError(missing_column_message(tab, name, ESTIMATE_COLUMNS), tab.path)
    problems: list[RowProblem] = list(tab.ragged)
    t, _ = parse_numeric(tab, "t", problems=problems)
    status, _ = parse_numeric(tab, "status", integer=True, problems=problems)

    def block(names):
        out = np.empty((tab.n_rows, len(names)))
        for k, name in enumerate(names):
            # NaN marks a sample without an estimate; only text that is not a number is bad.
            out[:, k], _ = parse_numeric(tab, name, finite=False, problems=problems)
        return out

    contact = block(CONTACT_COLUMNS)
    wrench = block(TIP_LOAD_COLUMNS)
    frame = None
    if all(name in tab.columns for name in TIP_FRAME_COLUMNS):
        frame = block(TIP_FRAME_COLUMNS).reshape(-1, 3, 3)
    if problems:
        problems.sort(key=lambda p: p.row)
        raise RunFileError(problems[0].describe(src), tab.path, problems)
    used = set(ESTIMATE_COLUMNS) | (set(TIP_FRAME_COLUMNS) if frame is not None else set())
    extra = {name: tab.columns[name] for name in tab.header if name not in used}
    return EstimateTable(path=tab.path, t=t, contact=contact, tip_wrench=wrench,
                         status=status.astype(np.int64), tip_frame=frame, extra=extra)


def write_shape(path: str | Path, s, shape, *, t=None, status=None, force: bool = False) -> Path:
    """Write backbone shapes as ``.npz``, atomically and never over an existing file unless ``force``.

    Parameters
    ----------
    path
        Output file (written as given; no ``.npz`` suffix is appended).
    s : (M,) float
        Arc length of each point along the module [m] (0 = module base).
    shape : (N, M, 3) float
        Backbone points ρ(s), base frame [m], one row of M points per sample.
    t : (N,) float, optional
        Sample times [s], stored as ``t``.
    status : (N,) int, optional
        Status codes, stored as ``status``.
    force
        Replace an existing file.
    """
    s = np.asarray(s, dtype=float).reshape(-1)
    shape = np.asarray(shape, dtype=float)
    if shape.ndim != 3 or shape.shape[1:] != (s.shape[0], 3):
        raise ValueError(f"shape must be (N, {s.shape[0]}, 3) to match s, got {shape.shape}")
    arrays = {"s": s, "shape": shape}
    if t is not None:
        arrays["t"] = np.asarray(t, dtype=float).reshape(shape.shape[0])
    if status is not None:
        arrays["status"] = np.asarray(status, dtype=np.int64).reshape(shape.shape[0])
    return write_bytes_atomic(path, lambda f: np.savez_compressed(f, **arrays), force=force)


def read_shape(path: str | Path) -> dict[str, np.ndarray]:
    """Read a shape file: a dict with ``s`` (M,), ``shape`` (N, M, 3) and optional ``t``, ``status``.

    Raises
    ------
    RunFileError
        Missing file, not an ``.npz`` archive, or missing/ill-shaped arrays.
    """
    p = Path(path)
    if not p.exists():
        raise RunFileError(f"{p}: shape file not found", p)
    try:
        with np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as err:
        raise RunFileError(f"{p}: not a readable .npz shape file ({err})", p) from None
    for key in ("s", "shape"):
        if key not in data:
            raise RunFileError(f"{p}: shape file has no array {key!r} (found {', '.join(data)})", p)
    if data["shape"].ndim != 3 or data["shape"].shape[1:] != (data["s"].shape[0], 3):
        raise RunFileError(
            f"{p}: array 'shape' must be (N, M, 3) with M = len(s) = {data['s'].shape[0]}, "
            f"got {data['shape'].shape}", p)
    return data
