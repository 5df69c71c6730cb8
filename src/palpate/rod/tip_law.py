"""Compiled tip-load laws for the shooting solver: the C interface and its call.

A tip-load law (the ``contact_law`` of :func:`palpate.rod.solve`) may offer a compiled
form, so that the solver's Newton loop (:mod:`palpate.rod.newton`) runs without a
Python call per evaluation. The form is the attribute ``c_law`` of the law object, a
:class:`CLaw`: the address of a C function

``void law(double *c, double *R, double *P, int64 nP, double *table, int64 ntable, double *out)``

with ``c`` (3,) the contact point [m] and ``R`` (9,) the tip frame (row-major 3x3, base
frame), ``P`` (nP,) and ``table`` (ntable,) the law's parameters (C-contiguous float64),
writing at least the tip load ``out[0:6] = [F_t (N), M_t about c (N·m)]`` (base frame)
into ``out`` (``nout`` entries). A numba ``cfunc`` over arrays gives one (e.g.
:mod:`palpate.sim.contact`). rod knows nothing of the law: the layers stay one way.

:func:`call_law` calls such an address from a kernel. Calling through a plain integer
(and not numba's first-class function type) keeps the caller cacheable on disk and costs
nothing to pass in from Python.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

__all__ = ["CLaw", "call_law", "FIXED"]

#: address 0: no law; the target is the fixed tip load ``P[0:6]`` (tip_wrench of solve)
FIXED = 0


class CLaw(NamedTuple):
    """A compiled tip-load law (module docstring): C address, parameters, table, out size."""

    address: int
    params: np.ndarray  #: (nP,) float64, C-contiguous
    table: np.ndarray  #: (ntable,) float64, C-contiguous (e.g. a flattened (K, 4) table)
    nout: int  #: entries the law writes into ``out`` (>= 6)


@intrinsic
def call_law(typingctx, address, c, R, P, table, out):
    """Call the C law at ``address`` (int64) on ``c`` (3,), ``R`` (9,), ``P``, ``table``,
    writing ``out``; every array C-contiguous float64 (the caller keeps them alive)."""
    for a in (c, R, P, table, out):
        if not (isinstance(a, types.Array) and a.dtype == types.float64 and a.layout == "C"):
            return None
    if not isinstance(address, types.Integer):
        return None
    sig = types.void(address, c, R, P, table, out)

    def codegen(context, builder, signature, args):
        addr, *arrs = args
        views = [context.make_array(t)(context, builder, value=v)
                 for t, v in zip(signature.args[1:], arrs)]
        dptr = ir.DoubleType().as_pointer()
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [dptr, dptr, dptr, i64, dptr, i64, dptr])
        fn = builder.inttoptr(builder.sext(addr, i64) if addr.type.width < 64 else addr,
                              fnty.as_pointer())
        cv, Rv, Pv, Tv, ov = views
        builder.call(fn, [cv.data, Rv.data, Pv.data, Pv.nitems, Tv.data, Tv.nitems, ov.data])
        return context.get_dummy_value()

    return sig, codegen
