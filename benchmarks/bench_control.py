"""The fast engine against ``engine="control"`` (python-control's ``input_output_response``).

Run: ``python benchmarks/bench_control.py [--horizons 0.01,0.02] [--full-budget SECONDS]``

Both engines simulate the same configuration (the runnable paper preset, PPC + MLP + log
quantizer, continuous time) at dt = 1e-4. The control engine integrates the stiff loop
with ``solve_ivp`` (RK45, rtol 1e-8, max_step = dt, the defaults of ``simulate``); in the
first tens of milliseconds the law's boundary layer makes it take very small steps, and a
run of the full 1 s study takes far longer than a benchmark should. So by default it is
timed on short horizons only, and the printout says so: no time is extrapolated. With
``--full-budget S`` the full 1 s is attempted in a subprocess and reported if it finishes
within S seconds (else the printout says that it did not).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import best_of, header

import memsgyro_ctrl as mg

DT = 1e-4

_CHILD = """
import time, memsgyro_ctrl as mg
cfg = mg.presets.paper()
t0 = time.perf_counter()
r = mg.simulate(cfg, T=1.0, dt=1e-4, engine="control", on_violation="stop", max_wall_time=float("inf"))
print(time.perf_counter() - t0, r.n, r.completed)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="0.01,0.02", help="comma-separated horizons in s (default 0.01,0.02)")
    ap.add_argument("--full-budget", type=float, default=0.0,
                    help="also try the control engine on the full 1 s, for at most this many seconds")
    args = ap.parse_args(argv)
    header("fast engine vs engine='control' (paper preset, PPC + MLP + log quantizer, continuous, dt = 1e-4)")
    cfg = mg.presets.paper()
    mg.simulate(cfg, T=0.01, dt=DT)  # compile
    full_fast, _ = best_of(lambda: mg.simulate(cfg, T=1.0, dt=DT, mode="continuous"), repeat=5)
    print(f"   fast engine, full 1 s study: {full_fast * 1e3:.1f} ms")
    for h in [float(v) for v in args.horizons.split(",")]:
        fast, _ = best_of(lambda h=h: mg.simulate(cfg, T=h, dt=DT, mode="continuous"), repeat=7)
        t0 = time.perf_counter()
        ref = mg.simulate(cfg, T=h, dt=DT, engine="control", on_violation="stop", max_wall_time=float("inf"))
        ctrl = time.perf_counter() - t0
        f = mg.simulate(cfg, T=h, dt=DT, mode="continuous")
        dev = float(abs(ref.e_p - f.e_p).max())
        print(f"   T = {h:g} s: control {ctrl:8.2f} s   fast {fast * 1e3:8.2f} ms   ratio control/fast {ctrl / fast:10.0f}"
              f"   (max |e_p difference| {dev:.2e}: RK4 at dt=1e-4 is not converged in the stiff transient)")
    print("   with the quantizer, engine='control' was timed on these horizons only, not on the full 1 s study; "
          "no time is extrapolated to 1 s (the full study without the quantizer follows).")
    # The full 1 s study on the same configuration without the quantizer: here python-control's
    # LSODA gets through the stiff transient, so both engines run the whole study.
    header("the full 1 s study without the quantizer: engine='control' (LSODA) vs the fast engine")
    mg.simulate(cfg, T=0.01, dt=DT, quantizer=None)  # compile this structure
    fast_noq, _ = best_of(lambda: mg.simulate(cfg, T=1.0, dt=DT, mode="continuous", quantizer=None), repeat=5)
    t0 = time.perf_counter()
    ref = mg.simulate(cfg, T=1.0, dt=DT, engine="control", quantizer=None, method="LSODA", rtol=1e-8, atol=1e-10)
    ctrl_noq = time.perf_counter() - t0
    fine = mg.simulate(cfg, T=1.0, dt=1e-6, quantizer=None, stride=100)
    coarse = mg.simulate(cfg, T=1.0, dt=DT, quantizer=None)
    print(f"   T = 1 s, no quantizer: control (LSODA, rtol 1e-8) {ctrl_noq:.2f} s   fast {fast_noq * 1e3:.2f} ms   "
          f"ratio control/fast {ctrl_noq / fast_noq:.0f}")
    print(f"   max |e_p| difference: control vs fast at dt = 1e-6 {abs(ref.e_p - fine.e_p).max():.1e}; "
          f"control vs fast at dt = 1e-4 {abs(ref.e_p - coarse.e_p).max():.1e} (RK4 at 1e-4 in the transient)")
    if args.full_budget > 0:
        try:
            out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True,
                                 timeout=args.full_budget, check=True).stdout.split()
            t_full = float(out[0])
            print(f"   full 1 s study: control {t_full:.1f} s, fast {full_fast * 1e3:.1f} ms, "
                  f"ratio {t_full / full_fast:.0f}")
        except subprocess.TimeoutExpired:
            print(f"   full 1 s study: engine='control' did not finish within the budget of {args.full_budget:g} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
