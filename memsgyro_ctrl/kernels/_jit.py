"""The compiler hook for the kernels.

Every kernel is a plain Python function of scalars (and small arrays) compiled by numba
with an on-disk cache. The compiled function is callable from Python as it is (the
python-control blocks call it so) and from other compiled code (the fast engine inlines it).
The original Python function stays available as ``kernel.py_func``: the tests run both.
"""

from __future__ import annotations

import numba

__all__ = ["kernel"]


def kernel(fn):
    """Compile ``fn`` with numba (nopython, cached on disk)."""
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)
