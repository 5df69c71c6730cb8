"""Minimal readers for the experiment manifest and run CSVs (docs/interfaces.md).

Private to the imaging shell; :mod:`palpate.io` is the validated, general reader for
continuum runs. This one also reads rigid-probe runs, keeps every numeric column, and
turns non-finite or empty cells into NaN (the core excludes and counts them) instead of
failing, because one bad sample must not stop the imaging of an experiment.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ImagingInputError", "read_manifest", "read_columns", "MANIFEST_FORMAT"]

MANIFEST_FORMAT = "palpate-experiment/1"


class ImagingInputError(ValueError):
    """A manifest or run file that cannot be used; the message names the file."""


def read_manifest(path: str | Path) -> tuple[dict[str, Any], list[str]]:
    """Read ``manifest.json``; return (manifest, warnings).

    Raises
    ------
    ImagingInputError
        Missing file, invalid JSON, or no usable ``runs`` list.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "manifest.json"
    if not p.is_file():
        raise ImagingInputError(f"{p}: manifest not found")
    try:
        man = json.loads(p.read_text())
    except json.JSONDecodeError as err:
        raise ImagingInputError(f"{p}: not valid JSON: {err}") from None
    if not isinstance(man, dict):
        raise ImagingInputError(f"{p}: the manifest must be a JSON object")
    warns = []
    fmt = man.get("format")
    if fmt != MANIFEST_FORMAT:
        warns.append(f"{p.name}: format is {fmt!r}, expected {MANIFEST_FORMAT!r}; read anyway")
    runs = man.get("runs")
    if not isinstance(runs, list) or not runs:
        raise ImagingInputError(f"{p}: [runs] must be a non-empty list of run entries")
    for i, r in enumerate(runs):
        if not isinstance(r, dict) or "file" not in r:
            raise ImagingInputError(f"{p}: [runs.{i}] needs at least a 'file' key")
        probe = r.get("probe", "continuum")
        if probe not in ("continuum", "rigid"):
            raise ImagingInputError(f"{p}: [runs.{i}.probe] must be 'continuum' or 'rigid' "
                                    f"(got {probe!r})")
    nod = man.get("nodule")
    if nod is not None and not (isinstance(nod, dict) and {"x_t", "y_t"} <= set(nod)):
        warns.append(f"{p.name}: [nodule] should be {{'x_t': .., 'y_t': ..}}; ignored")
        man["nodule"] = None
    return man, warns


def read_columns(path: str | Path) -> tuple[dict[str, np.ndarray], int]:
    """Read a CSV with a header row into float columns.

    Returns
    -------
    (columns, n_bad_cells): name -> (N,) float array; non-finite cells are NaN; empty
    or non-numeric cells are NaN too and counted in ``n_bad_cells``.

    Raises
    ------
    ImagingInputError
        Missing file, no header, no data rows, or a row with the wrong number of fields.
    """
    p = Path(path)
    if not p.is_file():
        raise ImagingInputError(f"{p}: run file not found")
    with p.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    if not rows:
        raise ImagingInputError(f"{p}: empty file (no header row)")
    header = [h.strip() for h in rows[0]]
    data = rows[1:]
    if not data:
        raise ImagingInputError(f"{p}: no data rows after the header")
    n, m = len(data), len(header)
    out = np.full((n, m), np.nan)
    bad = 0
    for i, row in enumerate(data):
        if len(row) != m:
            raise ImagingInputError(f"{p}: data row {i + 1} has {len(row)} fields, the header "
                                    f"has {m}")
        for j, cell in enumerate(row):
            try:
                v = float(cell)
            except ValueError:
                bad += 1
                continue
            if math.isfinite(v):  # nan/inf stay NaN: excluded and counted by the core
                out[i, j] = v
    return {h: out[:, j] for j, h in enumerate(header)}, bad
