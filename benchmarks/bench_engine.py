"""The fast engine against a plain hand-written numba kernel of the same loop.

Run: ``python benchmarks/bench_engine.py``

The baseline (``benchmarks/_baseline.py``) is the one place where the loop's equations are
typed out again: it is the fastest kernel we could write for one structure (PPC law, MLP,
logarithmic quantizer), with scalar locals for the state and only ``e_p`` recorded. The
benchmark checks that it produces the same ``e_p`` as the toolbox, then times, on the 1 s
study at dt = 1e-4 (10,000 steps):

- ``engine.run_one`` (the compiled call behind ``simulate(engine="fast")``) recording every
  signal, and recording only the end points (``stride = n_steps``);
- ``engine.run_metrics`` (the in-loop metrics of ``simulate_batch(record="metrics")``);
- ``simulate()`` as a user calls it (packing, the compiled call, building the result);

each in both modes, and prints each time and its ratio to the baseline.
"""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _baseline import baseline_run, constants
from _common import best_of, header

import memsgyro_ctrl as mg
from memsgyro_ctrl import engine as E

T, DT = 1.0, 1e-4
TARGET = 1.5


def _runs(mode, mode_name, cfg, c, C, x0, p, n, e_base, out_x, out_sig, info, met):
    """The timed calls of one mode, by label."""
    return {
        "baseline (hand-written)": lambda: baseline_run(c, C, x0, DT, n, mode == 1, e_base),
        "engine.run_one, every signal": lambda: E.run_one(p, C, x0, 0, 0, 1, mode, 0.0, DT, n, 1, 1e9, out_x,
                                                           out_sig, info),
        "engine.run_one, end points only": lambda: E.run_one(p, C, x0, 0, 0, 1, mode, 0.0, DT, n, n, 1e9, out_x,
                                                              out_sig, info),
        "engine.run_metrics (in-loop metrics)": lambda: E.run_metrics(p, C, x0, 0, 0, 1, mode, 0.0, DT, n, 0.5,
                                                                      1e9, met),
        "mg.simulate(engine='fast')": lambda: mg.simulate(cfg, T=T, dt=DT, mode=mode_name),
    }


def main(repeat: int = 15) -> int:
    header("fast engine vs a hand-written numba kernel (PPC + MLP + log quantizer, paper preset, T = 1 s, dt = 1e-4)")
    cfg = mg.presets.paper()
    n = round(T / DT)
    c, C = constants(cfg), np.asarray(cfg.estimator.centers, float)
    x0 = E.initial_state(cfg, "ppc", "mlp")
    p = E.pack_params(cfg)
    e_base = np.zeros((n + 1, 2))
    out_x = np.zeros((n + 1, x0.size))
    out_sig = np.zeros((n + 1, E.NSIG, 2))
    info = np.zeros(6)
    met = np.zeros(E.NMET)
    worst = 0.0
    for mode_name, mode in (("continuous", 0), ("sampled", 1)):
        # same results first (this also compiles everything)
        m = baseline_run(c, C, x0, DT, n, mode == 1, e_base)
        E.run_one(p, C, x0, 0, 0, 1, mode, 0.0, DT, n, 1, 1e9, out_x, out_sig, info)
        res = mg.simulate(cfg, T=T, dt=DT, mode=mode_name)
        E.run_metrics(p, C, x0, 0, 0, 1, mode, 0.0, DT, n, 0.5, 1e9, met)
        assert m == n + 1 and int(info[5]) == n + 1, "a run stopped early"
        diff = float(np.abs(out_sig[:, E.S_EP, :] - e_base).max())
        assert diff == 0.0 and np.array_equal(res.e_p, e_base), f"e_p differs from the baseline by {diff:g}"
        print(f"\n-- mode {mode_name}: e_p of the toolbox and of the baseline are identical "
              f"(max |difference| = {diff:g} over {n + 1} samples x 2 axes)")
        runs = _runs(mode, mode_name, cfg, c, C, x0, p, n, e_base, out_x, out_sig, info, met)
        # interleave the rounds so that a change of load on the machine hits all alike
        times = {k: [] for k in runs}
        for _ in range(repeat):
            for k, fn in runs.items():
                times[k].append(best_of(fn, repeat=1)[0])
        base = min(times["baseline (hand-written)"])
        for k, ts in times.items():
            best, med = min(ts), float(np.median(ts))
            ratio = best / base
            if k.startswith("engine.run_one, every"):
                worst = max(worst, ratio)
            print(f"   {k:40s} best {best * 1e3:7.2f} ms  median {med * 1e3:7.2f} ms  ratio to baseline {ratio:5.2f}")
    ok = worst <= TARGET
    print(f"\nrun_one (every signal recorded) is within {worst:.2f}x of the baseline "
          f"({'meets' if ok else 'misses'} the {TARGET}x target)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
