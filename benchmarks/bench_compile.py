"""Compile time of the compiled diagrams, cold (empty caches) and cached.

Run: ``python benchmarks/bench_compile.py``

Each measurement is a fresh Python subprocess with ``NUMBA_CACHE_DIR`` and
``MEMSGYRO_CACHE_DIR`` (where the generated modules live) pointing at a new temporary directory
(cold) or at the directory the cold run filled (cached). The child reports the time to import
the toolbox, the time of its first use of the simulation API (which imports python-control, with
scipy.signal and matplotlib: ``import memsgyro_ctrl`` leaves them until then) and the time of the first call of ``simulate`` (the 0.01 s paper run, PPC + MLP +
log quantizer), of ``simulate_batch(record="metrics")``, and of ``simulate`` on a new structure
(the paper's loop with a user's dead-band quantizer block), each minus the time of the same call
once compiled, i.e. the compile (or cache load) time; last, apart, the first
``simulate_batch(lanes=True)`` of 40 scenarios (the lane-wise module, ``compiler/_lanes.py``, in
its one-group and its threaded form).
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
t0 = time.perf_counter()
mg.simulate, mg.simulate_batch, mg.build_closed_loop, mg.kernel_block
t_use = time.perf_counter() - t0
cfg = mg.presets.paper()
def first_and_again(fn):
    t0 = time.perf_counter(); fn(); a = time.perf_counter() - t0
    t0 = time.perf_counter(); fn(); b = time.perf_counter() - t0
    return a - b
sim = first_and_again(lambda: mg.simulate(cfg, T=0.01, dt=1e-4, mode="sampled"))
bat = first_and_again(lambda: mg.simulate_batch([cfg, cfg], T=0.01, dt=1e-4, mode="sampled", record="metrics"))
import numba
@numba.njit(cache=True)
def deadband(t, x, u, p, y):
    for i in range(2):
        y[i] = 0.0 if abs(u[i]) < p[i] else u[i]
def user():
    q = mg.kernel_block(deadband, inputs=["u[0]", "u[1]"], outputs=["u_q[0]", "u_q[1]"], params={"w": (0.5, 0.5)},
                        name="quant")
    mg.simulate(mg.build_closed_loop(cfg, quantizer=q), T=0.01, dt=1e-4, mode="sampled")
usr = first_and_again(user)
lanes = first_and_again(lambda: mg.simulate_batch([cfg] * 40, T=0.01, dt=1e-4, mode="sampled", record="metrics",
                                                  lanes=True))
print(t_import, t_use, sim, bat, usr, lanes)
"""


def _child(cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, MEMSGYRO_CACHE_DIR=cache_dir)
    with tempfile.TemporaryDirectory() as work:
        src = os.path.join(work, "child.py")  # a file, so that the user's kernel can be cached too
        with open(src, "w") as fh:
            fh.write(_CHILD)
        out = subprocess.run([sys.executable, src], env=env, capture_output=True, text=True, check=True, cwd=work)
    return [float(v) for v in out.stdout.split()[-6:]]


def main() -> int:
    header("compile time: cold (fresh NUMBA_CACHE_DIR) and cached, each in a new subprocess")
    with tempfile.TemporaryDirectory() as d:
        cold = _child(d)
        cached = [_child(d) for _ in range(2)][-1]
    for label, (imp, use, sim, bat, usr, lanes) in (("cold  ", cold), ("cached", cached)):
        print(f"   {label}: import {imp:6.2f} s   first use (python-control) +{use:5.2f} s   "
              f"first simulate() +{sim:6.2f} s   first simulate_batch(record='metrics') +{bat:6.2f} s   "
              f"a new structure (user block) +{usr:6.2f} s   total {imp + use + sim + bat + usr:6.2f} s")
        print(f"           the lane-wise module (first simulate_batch(lanes=True), its serial and threaded "
              f"forms) +{lanes:6.2f} s")
    print(f"   cached, compile alone (the three first calls): {sum(cached[2:5]):.2f} s")
    print(f"   cold / cached (total without the lanes): {sum(cold[:5]) / sum(cached[:5]):.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
