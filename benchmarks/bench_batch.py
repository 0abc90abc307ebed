"""Batch throughput of the compiled diagram, and how time grows with T and B.

Run: ``python benchmarks/bench_batch.py``

Scenario-seconds per wall second (B * T / wall time) of ``simulate_batch(record="metrics")``
at B = 1, 100, 1000 on the 1 s study (dt = 1e-4, sampled mode, the paper preset with Omega_z
drawn within +-20 %), on numba's threads (``parallel=True``, as many as cores) and on one
thread (``parallel=False``); then the wall time against T at B = 100 and against B at T = 0.25 s;
then B = 1000 in both modes against the single-thread throughput of the hand-written loop
(``_baseline.py``), the yardstick of the speed targets (20x sampled, 12x continuous), and beside
it ``simulate_batch(lanes=True)``, the lane-wise engine (``compiler/_lanes.py``: 32 scenarios at
once, SIMD across them), with how far its figures are from the scalar engine's; then ROUNDS (7) more
runs of the lane-wise batch, each with the baseline timed right before and right after it, and the
median of their ratios over the rounds whose two baselines agree within 10 % (the figure to read
against the targets: this host's speed changes within seconds); its speed-up from one thread to numba's threads, and the lane-wise
reference ``_lanes.py`` (the paper's loop typed out with the scenarios innermost); last, a
Monte Carlo study of the 1 s study as a user runs it, ``mg.monte_carlo`` (``--mc-runs N``, default
10,000; 0 skips it), in the sampled mode, in the scalar engine and with ``lanes=True``.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import header

import memsgyro_ctrl as mg

DT = 1e-4
#: rounds of the lane-wise batch with the baseline timed around each (_rounds)
ROUNDS = 7
#: how far the baselines before and after a round may differ for the round to count (_rounds)
STABLE = 0.1


def _cfgs(B, seed=0):
    cfg = mg.presets.paper()
    rng = np.random.default_rng(seed)
    return [cfg.replace(Omega_z=float(w)) for w in cfg.plant.Omega_z * (1 + 0.2 * rng.uniform(-1, 1, B))]


def _wall(cfgs, T, parallel=True, repeat=3, mode="sampled", lanes=False, keep=None):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = mg.simulate_batch(cfgs, T=T, dt=DT, mode=mode, record="metrics", parallel=parallel, lanes=lanes)
        best = min(best, time.perf_counter() - t0)
    assert (out.metrics["status"] == "ok").all()
    if keep is not None:
        keep.append(out.metrics)
    return best


def _agreement(scalar, lanes):
    """How the lane-wise engine's figures differ from the scalar engine's on the same scenarios."""
    worst = 0.0
    for col in ("steady_std[0]", "steady_std[1]", "steady_max[0]", "steady_max[1]", "funnel_margin[0]",
                "funnel_margin[1]", "peak_u[0]", "peak_u[1]"):
        a, b = lanes[col].to_numpy(), scalar[col].to_numpy()
        worst = max(worst, float(np.max(np.abs(a - b) / np.abs(b))))
    differ = int(((lanes["transmissions[0]"] != scalar["transmissions[0]"])
                  | (lanes["transmissions[1]"] != scalar["transmissions[1]"])).sum())
    return worst, differ


def _lanes_against(cfg, cd, sampled, thr_base, thr_batch, B=1000, lanes=(16, 64)):
    """The lane-wise reference (``_lanes.py``: the scenarios innermost, AVX2) on the same B scenarios:
    first its numbers against the compiled diagram's on a few of them, then its throughput, on one
    thread per group of lanes and on numba's threads."""
    import numba
    from _lanes import lanes_batch, lanes_inputs, lanes_run

    cfgs = _cfgs(B)
    Cl, grid, tabs = lanes_inputs(cfgs)
    X0 = np.ascontiguousarray(np.stack([cd.x0(cd.pack_config(c), cfg=c)[:8] for c in cfgs], axis=1))
    n = round(1.0 / DT)
    k_from = n // 2
    peak, stop = np.empty((2, B)), np.empty(B, dtype=np.int64)
    check = [0, B // 2, B - 1]
    E = np.empty((n + 1, 2, len(check)))
    pk, st = np.empty((2, len(check))), np.empty(len(check), dtype=np.int64)
    lanes_run(np.ascontiguousarray(Cl[:, check]), grid, tabs, np.ascontiguousarray(X0[:, check]), DT, n, sampled,
              k_from, E, pk, st)
    mode = "sampled" if sampled else "continuous"
    worst = 0.0
    for j, i in enumerate(check):
        e_p = mg.simulate(cfgs[i], T=1.0, dt=DT, mode=mode).e_p
        worst = max(worst, float(np.abs(E[:, :, j] - e_p).max() / np.abs(e_p).max()))
    assert worst <= 1e-9 and (st == n + 1).all(), "the lanes give other numbers than the compiled diagram"
    print(f"      lanes (the scenarios innermost, _lanes.py): e_p of {len(check)} of them within {worst:.1e} of the "
          "compiled diagram's")
    threads = numba.get_num_threads()
    lanes_batch(Cl, grid, tabs, X0, DT, 2, sampled, lanes[0], 0, peak, stop)  # compile (the same array types)
    for L in lanes:
        row = []
        for nt in (1, threads):
            numba.set_num_threads(nt)
            t0 = time.perf_counter()
            lanes_batch(Cl, grid, tabs, X0, DT, n, sampled, L, k_from, peak, stop)
            row.append(B / (time.perf_counter() - t0))
        numba.set_num_threads(threads)
        assert (stop == n + 1).all()
        print(f"      lanes L = {L:3d}: one thread {row[0]:7.1f} scenario-s/s = {row[0] / thr_base:5.2f}x the baseline; "
              f"{threads} threads {row[1]:7.1f} = {row[1] / thr_base:5.2f}x the baseline, {row[1] / thr_batch:4.2f}x "
              "the batch")


def _rounds(baseline, mode, target, rounds=ROUNDS):
    """The lane-wise batch's ratio to the baseline, measured ``rounds`` times with the baseline timed
    right before and right after each batch (best of 7 each): this host's speed changes within
    seconds, and a ratio of two times taken apart can be off by a factor of two. A round counts
    where the two baselines agree within STABLE (the host's speed did not change across it); the
    median of those rounds' ratios is the figure to read against the target."""
    from _common import best_of

    ratios, stable = [], []
    for _ in range(rounds):
        before = best_of(baseline, repeat=7)[0]
        wl = _wall(_cfgs(1000), 1.0, True, 1, mode, lanes=True)
        after = best_of(baseline, repeat=7)[0]
        ratios.append((1000 / wl) * 0.5 * (before + after))
        ok = abs(before / after - 1.0) <= STABLE
        if ok:
            stable.append(ratios[-1])
        print(f"      round {len(ratios)}: baseline {1 / before:6.1f} before, {1 / after:6.1f} after; lanes=True "
              f"{1000 / wl:7.1f} scenario-s/s = {ratios[-1]:5.2f}x the baseline's mean"
              f"{'' if ok else f' (the baseline moved by more than {STABLE:.0%}: not counted)'}")
    if stable:
        stable.sort()
        print(f"      lanes=True against the baseline timed around it: median {stable[len(stable) // 2]:5.2f}x over the "
              f"{len(stable)} of {rounds} rounds the host's speed held, range {stable[0]:5.2f}-{stable[-1]:5.2f}x "
              f"(target {target:.0f}x)")
    else:
        print(f"      lanes=True against the baseline timed around it: the host's speed changed in every one of the "
              f"{rounds} rounds; no ratio to report (target {target:.0f}x)")


def main() -> int:
    header("batch throughput, simulate_batch(record='metrics'), sampled mode, dt = 1e-4")
    mg.simulate_batch(_cfgs(2), T=0.01, dt=DT, mode="sampled", record="metrics")  # compile
    mg.simulate_batch(_cfgs(2), T=0.01, dt=DT, mode="sampled", record="metrics", parallel=False)
    print("\n-- throughput on the 1 s study (scenario-seconds per wall second)")
    base = None
    for B in (1, 100, 1000):
        cfgs = _cfgs(B)
        rep = 5 if B == 1 else (3 if B == 100 else 1)
        w_par = _wall(cfgs, 1.0, True, rep)
        w_ser = _wall(cfgs, 1.0, False, rep)
        thr = B * 1.0 / w_par
        base = base or thr
        print(f"   B = {B:5d}: threads {w_par:8.3f} s -> {thr:7.1f} scenario-s/s ({thr / base:4.2f}x B=1)   "
              f"one thread {w_ser:8.3f} s -> {B / w_ser:7.1f} scenario-s/s   thread speed-up {w_ser / w_par:4.2f}")
    print("\n-- wall time against T (B = 100, threads)")
    ref = None
    for T in (0.25, 0.5, 1.0):
        w = _wall(_cfgs(100), T, True, 3)
        ref = ref or w / T
        print(f"   T = {T:4.2f} s: {w:7.3f} s   per simulated second {w / T:6.3f} s   ({w / T / ref:4.2f}x T=0.25)")
    print("\n-- wall time against B (T = 0.25 s, threads)")
    ref = None
    for B in (10, 100, 1000):
        w = _wall(_cfgs(B), 0.25, True, 3 if B < 1000 else 1)
        ref = ref or w / B
        print(f"   B = {B:5d}: {w:7.3f} s   per scenario {w / B * 1e3:7.2f} ms   ({w / B / ref:4.2f}x B=10)")
    print("\n-- B = 1000 against the hand-written loop on one thread (the 1 s study)")
    from _baseline import baseline_run, constants
    from _common import best_of

    cfg = mg.presets.paper()
    cd = mg.compile(mg.build_closed_loop(cfg))
    x0 = cd.x0(cd.pack_config(cfg), cfg=cfg)
    c, C = constants(cfg), np.asarray(cfg.estimator.centers, float)
    n = round(1.0 / DT)
    e = np.zeros((n + 1, 2))
    for mode, target in (("sampled", 20.0), ("continuous", 12.0)):
        s = mode == "sampled"
        baseline_run(c, C, x0, DT, n, s, e)
        base = best_of(lambda s=s: baseline_run(c, C, x0, DT, n, s, e), repeat=7)[0]
        _wall(_cfgs(2), 0.01, True, 1, mode)
        _wall(_cfgs(40), 0.01, True, 1, mode, lanes=True)  # compile (or load) the lane-wise module
        kept = []
        w = _wall(_cfgs(1000), 1.0, True, 1, mode, keep=kept)
        wl = _wall(_cfgs(1000), 1.0, True, 1, mode, lanes=True, keep=kept)
        thr, thr_base, thr_l = 1000 / w, 1.0 / base, 1000 / wl
        print(f"   {mode:10s}: baseline {thr_base:6.1f} scenario-s/s on one thread; batch {thr:7.1f} scenario-s/s "
              f"= {thr / thr_base:5.2f}x it; lanes=True {thr_l:7.1f} scenario-s/s = {thr_l / thr_base:5.2f}x it, "
              f"{thr_l / thr:4.2f}x the batch (target {target:.0f}x)")
        _rounds(lambda s=s: baseline_run(c, C, x0, DT, n, s, e), mode, target)
        worst, differ = _agreement(*kept)
        print(f"      lanes=True against the scalar engine on the 1000: figures within {worst:.1e} relative; "
              f"transmissions differ in {differ} of the 1000 scenarios")
        wl1 = _wall(_cfgs(1000), 1.0, False, 1, mode, lanes=True)
        print(f"      lanes=True on one thread (parallel=False): {1000 / wl1:7.1f} scenario-s/s; thread speed-up "
              f"{wl1 / wl:4.2f}")
        _lanes_against(cfg, cd, s, thr_base, thr)
    runs = int(sys.argv[sys.argv.index("--mc-runs") + 1]) if "--mc-runs" in sys.argv else 10000
    if runs:
        print(f"\n-- mg.monte_carlo of the 1 s study, {runs} runs, sampled mode")
        spread = {"K": 0.05, "D": 0.2, "Omega_z": 0.2, "disturbance": 0.1}
        mg.monte_carlo(cfg, spread, 4, seed=1, T=0.01, dt=DT, mode="sampled")  # compiled above; warm
        t0 = time.perf_counter()
        mc = mg.monte_carlo(cfg, spread, runs, seed=1, T=1.0, dt=DT, mode="sampled")
        w = time.perf_counter() - t0
        print(f"   {runs} runs in {w:6.1f} s = {runs / w:6.1f} scenario-s/s ({mc.in_funnel_share:.3f} of them in the funnel)")
        t0 = time.perf_counter()
        mcl = mg.monte_carlo(cfg, spread, runs, seed=1, T=1.0, dt=DT, mode="sampled", lanes=True)
        wl = time.perf_counter() - t0
        print(f"   lanes=True: {runs} runs in {wl:6.1f} s = {runs / wl:6.1f} scenario-s/s ({w / wl:4.2f}x; "
              f"{mcl.in_funnel_share:.3f} in the funnel)")
        same = (mcl.runs["status"] == mc.runs["status"]).all()
        print(f"      the same status in every run: {bool(same)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
