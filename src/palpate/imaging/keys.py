"""The names of the imaging's channels and maps, and the mapping that checks them.

A channel (one run or pair on the y_t grid) or a map (over x_t, y_t) is named
``<quantity>_<source>`` (``kz_B``, ``ky_star_T``, ``e_R_true``; build them with
:meth:`palpate.imaging.types.Source.key`), a few are bare (``x``, ``d``, ``p1``), and
``sem_<name>`` / ``sigma_<name>`` are the standard error and σ of another one.
:class:`Channels` holds them: a name outside this grammar — a typo such as
``"kz_start_B"`` — raises :class:`KeyError` when it is stored, read or tested with
``in``, instead of being silently absent.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

__all__ = ["QUANTITIES", "SOURCES", "BARE", "is_name", "Channels"]

#: quantities that come from a source: tip load [N, N·m], contact x_t, d [m],
#: stiffness k [N/m], two-run k* [N/m], surface depth e and true surface [m], the Hertz
#: contact coefficient C [N/m^1.5] (imaging/contact_coef.py)
QUANTITIES = frozenset({"x", "d", "fx", "fy", "fz", "mx", "my", "mz", "ky", "kz", "ky_star",
                        "kz_star", "e", "surface", "C"})
#: where a quantity comes from: B (base readings), T (tip sensor), R (rigid probe), the
#: twin's truth (``true``; ``R_true`` for the rigid probe's), ``ideal`` (e from the truth)
SOURCES = frozenset({"B", "T", "R", "true", "R_true", "ideal"})
#: names without a source: x_t, indentation d and its spread dd [m], the base readings
#: [N, N·m], the pressures [Pa], the contact-z variance and the variance channels
BARE = frozenset({"x", "d", "dd", "fbx", "fby", "fbz", "mbx", "mby", "mbz", "p1", "p2", "p3",
                  "var_pz", "var_fx_B", "var_fy_B", "var_fz_B", "cov_fypz_B", "cov_fzpz_B"})
_PREFIXES = ("sem_", "sigma_")


def is_name(name: object) -> bool:
    """True for a channel or map name of the grammar in the module docstring."""
    if not isinstance(name, str):
        return False
    for p in _PREFIXES:
        if name.startswith(p):
            return is_name(name[len(p):])
    if name in BARE:
        return True
    for src in SOURCES:
        if name.endswith("_" + src) and name[:-len(src) - 1] in QUANTITIES:
            return True
    return False


def _check(name: object) -> None:
    if not is_name(name):
        raise KeyError(f"{name!r} is not a channel or map name (<quantity>_<source> with "
                       f"quantity in {sorted(QUANTITIES)}, source in {sorted(SOURCES)}, or "
                       f"one of {sorted(BARE)}; sem_/sigma_ prefixes; see imaging/keys.py)")


class Channels(dict):
    """name -> array, with every name checked (see the module docstring).

    :meth:`freeze` makes it read-only (the imaging result freezes its channels and maps
    once built): storing or removing a name then raises :class:`TypeError`.
    """

    _frozen = False

    def __init__(self, data: Mapping[str, np.ndarray] | Iterable = (), **kw) -> None:
        super().__init__()
        self.update(data, **kw)

    def freeze(self) -> Channels:
        """Make this mapping read-only, and its arrays too; returns it."""
        for v in dict.values(self):
            if isinstance(v, np.ndarray):
                v.flags.writeable = False
        self._frozen = True
        return self

    def _writable(self) -> None:
        if self._frozen:
            raise TypeError("these channels belong to a built imaging result and are read-only")

    def __setitem__(self, name, value) -> None:
        self._writable()
        _check(name)
        super().__setitem__(name, value)

    def __delitem__(self, name) -> None:
        self._writable()
        super().__delitem__(name)

    def clear(self) -> None:
        self._writable()
        super().clear()

    def __getitem__(self, name):
        _check(name)
        return super().__getitem__(name)

    def __contains__(self, name) -> bool:
        _check(name)
        return super().__contains__(name)

    def get(self, name, default=None):
        _check(name)
        return super().get(name, default)

    def pop(self, name, *default):
        self._writable()
        _check(name)
        return super().pop(name, *default)

    def setdefault(self, name, default=None):
        self._writable()
        _check(name)
        return super().setdefault(name, default)

    def update(self, data=(), **kw) -> None:
        self._writable()
        items = data.items() if isinstance(data, Mapping) else data
        for k, v in items:
            self[k] = v
        for k, v in kw.items():
            self[k] = v

    def copy(self) -> Channels:
        return Channels(self)
