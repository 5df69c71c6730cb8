"""Per-sample output covariance files (Parquet), ``palpate estimate --covariance``.

One row per sample, columns::

    t, status, cov_<a>_<b> for the 45 pairs a <= b of (px, py, pz, fx, fy, fz, mx, my, mz)

in that order (row-major upper triangle, diagonal included): units are the products of
the outputs' (m, N, N·m). The matrix is symmetric; :func:`read_covariance` rebuilds it.
Uses ``pyarrow`` (a base dependency).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_output

__all__ = ["COVARIANCE_COLUMNS", "write_covariance", "read_covariance"]

_NAMES = ("px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz")
_PAIRS = [(i, j) for i in range(9) for j in range(i, 9)]
COVARIANCE_COLUMNS = tuple(f"cov_{_NAMES[i]}_{_NAMES[j]}" for i, j in _PAIRS)


def write_covariance(path: str | Path, t, cov, status, *, force: bool = False) -> Path:
    """Write (N, 9, 9) covariances with times t (N,) [s] and status (N,) as Parquet, atomically.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    cov = np.asarray(cov, dtype=float)
    t = np.asarray(t, dtype=float).reshape(-1)
    if cov.shape != (t.shape[0], 9, 9):
        raise ValueError(f"cov must have shape (N, 9, 9) with N = {t.shape[0]}; got {cov.shape}")
    cols = {"t": t, "status": np.asarray(status).astype(np.int64).reshape(-1)}
    for name, (i, j) in zip(COVARIANCE_COLUMNS, _PAIRS):
        cols[name] = cov[:, i, j]
    table = pa.table(cols)
    with atomic_output(path, force=force, binary=True) as f:
        pq.write_table(table, f)
    return Path(path)


def read_covariance(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a covariance file: (t (N,), status (N,), cov (N, 9, 9))."""
    import pyarrow.parquet as pq

    tab = pq.read_table(path)
    missing = [c for c in ("t", "status", *COVARIANCE_COLUMNS) if c not in tab.column_names]
    if missing:
        raise ValueError(f"{path}: not a palpate covariance file (missing columns {', '.join(missing[:4])})")
    t = tab.column("t").to_numpy()
    cov = np.empty((t.shape[0], 9, 9))
    for name, (i, j) in zip(COVARIANCE_COLUMNS, _PAIRS):
        v = tab.column(name).to_numpy()
        cov[:, i, j] = v
        cov[:, j, i] = v
    return t, tab.column("status").to_numpy(), cov
