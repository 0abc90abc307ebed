"""Scratch arrays on the stack of a compiled loop.

The generated loops keep the state, the RK4 stages, the signal and input vectors and a copy of the
parameter vector in arrays of a size fixed by the diagram. Allocated on the stack (``alloca``)
rather than the heap, with every index a constant after the blocks' kernels are inlined, they are
memory LLVM can reason about: it keeps them in registers, folds the parameters it can, and knows
that a write to a signal never changes a parameter.
"""

from __future__ import annotations

import numba
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def _stack_pointer(typingctx, n):
    if not isinstance(n, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        return cgutils.alloca_once(builder, context.get_value_type(types.float64), size=args[0])

    return types.CPointer(types.float64)(n), codegen


@numba.njit(inline="always")
def stack_empty(n):
    """An uninitialised float64 array of length ``n`` on the caller's stack (valid until it returns)."""
    return numba.carray(_stack_pointer(n), n)


@numba.njit(inline="always")
def stack_zeros(n):
    """:func:`stack_empty`, zeroed."""
    a = numba.carray(_stack_pointer(n), n)
    for j in range(n):
        a[j] = 0.0
    return a


@numba.njit(inline="always")
def stack_copy(src, n):
    """A copy of ``src[:n]`` on the caller's stack."""
    a = numba.carray(_stack_pointer(n), n)
    for j in range(n):
        a[j] = src[j]
    return a


@numba.njit(inline="always")
def copy_row(src, dst):
    """``dst[:] = src`` for two contiguous rows of the same length (a loop LLVM vectorises)."""
    for j in range(src.shape[0]):
        dst[j] = src[j]


@intrinsic
def data_pointer(typingctx, arr):
    """The data pointer of a float64 array (for the lane-wise module's workspace, valid while the
    array lives)."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.float64):
        return None

    def codegen(context, builder, sig, args):
        return context.make_array(sig.args[0])(context, builder, args[0]).data

    return types.CPointer(types.float64)(arr), codegen


@intrinsic
def at(typingctx, ptr, offset):
    """``ptr + offset`` (in float64 elements)."""
    if not (isinstance(ptr, types.CPointer) and isinstance(offset, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        return builder.gep(args[0], [args[1]], inbounds=True)

    return ptr(ptr, offset), codegen
