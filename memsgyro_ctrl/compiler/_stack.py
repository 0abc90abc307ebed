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
