"""The rod's compilation settings (the package's one decorator, :mod:`palpate.io._jit`, with
its keyed on-disk cache) and :func:`borrowed`.

``error_model="numpy"`` gives IEEE division (inf/nan instead of a Python exception
check on every division); failures are caught as non-finite state. The cache: docs/numerics.md.
"""

from __future__ import annotations

from numba import carray, prange  # noqa: F401 - re-exported (the parallel kernel, C callbacks)
from numba.core import cgutils, types
from numba.extending import intrinsic

from ..io._jit import KeyedCache, cached_cfunc, cached_njit, dependencies, kernel, nogil_kernel, source_key  # noqa: F401 - re-exported

__all__ = ["kernel", "nogil_kernel", "inner_kernel", "parallel_kernel", "borrowed", "prange", "source_key",
           "dependencies", "KeyedCache", "cached_cfunc", "carray", "types"]

#: the setting for the kernels of the integrator's inner loop, which allocate nothing:
#: without numba's runtime (NRT) they make no reference-count calls at all
inner_kernel = cached_njit(error_model="numpy", _nrt=False)

#: the same setting for the one multi-threaded kernel (numba ``prange``)
parallel_kernel = cached_njit(error_model="numpy", parallel=True)


@intrinsic
def borrowed(typingctx, arr):
    """The array ``arr`` without its reference count: same data, shape and strides.

    Numba increments and decrements an array's reference count (an atomic operation)
    whenever a compiled function receives it or makes a view of it; in the forward
    kernel's inner loop that was ~40 % of the time. Views of a borrowed array, and
    calls that take one, skip the count. Use it only inside a kernel, on an array
    its caller keeps alive for the whole call, and never return or store it.
    """
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(arr)(context, builder, value=args[0])
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        return ary._getvalue()

    return arr(arr), codegen
