"""The compiler hook for the kernels.

Every kernel is a plain Python function of scalars (and small arrays) compiled by numba
with an on-disk cache. The compiled function is callable from Python as it is (the
python-control blocks call it so) and from other compiled code (the fast engine inlines it).
The original Python function stays available as ``kernel.py_func``: the tests run both.

numba stamps a function's cache with the time and size of the file that defines it, and nothing
else, while the machine code it caches holds the code of every compiled function it calls. A
kernel whose callee lives in another file (a block's kernel calling an equation of
:mod:`memsgyro_ctrl.kernels`, a user's kernel calling a helper of their own) would then load the
machine code of the callee as it was when the cache was written, after the callee was edited.
The kernels' caches are stamped with :func:`code_digest` as well (:func:`stamp_callees`), which
covers the code of every compiled function a kernel reaches.
"""

from __future__ import annotations

import hashlib
import inspect
import types

import numba
from numba.core.caching import FunctionCache
from numba.core.registry import CPUDispatcher

__all__ = ["callees", "code_digest", "global_names", "kernel", "reachable", "stamp_callees"]


def kernel(fn=None, *, inline: bool = False):
    """Compile ``fn`` with numba (nopython, cached on disk; the cache stamped with
    :func:`code_digest`, see :func:`stamp_callees`).

    ``@kernel(inline=True)``: numba inlines the function into every compiled caller (at its IR
    level, ``inline="always"``), for helpers with loops that LLVM would leave as calls; array
    arguments then cost no call and no reference counting. Called from Python it is the same function.
    """
    opts = {"cache": True, "nogil": True, "error_model": "numpy"}
    if inline:
        opts["inline"] = "always"
    if fn is None:
        return lambda f: stamp_callees(numba.njit(**opts)(f))
    return stamp_callees(numba.njit(**opts)(fn))


def global_names(code) -> set:
    """The global names a function's code (and the code of the functions nested in it) reads."""
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= global_names(c)
    return names


def callees(fn) -> list:
    """The compiled functions (numba dispatchers) and numba intrinsics that ``fn``'s code refers
    to: by a global name, as an attribute of a module it names (``plant.disturbance``), or
    through its closure."""
    py = getattr(fn, "py_func", fn)
    code = getattr(py, "__code__", None)
    if code is None:
        return []
    g = getattr(py, "__globals__", {})
    names = global_names(code)
    found = []
    for name in sorted(names):
        obj = g.get(name)
        if isinstance(obj, types.ModuleType):
            found += [getattr(obj, n) for n in sorted(names) if _compiled(getattr(obj, n, None))]
        elif _compiled(obj):
            found.append(obj)
    for cell in py.__closure__ or ():
        try:
            obj = cell.cell_contents
        except ValueError:  # an empty cell
            continue
        if _compiled(obj):
            found.append(obj)
    return found


def reachable(fn) -> list:
    """``fn`` and every numba dispatcher its code reaches through :func:`callees`, each once."""
    seen, out, todo = set(), [], [fn]
    while todo:
        f = todo.pop()
        if id(f) in seen:
            continue
        seen.add(id(f))
        if isinstance(f, CPUDispatcher):
            out.append(f)
        todo += callees(f)
    return out


def _compiled(obj) -> bool:
    return isinstance(obj, CPUDispatcher) or hasattr(obj, "_defn")  # an @intrinsic's definition


_DIGESTS: dict = {}


def code_digest(fn) -> str:
    """A digest of a compiled function's code and of the code it reaches: its source, the numbers
    among its globals (numba compiles them in as constants) and, recursively, the digests of the
    compiled functions and intrinsics it calls (:func:`callees`). Kept per function for the
    process: a function's code does not change while the process runs."""
    py = getattr(fn, "py_func", getattr(fn, "_defn", fn))
    d = _DIGESTS.get(py)
    if d is not None:
        return d
    _DIGESTS[py] = "cycle"  # a function that reaches itself
    h = hashlib.sha256(f"{getattr(py, '__module__', '')}.{getattr(py, '__qualname__', '')}".encode())
    try:
        h.update(inspect.getsource(py).encode())
    except (OSError, TypeError):
        code = getattr(py, "__code__", None)
        if code is not None:
            h.update(code.co_code)
            h.update(repr(code.co_consts).encode())
    code = getattr(py, "__code__", None)
    g = getattr(py, "__globals__", {})
    for name in sorted(global_names(code)) if code is not None else ():
        obj = g.get(name)
        if isinstance(obj, (int, float)) and not isinstance(obj, bool):
            h.update(f"{name}={obj!r}".encode())
    for c in callees(py):
        h.update(code_digest(c).encode())
    d = h.hexdigest()[:20]
    _DIGESTS[py] = d
    return d


class _CalleeStampedCache(FunctionCache):
    """numba's on-disk cache of a function, its stamp (the time and size of the function's file)
    extended by the function's :func:`code_digest` when the cache is first read or written: a
    cached overload made before a callee in another file was edited is then not loaded, and the
    function is compiled again. The digest is taken then, not when the function is defined, so
    that the callees defined after it in its module are there."""

    _stamped = False

    def _stamp(self):
        if not self._stamped:
            self._stamped = True
            f = self._cache_file
            f._source_stamp = (f._source_stamp, code_digest(self._py_func))

    def load_overload(self, sig, target_context):
        self._stamp()
        return super().load_overload(sig, target_context)

    def save_overload(self, sig, data):
        self._stamp()
        return super().save_overload(sig, data)


def stamp_callees(dispatcher):
    """Give a numba dispatcher compiled with ``cache=True`` a cache stamped with its
    :func:`code_digest` as well as its file's time and size (see the module's docstring): a kernel
    is compiled again when a function it calls is edited, in any file. For the toolbox's kernels
    (:func:`kernel` does it) and a user's (:func:`memsgyro_ctrl.kernel_block` does it). A
    dispatcher without a disk cache, or whose cache numba has already read in this process, is
    left as it is. Returns the dispatcher."""
    cache = getattr(dispatcher, "_cache", None)
    if type(cache) is FunctionCache and not dispatcher.overloads:
        try:
            stamped = _CalleeStampedCache(dispatcher.py_func)
        except Exception:  # noqa: BLE001 (numba could not make the cache: keep its own)
            return dispatcher
        dispatcher._cache = stamped
    return dispatcher
