"""Plausibility of a run's pressures: the checks that catch a wrong pressure unit.

A run read in the wrong unit still estimates without error, to a wrong answer:

- a file in atm or bar read as Pa has every pressure below a few Pa, where the chambers
  barely act, so the contact point comes out tens of mm off;
- a file in Pa read as atm has pressures of 1e9 Pa and more, where the chambers balloon,
  so most rows come back ``no_stretch_root`` (docs/model.md §3, the stretch λ has no root).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

__all__ = ["PressureUnitWarning", "check_pressure_units", "TINY_PRESSURE_PA", "MOSTLY"]

#: every |p| below this [Pa] looks like atm or bar read as Pa (the paper's runs go to 1 atm)
TINY_PRESSURE_PA = 10.0
#: this fraction of rows ``no_stretch_root`` or more looks like Pa read as atm or bar
MOSTLY = 0.5


class PressureUnitWarning(UserWarning):
    """The pressures of a run look like they are in another unit than the one given."""


def check_pressure_units(pressures: np.ndarray, status_names: Sequence[str] | None = None, *,
                         unit: str = "Pa", source: str = "run") -> list[str]:
    """Say why the pressures look like a wrong unit; return one message per problem.

    Parameters
    ----------
    pressures : (N, 3) gauge pressures as read, converted to Pa
    status_names : (N,) estimator status names of the same rows (``"ok"``,
        ``"no_stretch_root"``, ...), or None
    unit : the unit the file was read in (for the message)
    source : what to name in the message (the file)

    Returns
    -------
    list of str, empty when nothing looks wrong
    """
    p = np.asarray(pressures, dtype=float).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    notes: list[str] = []
    if p.size:
        top = float(np.max(np.abs(p)))
        if 0 < top < TINY_PRESSURE_PA:
            notes.append(
                f"{source}: every pressure is below {TINY_PRESSURE_PA:g} Pa (largest "
                f"{top:.3g} Pa, read as {unit}); the chambers barely act at such pressures, "
                "so the estimates are probably wrong. Was the file in atm, bar or kPa? "
                "Give its pressure unit")
    if status_names is not None and len(status_names):
        names = np.asarray(status_names)  # an array as it is; a list becomes one
        n_root = int(np.count_nonzero(names == "no_stretch_root"))
        if n_root >= MOSTLY * len(names) and n_root > 0:
            top = float(np.max(np.abs(p))) if p.size else float("nan")
            notes.append(
                f"{source}: {n_root} of {len(names)} rows came back no_stretch_root (the "
                f"chambers balloon; largest pressure {top:.3g} Pa, read as {unit}). A file "
                "in Pa read as atm or bar looks like this: check its pressure unit")
    return notes


def warn_pressure_units(pressures: np.ndarray, status_names: Sequence[str] | None = None, *,
                        unit: str = "Pa", source: str = "run", stacklevel: int = 2) -> list[str]:
    """:func:`check_pressure_units`, each message also issued as a :class:`PressureUnitWarning`."""
    notes = check_pressure_units(pressures, status_names, unit=unit, source=source)
    for note in notes:
        warnings.warn(note, PressureUnitWarning, stacklevel=stacklevel + 1)
    return notes
