"""numba's disk cache of a kernel stays fresh when a function it calls, in another file, is edited.

numba stamps a function's cache with its own file's time and size alone, while the machine code it
caches holds the code of its callees. ``kernels/_jit.py`` stamps the kernels' caches with
``code_digest`` as well (the toolbox's ``@kernel`` at definition, a user's kernels when
``mg.kernel_block`` takes them). Each test runs fresh processes on modules in a temporary
directory, with a numba cache of its own: one run, an edit of the callee's file, a second run.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import textwrap

import pytest

from memsgyro_ctrl.kernels._jit import callees, code_digest

HELPER = """
import numba


@numba.njit(cache=True)
def level(x):
    return x + {inc}
"""

#: a user's block kernel, in a file of its own, calling the helper's function
BLOCK = """
import numba

from mgk_helper import level


@numba.njit(cache=True)
def out(t, x, u, p, y):
    y[0] = level(u[0])
"""

#: the same two with the toolbox's decorator
TOOL_HELPER = """
from memsgyro_ctrl.kernels._jit import kernel


@kernel
def level(x):
    return x + {inc}
"""

TOOL_BLOCK = """
from memsgyro_ctrl.kernels._jit import kernel

from mgk_helper import level


@kernel
def out(t, x, u, p, y):
    y[0] = level(u[0])
"""

RUN = """
import sys

import numpy as np

import mgk_block

if sys.argv[1] == "block":
    import memsgyro_ctrl as mg

    mg.kernel_block(mgk_block.out, inputs=["u"], outputs=["y"], name="b")
y = np.zeros(1)
mgk_block.out(0.0, np.zeros(0), np.array([2.0]), np.zeros(0), y)
hits = sum(mgk_block.out.stats.cache_hits.values())
print(y[0], hits)
"""


def _write(d, name, text):
    with open(os.path.join(d, name), "w", encoding="utf-8") as fh:
        fh.write(textwrap.dedent(text))


def _run(d, how):
    """``(y, cache hits of the block's kernel)`` from a fresh process."""
    env = {**os.environ, "NUMBA_CACHE_DIR": os.path.join(d, "numba"), "PYTHONPATH": d,
           "PYTHONDONTWRITEBYTECODE": "1"}
    out = subprocess.run([sys.executable, os.path.join(d, "run.py"), how], capture_output=True, text=True, env=env,
                         cwd=d, timeout=300, check=True).stdout.split()
    return float(out[0]), int(out[1])


def _project(d, helper, block):
    _write(d, "mgk_helper.py", helper.format(inc="1.0"))
    _write(d, "mgk_block.py", block)
    _write(d, "run.py", RUN)


def test_a_users_kernel_is_compiled_again_after_an_edit_of_a_helper_in_another_file(tmp_path):
    d = str(tmp_path)
    _project(d, HELPER, BLOCK)
    assert _run(d, "block") == (3.0, 0)  # compiled, cached
    assert _run(d, "block") == (3.0, 1)  # loaded from the cache: the stamp is the same in every process
    _write(d, "mgk_helper.py", HELPER.format(inc="10.0"))
    y, hits = _run(d, "block")
    assert (y, hits) == (12.0, 0), "the block's kernel ran the helper's code from before the edit"
    assert _run(d, "block") == (12.0, 1)


def test_the_toolbox_decorator_keeps_its_cache_fresh_without_a_block(tmp_path):
    d = str(tmp_path)
    _project(d, TOOL_HELPER, TOOL_BLOCK)
    assert _run(d, "plain") == (3.0, 0)
    assert _run(d, "plain") == (3.0, 1)
    _write(d, "mgk_helper.py", TOOL_HELPER.format(inc="10.0"))
    assert _run(d, "plain") == (12.0, 0)


def test_what_the_stamp_guards_against(tmp_path):
    """numba's own cache (no block to stamp it) keeps the helper's old code: why the stamp exists.
    Skipped should numba one day track the files of a function's callees itself."""
    d = str(tmp_path)
    _project(d, HELPER, BLOCK)
    assert _run(d, "plain") == (3.0, 0)
    _write(d, "mgk_helper.py", HELPER.format(inc="10.0"))
    y, _ = _run(d, "plain")
    if y == 12.0:
        pytest.skip("this numba compiles a function again when a callee in another file changes")
    assert y == 3.0


def test_code_digest_follows_the_callees_and_the_numbers(tmp_path):
    """The digest is the same for the same code in a new import, and changes with an edit of a
    callee's file or of a number the kernel reads."""
    d = str(tmp_path)

    def digest(inc, scale):
        _write(d, "mgk_dig_helper.py", HELPER.format(inc=inc))
        _write(d, "mgk_dig_block.py", "import numba\n\nfrom mgk_dig_helper import level\n\n"
                                      f"SCALE = {scale}\n\n\n@numba.njit\ndef out(x):\n    return SCALE * level(x)\n")
        for m in ("mgk_dig_block", "mgk_dig_helper"):
            sys.modules.pop(m, None)
        mod = importlib.import_module("mgk_dig_block")
        assert [c.py_func.__name__ for c in callees(mod.out)] == ["level"]
        return code_digest(mod.out)

    sys.path.insert(0, d)
    try:
        first = digest("1.0", "2.0")
        assert digest("1.0", "2.0") == first  # new function objects, the same code
        assert digest("10.0", "2.0") != first  # the callee's file edited
        assert digest("1.0", "3.0") != first  # a number the kernel reads
    finally:
        sys.path.remove(d)
        for m in ("mgk_dig_block", "mgk_dig_helper"):
            sys.modules.pop(m, None)
