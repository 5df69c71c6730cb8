"""The still contact's law in its compiled form for the shooting solver (:mod:`palpate.rod.tip_law`).

A C callback over :func:`palpate.sim.still_friction.still_friction_kernel`, so that the
fixed-phantom plant's :func:`palpate.rod.solve` runs its whole Newton loop compiled. It is
compiled (or loaded from the cache) when this module is first imported: by
``palpate.sim.plant._StillFriction.c_law``, on a plant's first solve.
"""

from __future__ import annotations

from ..rod._jit import cached_cfunc, carray, types
from .still_friction import NOUT, still_friction_kernel

__all__ = ["ADDRESS"]

_D = types.CPointer(types.float64)


@cached_cfunc(types.void(_D, _D, _D, types.int64, _D, types.int64, _D), error_model="numpy")
def _still_c(c, R, P, n_p, bumps, n_b, out):
    # the C interface of palpate.rod.tip_law: (c (3,), R (9,), P, table (K*4,), out (NOUT,))
    still_friction_kernel(carray(c, 3), carray(R, (3, 3)), carray(P, n_p), carray(bumps, (n_b // 4, 4)),
                          carray(out, NOUT))


#: the C address of the law
ADDRESS = _still_c.address
