"""The contact law's compiled form for the shooting solver (:mod:`palpate.rod.tip_law`).

A C callback over :func:`palpate.sim.contact_kernel.contact_kernel`, so that
:func:`palpate.rod.solve` runs its whole Newton loop compiled, with no Python call per
evaluation of the law. It is compiled (or loaded from the cache) when this module is
first imported: by :attr:`palpate.sim.contact.BoundContactLaw.c_law`, on a first solve.
"""

from __future__ import annotations

from ..rod._jit import cached_cfunc, carray, types
from .contact_kernel import NOUT, contact_kernel

__all__ = ["ADDRESS", "NOUT"]

_D = types.CPointer(types.float64)


@cached_cfunc(types.void(_D, _D, _D, types.int64, _D, types.int64, _D), error_model="numpy")
def _contact_c(c, R, P, n_p, bumps, n_b, out):
    # the C interface of palpate.rod.tip_law: (c (3,), R (9,), P, table (K*4,), out (NOUT,))
    contact_kernel(carray(c, 3), carray(R, (3, 3)), carray(P, n_p), carray(bumps, (n_b // 4, 4)),
                   carray(out, NOUT))


#: the C address of the law
ADDRESS = _contact_c.address
