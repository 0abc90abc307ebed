"""Compile time of the fast engine, cold (empty numba cache) and cached.

Run: ``python benchmarks/bench_compile.py``

Each measurement is a fresh Python subprocess with ``NUMBA_CACHE_DIR`` pointing at a new
temporary directory (cold) or at the directory the cold run filled (cached). The child
reports the time to import the toolbox and the time of the first call of ``simulate``
(the 0.01 s paper run, PPC + MLP + log quantizer) and of ``simulate_batch(record="metrics")``,
each minus the time of the same call once compiled, i.e. the compile (or cache load) time.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import header

_CHILD = """
import time
t0 = time.perf_counter()
import memsgyro_ctrl as mg
t_import = time.perf_counter() - t0
cfg = mg.presets.paper()
def first_and_again(fn):
    t0 = time.perf_counter(); fn(); a = time.perf_counter() - t0
    t0 = time.perf_counter(); fn(); b = time.perf_counter() - t0
    return a - b
sim = first_and_again(lambda: mg.simulate(cfg, T=0.01, dt=1e-4, mode="sampled"))
bat = first_and_again(lambda: mg.simulate_batch([cfg, cfg], T=0.01, dt=1e-4, mode="sampled", record="metrics"))
print(t_import, sim, bat)
"""


def _child(cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, check=True)
    return [float(v) for v in out.stdout.split()[-3:]]


def main() -> int:
    header("compile time: cold (fresh NUMBA_CACHE_DIR) and cached, each in a new subprocess")
    with tempfile.TemporaryDirectory() as d:
        cold = _child(d)
        cached = [_child(d) for _ in range(2)][-1]
    for label, (imp, sim, bat) in (("cold  ", cold), ("cached", cached)):
        print(f"   {label}: import {imp:6.2f} s   first simulate() +{sim:6.2f} s   "
              f"first simulate_batch(record='metrics') +{bat:6.2f} s   total {imp + sim + bat:6.2f} s")
    print(f"   cold / cached (total): {sum(cold) / sum(cached):.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
