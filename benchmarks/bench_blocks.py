"""Where a stage's time goes: each block's kernel of the paper's loop timed alone.

Run: ``python benchmarks/bench_blocks.py``

The compiled diagram's inner-stage evaluation (``evaluate_inner``, both modes) and then each
kernel call it makes, each called 200,000 times in a loop of its own on the signals of the
paper's loop at t = 0.5 s (the time nudged by 1e-9 per call). A kernel timed alone is bound by
its own dependency chain; inside the step it overlaps with other work, so the parts do not add
up to the whole: read them as where the arithmetic is, not as a budget.
"""

from __future__ import annotations

import importlib.util
import os
import re
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import header

import memsgyro_ctrl as mg

N = 200_000


def _best(fn, repeat=5):
    fn(10)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(N)
        best = min(best, time.perf_counter() - t0)
    return best / N


def main() -> int:
    header("each block's kernel of the paper's loop alone (paper preset, the state at t = 0.5 s)")
    cfg = mg.presets.paper()
    cd = mg.compile(mg.build_closed_loop(cfg))
    P = cd.pack_config(cfg)
    res = mg.simulate(cfg, T=0.5, dt=1e-4, mode="sampled")
    x, t = np.ascontiguousarray(res.states[-1]), float(res.t[-1])
    mod = cd.module
    with open(mod.__file__, encoding="utf-8") as fh:
        src = fh.read()
    inner = re.search(r"def evaluate_inner\(.*?\):\n(.*?)\n\n\n", src, re.DOTALL).group(1).split("\n")
    calls = list(dict.fromkeys(line.strip() for line in inner if re.match(r"\s+k\d+_(out|rhs|partial)\(", line)))
    code = f"import numba\nimport numpy as np\nfrom {mod.__name__} import *\n"
    for i, call in enumerate(calls):
        code += (f"@numba.njit\ndef f{i}(t, x, P, Y, U, dx, n):\n    for _ in range(n):\n        t += 1e-9\n"
                 f"        {call}\n    return dx[0] + Y[0]\n")
    code += ("@numba.njit\ndef whole(t, x, P, Y, U, dx, hbuf, TB, n, sampled):\n    uext = np.zeros(1)\n"
             "    for _ in range(n):\n        t += 1e-9\n        evaluate_inner(t, x, P, uext, dx, Y, U, sampled, hbuf, TB, 1)\n"
             "    return dx[0]\n")
    # the benchmark's own loops around the module's functions, as a module of their own
    tmp = tempfile.mkdtemp(prefix="bench_blocks-")
    path = os.path.join(tmp, "bench_blocks_loops.py")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(code)
    spec = importlib.util.spec_from_file_location("bench_blocks_loops", path)
    loops = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(loops)
    ns = vars(loops)
    Y, U, dx = np.zeros(cd.ny), np.zeros(mod.NU), np.zeros(cd.nx)
    TB = np.zeros((2 * mod.CH + 1, mod.NT))
    mod.fill_time(t, 5e-5, 2 * mod.CH + 1, P, TB)
    mod.evaluate_direct(t, x, P, np.zeros(1), dx, Y, U)
    hbuf = np.array([Y[k] for k in cd.plan.slots])
    for sampled in (True, False):
        ns_per = _best(lambda n, s=sampled: ns["whole"](t, x.copy(), P, Y.copy(), U.copy(), dx.copy(), hbuf, TB, n, s))
        print(f"   evaluate_inner, {'sampled' if sampled else 'continuous'} mode: {ns_per * 1e9:7.1f} ns")
    names = {f"k{bi}": f"{b.name} ({b.kind})" for bi, b in enumerate(cd.blocks)}
    for i, call in enumerate(calls):
        f = ns[f"f{i}"]
        ns_per = _best(lambda n, f=f: f(t, x.copy(), P, Y.copy(), U.copy(), dx.copy(), n))
        k, role = call.split("(")[0].split("_")
        print(f"   {ns_per * 1e9:7.1f} ns   {names[k]:28s} {role}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
