"""The compiler hook for the kernels.

Every kernel is a plain Python function of scalars (and small arrays) compiled by numba
with an on-disk cache. The compiled function is callable from Python as it is (the
python-control blocks call it so) and from other compiled code (the fast engine inlines it).
The original Python function stays available as ``kernel.py_func``: the tests run both.
"""

from __future__ import annotations

import numba

__all__ = ["kernel"]


def kernel(fn=None, *, inline: bool = False):
    """Compile ``fn`` with numba (nopython, cached on disk).

    ``@kernel(inline=True)``: numba inlines the function into every compiled caller (at its IR
    level, ``inline="always"``), for helpers with loops that LLVM would leave as calls; array
    arguments then cost no call and no reference counting. Called from Python it is the same function.
    """
    opts = {"cache": True, "nogil": True, "error_model": "numpy"}
    if inline:
        opts["inline"] = "always"
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)
