"""The compiled diagram against a plain hand-written numba kernel of the same loop.

Run: ``python benchmarks/bench_engine.py``

The baseline (``benchmarks/_baseline.py``) is the one place where the loop's equations are
typed out again: a straightforward fused kernel for one structure (PPC law, MLP, logarithmic
quantizer) in the equations' direct form, with scalar locals for the state and only ``e_p``
recorded. A second reference, ``benchmarks/_fused.py``, fuses the toolbox's own kernels by hand
(every fast form the engine uses, the state in scalar locals, no signal vector, only the funnel
checked): the same arithmetic as the engine, so the ratio of the engine to it is what the
generated code's generality costs. The benchmark checks that both produce the toolbox's ``e_p``,
then times, on the 1 s study at dt = 1e-4 (10,000 steps):

- ``run_one`` of the compiled diagram (the call behind ``simulate(engine="fast")``) recording
  every signal, and recording only the end points (``stride = n_steps``);
- ``run_metrics`` (the in-loop metrics of ``simulate_batch(record="metrics")``);
- ``simulate()`` as a user calls it (packing, the compiled call, building the result);
- the same loop with a user's block (``mg.kernel_block``) in place of the toolbox's quantizer:
  the same arithmetic, so it should run at the same speed;

each in both modes, and prints each time and its ratios to the baseline and to the hand-fused loop.
"""

from __future__ import annotations

import os
import sys

import numba
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _baseline import baseline_run, constants
from _common import best_of, header
from _fused import fused_inputs, fused_run

import memsgyro_ctrl as mg
from memsgyro_ctrl.batch import _metric_signals
from memsgyro_ctrl.kernels.quantizers import log_quantize
from memsgyro_ctrl.signals import vec
from memsgyro_ctrl.simulate import structure_diagram

T, DT = 1.0, 1e-4
#: run_one against the hand-written loop: at most this ratio in both modes.
TARGET = 0.35
#: e_p of the compiled loop against the hand-written one (the same equations; the compiled blocks
#: evaluate the basis and the time functions by recurrences: rounding-level differences).
E_RTOL = 1e-9


@numba.njit
def user_log_quantizer(t, x, u, p, y):
    """The logarithmic quantizer (5) written as a user would: p = [u_min(2), level_ratio(2), levels]."""
    for i in range(2):
        y[i] = log_quantize(u[i], p[i], p[2 + i], p[4])


def _compiled(cd, cfg):
    P = cd.pack_config(cfg) if any(hasattr(b.record, "cfg") for b in cd.blocks) else cd.pack()
    x0 = cd.x0(P, cfg=cfg)
    return P, x0, cd.limits(P)


def _runs(mode_name, cfg, c, C, x0b, n, e_base, cd, ucd, fused):
    """The timed calls of one mode, by label."""
    s = mode_name == "sampled"
    fc, fgrid, ftabs = fused
    e_fused = np.zeros_like(e_base)
    P, x0, lim = _compiled(cd, cfg)
    Pu, x0u, limu = _compiled(ucd, cfg)
    ox, oy, info = np.zeros((n + 2, cd.nx)), np.zeros((n + 2, cd.ny)), np.zeros(6)
    ue = np.zeros(0)
    tr, acc, pk = _metric_signals(cd)
    met = np.zeros(6 + tr.size + 2 * acc.size + lim[0].size + pk.size)
    m = cd.module
    return {
        "baseline (hand-written)": lambda: baseline_run(c, C, x0b, DT, n, s, e_base),
        "hand-fused from the toolbox's kernels": lambda: fused_run(fc, fgrid, ftabs, x0b, DT, n, s, e_fused),
        "run_one, every signal": lambda: m.run_one(x0, P, ue, 0.0, DT, n, 1, 1e9, s, *lim, ox, oy, info),
        "run_one, end points only": lambda: m.run_one(x0, P, ue, 0.0, DT, n, n, 1e9, s, *lim, ox, oy, info),
        "run_metrics (in-loop metrics)": lambda: m.run_metrics(x0, P, ue, 0.0, DT, n, 0.5, 1e9, s, *lim, tr, acc, pk,
                                                               met),
        "run_one, a user's quantizer block": lambda: ucd.module.run_one(x0u, Pu, ue, 0.0, DT, n, 1, 1e9, s, *limu,
                                                                       ox, oy, info),
        "mg.simulate(engine='fast')": lambda: mg.simulate(cfg, T=T, dt=DT, mode=mode_name),
    }


def main(repeat: int = 15) -> int:
    header("compiled diagram vs a hand-written numba kernel (PPC + MLP + log quantizer, paper preset, T = 1 s, "
           "dt = 1e-4)")
    cfg = mg.presets.paper()
    n = round(T / DT)
    c, C = constants(cfg), np.asarray(cfg.estimator.centers, float)
    cd = structure_diagram(cfg)
    q = cfg.quantizer
    uq = mg.kernel_block(user_log_quantizer, inputs=vec("u"), outputs=vec("u_q"), name="quant",
                         params={"u_min": q.u_min, "level_ratio": q.level_ratio, "levels": float(q.levels)})
    ucd = mg.compile(mg.build_closed_loop(cfg, quantizer=uq))
    x0b = cd.x0(cd.pack_config(cfg), cfg=cfg)
    e_base = np.zeros((n + 1, 2))
    fused = fused_inputs(cfg)
    worst = 0.0
    for mode_name in ("continuous", "sampled"):
        # same results first (this also compiles everything)
        m = baseline_run(c, C, x0b, DT, n, mode_name == "sampled", e_base)
        res = mg.simulate(cfg, T=T, dt=DT, mode=mode_name)
        ures = mg.simulate(ucd, T=T, dt=DT, mode=mode_name)
        assert m == n + 1 and res.n == n + 1, "a run stopped early"
        diff = float(np.abs(res.e_p - e_base).max() / np.abs(e_base).max())
        assert diff <= E_RTOL, f"e_p differs from the baseline by {diff:g} (relative)"
        udiff = float(np.abs(ures.e_p - res.e_p).max() / np.abs(e_base).max())
        assert udiff <= E_RTOL, "the user's quantizer block gives other numbers"
        e_fused = np.zeros_like(e_base)
        assert fused_run(*fused, x0b, DT, n, mode_name == "sampled", e_fused) == n + 1
        fdiff = float(np.abs(e_fused - res.e_p).max() / np.abs(e_base).max())
        assert fdiff <= E_RTOL, "the hand-fused loop gives other numbers"
        print(f"\n-- mode {mode_name}: e_p of the toolbox and of the baseline agree to {diff:.1e} relative, "
              f"the loop with the user's block to {udiff:.1e}, the hand-fused loop to {fdiff:.1e} "
              f"({n + 1} samples x 2 axes)")
        runs = _runs(mode_name, cfg, c, C, x0b, n, e_base, cd, ucd, fused)
        for fn in runs.values():
            fn()
        # interleave the rounds so that a change of load on the machine hits all alike
        times = {k: [] for k in runs}
        for _ in range(repeat):
            for k, fn in runs.items():
                times[k].append(best_of(fn, repeat=1)[0])
        base = min(times["baseline (hand-written)"])
        fused_best = min(times["hand-fused from the toolbox's kernels"])
        for k, ts in times.items():
            best, med = min(ts), float(np.median(ts))
            ratio = best / base
            if k.startswith("run_one, every"):
                worst = max(worst, ratio)
            print(f"   {k:40s} best {best * 1e3:7.2f} ms  median {med * 1e3:7.2f} ms  ratio to baseline {ratio:5.2f}"
                  f"  to the hand-fused loop {best / fused_best:5.2f}")
    ok = worst <= TARGET
    print(f"\nrun_one (every signal recorded) takes {worst:.2f}x the baseline's time in the slower mode "
          f"({'meets' if ok else 'misses'} the {TARGET}x target)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
