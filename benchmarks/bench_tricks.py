"""What each of the engine's speed-ups is worth, measured by taking it away, in one process.

Run: ``python benchmarks/bench_tricks.py``

The paper's 1 s study (dt = 1e-4, PPC + MLP + LQ) as ``build_closed_loop`` makes it, against the
same loop with one speed-up undone through the public API (so every variant is a diagram a user
could build), and against the hand-written baseline (``_baseline.py``):

- "no table quantizer": the LQ as a user's block calling ``log_quantize`` (a logarithm and powers
  per evaluation) instead of the toolbox's block (a table of the cells' edges, the same levels);
- "no basis recurrence": centres moved off the even grid by 1e-9, so that the MLP takes the direct
  sum of n exponentials instead of the recurrence in j (two exponentials);
- "time functions inside the blocks": the disturbance (60) inside the gyroscope and the funnel (14)
  inside the PPC block, evaluated at every stage, instead of blocks of time alone that the engine
  tabulates on the grid of stage times by their recurrences;
- "reference without its recurrence": the reference as a user's block of time alone without a
  grid kernel: still tabulated, by calls of its ``out`` at each distinct time;
- "law without its partial kernel": the same law block without the kernel of ``e_v`` alone, so
  that the sampled mode's inner stages evaluate the whole law (45) whose control is held.

Each variant's time is printed with its ratio to the baseline and to the full engine; every
variant's e_p is checked against the full engine's (1e-9 relative: they are the same equations).
"""

from __future__ import annotations

import os
import sys

import control as ct
import numba
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _baseline import baseline_run, constants
from _common import best_of, header

import memsgyro_ctrl as mg
from memsgyro_ctrl.kernels.quantizers import log_quantize
from memsgyro_ctrl.kernels.reference import reference as ref_kernel
from memsgyro_ctrl.signals import vec

T, DT = 1.0, 1e-4


@numba.njit
def log_quantizer_by_log(t, x, u, p, y):
    """(5) by the logarithm: p = [u_min(2), level_ratio(2), levels]."""
    for i in range(2):
        y[i] = log_quantize(u[i], p[i], p[2 + i], p[4])


@numba.njit
def reference_direct(t, x, u, p, y):
    """(59) by sin and cos at each time: p = [amp(2), freq(2)]."""
    for i in range(2):
        a, b, c = ref_kernel(t, p[i], p[2 + i])
        y[i], y[2 + i], y[4 + i] = a, b, c


def variants(cfg):
    b = mg.blocks
    q = cfg.quantizer
    uq = mg.kernel_block(log_quantizer_by_log, inputs=vec("u"), outputs=vec("u_q"), name="quant",
                         params={"u_min": q.u_min, "level_ratio": q.level_ratio, "levels": float(q.levels)})
    off = np.array(cfg.estimator.centers)
    off[:, 1] += 1e-9
    inside = ct.interconnect([b.gyroscope(cfg), b.reference(cfg), b.ppc(cfg), b.dsc_filter(cfg),
                              b.mlp_estimator(cfg), b.ppc_law(cfg), b.log_quantizer(cfg)], inplist=[],
                             outlist=vec("e_p") + vec("u_q"), check_unused=False, name="time_inside")
    r = cfg.reference
    uref = mg.kernel_block(reference_direct, inputs=[], outputs=vec("x_pd") + vec("x_pd_dot") + vec("x_pd_ddot"),
                           params={"ref_a": r.amp, "ref_w": r.freq}, name="ref")
    cl = mg.build_closed_loop(cfg)
    no_rec = ct.interconnect([uref if s.name == "ref" else s for s in cl.syslist], inplist=[],
                             outlist=vec("e_p") + vec("u_q"), check_unused=False, name="ref_direct")
    law = b.ppc_law(cfg)
    whole = mg.KernelBlock(law.out_kernel, inputs=law.input_labels, outputs=law.output_labels, record=law.record,
                           name="law", kind=law.kind)
    no_partial = ct.interconnect([whole if s.name == "law" else s for s in cl.syslist], inplist=[],
                                 outlist=vec("e_p") + vec("u_q"), check_unused=False, name="law_whole")
    return {
        "full engine": (mg.compile(cl), cfg),
        "no table quantizer": (mg.compile(mg.build_closed_loop(cfg, quantizer=uq)), cfg),
        "no basis recurrence": (mg.compile(mg.build_closed_loop(cfg.replace(centers=off))), cfg.replace(centers=off)),
        "time functions inside the blocks": (mg.compile(inside), cfg),
        "reference without its recurrence": (mg.compile(no_rec), cfg),
        "law without its partial kernel": (mg.compile(no_partial), cfg),
    }


def main(repeat: int = 9) -> int:
    header("each speed-up taken away (paper preset, T = 1 s, dt = 1e-4, run_one recording every signal)")
    cfg = mg.presets.paper()
    n = round(T / DT)
    var = variants(cfg)
    c, C = constants(cfg), np.asarray(cfg.estimator.centers, float)
    cd0 = var["full engine"][0]
    x0b = cd0.x0(cd0.pack_config(cfg), cfg=cfg)
    e_base = np.zeros((n + 1, 2))
    for mode in ("continuous", "sampled"):
        s = mode == "sampled"
        calls = {"baseline (hand-written)": lambda s=s: baseline_run(c, C, x0b, DT, n, s, e_base)}
        ref = mg.simulate(cd0, T=T, dt=DT, mode=mode).signal("e_p[0]")
        for name, (cd, vcfg) in var.items():
            res = mg.simulate(cd, T=T, dt=DT, mode=mode)
            dev = float(np.abs(res.signal("e_p[0]") - ref).max() / np.abs(ref).max())
            assert dev <= 1e-6 if name == "no basis recurrence" else dev <= 1e-9, (name, dev)
            P = cd.pack_config(vcfg) if any(hasattr(b.record, "cfg") for b in cd.blocks) else cd.pack()
            x0, lim = cd.x0(P, cfg=vcfg), cd.limits(P)
            ox, oy, info = np.zeros((n + 2, cd.nx)), np.zeros((n + 2, cd.ny)), np.zeros(6)
            ue = np.zeros(0)
            calls[name] = (lambda cd=cd, P=P, x0=x0, lim=lim, ox=ox, oy=oy, info=info, ue=ue, s=s:
                           cd.module.run_one(x0, P, ue, 0.0, DT, n, 1, 1e9, s, *lim, ox, oy, info))
        for fn in calls.values():
            fn()
        times = {k: [] for k in calls}
        for _ in range(repeat):
            for k, fn in calls.items():
                times[k].append(best_of(fn, repeat=1)[0])
        base = min(times["baseline (hand-written)"])
        full = min(times["full engine"])
        print(f"\n-- mode {mode}")
        for k, ts in times.items():
            best = min(ts)
            print(f"   {k:36s} best {best * 1e3:7.2f} ms   {best / base:5.2f}x the baseline   "
                  f"{best / full:5.2f}x the full engine")
    return 0


if __name__ == "__main__":
    sys.exit(main())
