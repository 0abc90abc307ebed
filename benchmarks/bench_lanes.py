"""Where the lane-wise engine's time goes: each lane loop timed alone, then blocks taken out.

Run: ``python benchmarks/bench_lanes.py``

The lane-wise module of the paper's loop (``compiler/_lanes.py``, 32 scenarios at once):

1. each of its lane functions (a block's part of an evaluation, one loop over the lanes) called
   2,000 times on the workspace at t = 0, and the two evaluations and the check, in ns a lane; the
   refill of the time table (one chunk of CH steps), all lanes with the preset's parameters and each
   lane with a disturbance of its own (a Monte Carlo run's), in ns a lane-step;
2. one group of 32 copies of the preset run for the 1 s study (10,000 steps) by copies of the
   generated module with parts taken out (the estimator at the inner stages, the inner
   evaluations, both evaluations, the time table's refill), in ns a lane-step, interleaved: what
   the full run minus a copy gives is what that part costs inside the loop. The copies compute
   other numbers (a part taken out leaves its signals as they were); only their time is read.

Before them, part 0: the straight-line ``vexp`` and ``vlog`` in a loop over 32 lanes (four
independent calls a lane), ns a lane-call, and in cycles for one call on a vector of four lanes at
the clock a chain of dependent additions gives (three cycles each on Zen 3): what the estimator's
four ``exp`` and the PPC block's two ``log`` a lane cost at most, set against the lane functions of
part 1. Their loops are compiled with ``error_model="numpy"``, as the engine's are: under numba's
default model the test of a division by zero in ``vexp`` keeps a loop from vectorising.

The copies are compiled here without numba's cache (about 35 s each). Timings of small loops
alone are optimistic (their data stays in the first-level cache); the differences of part 2 are
the figures to read, to about 15 ns a lane-step on this shared machine.
"""

from __future__ import annotations

import importlib.util
import os
import re
import sys
import tempfile
import time

import numba
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import header

import memsgyro_ctrl as mg
from memsgyro_ctrl.batch import _metric_signals, pack_batch
from memsgyro_ctrl.compiler import compile_interleaved, lane_module, lane_source
from memsgyro_ctrl.compiler._stack import data_pointer
from memsgyro_ctrl.kernels.vmath import vexp, vlog
from memsgyro_ctrl.simulate import structure_diagram

R = 2000
STEPS = 10_000


def _timers(lm, names):
    """numba loops calling each lane function R times (compiled against the module's globals)."""
    sh = ", SH" if hasattr(lm, "TB_SIZE") else ""  # the flags of shared columns (modules since they have them)
    src = ["import numba", "import numpy as np", "", "@numba.njit", "def fill(P, TB, TS, TU, SH):",
           f"    fill_time(0.0, 0.5e-4, 2 * CH + 1, P, TB, LANES, TS, TU{sh})", "", "@numba.njit",
           "def fill_n(P, TB, TS, TU, SH, R):", "    for r in range(R):",
           f"        fill_time(0.0, 0.5e-4, 2 * CH + 1, P, TB, LANES, TS, TU{sh})"]
    for n in names:
        call = {"evaluate_inner": f"{n}(0.0, Wp, Pp, TBp, ti, uext, True)",
                "ok": "ok(Wp, 1e9, lo, hi, OK)"}.get(n, f"{n}(0.0, Wp, Pp, TBp, ti, uext)")
        # ti an int64 as in the module's own loops (a literal 1 would compile a second version of each
        # lane function, without the interleaving compile_interleaved gave some of them)
        src += ["", "@numba.njit", f"def t_{n}(W, P, TB, uext, OK, lo, hi, R):",
                "    Wp, Pp, TBp = data_pointer(W), data_pointer(P), data_pointer(TB)", "    ti = np.int64(1)",
                "    for r in range(R):", f"        {call}"]
    g = dict(vars(lm))
    exec("\n".join(src), g)  # noqa: S102 (the benchmark's own generated text)
    return g


def _tables(lm):
    """The time table's arrays ``TB, TS, TU, SH``: one buffer for TB, TS and the flags SH, as the
    module's loops allocate it (``lane_header``), or, for a module from before the flags, three
    arrays (SH then unused)."""
    L, rows = lm.LANES, 2 * lm.CH + 1
    if hasattr(lm, "TB_SIZE"):
        buf = np.zeros(lm.TB_SIZE + lm.TS_SIZE + lm.NT1)
        TB = buf[:lm.TB_SIZE].reshape(rows, lm.NT1, L)
        TS = buf[lm.TB_SIZE:lm.TB_SIZE + lm.TS_SIZE].reshape(rows, lm.NT1)
        return TB, TS, np.zeros((rows, lm.NT1)), buf[lm.TB_SIZE + lm.TS_SIZE:]
    return np.zeros((rows, lm.NT1, L)), np.zeros((rows, lm.NT1)), np.zeros((rows, lm.NT1)), np.zeros(lm.NT1)


def _copy(src: str, name: str, d: str):
    """A copy of the generated module without numba's cache, imported under its own name."""
    path = os.path.join(d, f"bench_lanes_{name}.py")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(src.replace("cache=True", "cache=False"))
    spec = importlib.util.spec_from_file_location(f"bench_lanes_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    compile_interleaved(mod)
    return mod


def _empty(src: str, fn: str) -> str:
    """``fn``'s body replaced by ``pass``."""
    return re.sub(rf"(def {fn}\(.*?\):\n)(.*?)\n\n\n", lambda m: m.group(1) + "    pass\n\n\n", src, count=1,
                  flags=re.DOTALL)


def _without_call(src: str, fn: str, call: str) -> str:
    """``fn`` without its call of ``call``."""
    i = src.index(f"def {fn}(")
    j = src.index("\n\n\n", i)
    body = src[i:j].replace(f"    {call}(t, Wp, Pp, TBp, ti, uext)\n", "    pass\n")
    return src[:i] + body + src[j:]


def _four_calls(f):
    """A loop over 32 lanes making four independent calls of ``f`` a lane (``error_model="numpy"``,
    as the engine's lane loops: under numba's default model the test of a division by zero in
    ``vexp`` keeps the loop from vectorising)."""
    @numba.njit(fastmath={"contract"}, error_model="numpy")
    def four(Xa, Ya):
        X = numba.carray(data_pointer(Xa), (4, 32))
        Y = numba.carray(data_pointer(Ya), (4, 32))
        for l in range(32):
            Y[0, l] = f(X[0, l])
            Y[1, l] = f(X[1, l])
            Y[2, l] = f(X[2, l])
            Y[3, l] = f(X[3, l])
    return four


@numba.njit
def _repeat(f, X, Y, R):
    for _ in range(R):
        f(X, Y)


@numba.njit
def _add_chain(n, x):
    """Four dependent additions an iteration: three cycles each on Zen 3 (the clock, read back)."""
    s = x
    for _ in range(n):
        s = s + 1e-300
        s = s + 1e-300
        s = s + 1e-300
        s = s + 1e-300
    return s


def _vector_math() -> None:
    """Part 0: ``vexp`` and ``vlog`` alone in a loop over 32 lanes."""
    _add_chain(10, 1.0)
    chain = min(_timed(_add_chain, 25_000_000, 1.0) for _ in range(5))
    ghz = 3 * 4 * 25_000_000 / chain / 1e9
    print(f"\n-- vexp and vlog alone, 32 lanes, four independent calls a lane (best of 7 runs of {R * 10}), "
          f"at {ghz:.2f} GHz (a chain of dependent additions)")
    rng = np.random.default_rng(0)
    Y = np.zeros((4, 32))
    for name, fn, X in (("vexp", vexp, rng.uniform(-30.0, 1.0, (4, 32))),
                        ("vlog", vlog, rng.uniform(0.1, 10.0, (4, 32)))):
        f = _four_calls(fn)
        _repeat(f, X, Y, 1)
        best = min(_timed(_repeat, f, X, Y, R * 10) for _ in range(7))
        per = best / (R * 10) / (4 * 32)
        print(f"   {name}   {per * 1e9:5.2f} ns a lane-call   {per * 4 * ghz * 1e9:5.1f} cycles a call on a vector of four")


def main() -> int:
    header("the lane-wise engine's parts, the paper's loop, 32 lanes, one thread")
    _vector_math()
    cfg = mg.presets.paper()
    cd = structure_diagram(cfg)
    lm = lane_module(cd)
    L = lm.LANES
    P1, X01, _ = pack_batch(cd, [cfg])
    W = np.zeros((lm.NWROWS, L))
    P = np.zeros((2 * lm.NP1, L))
    P[:lm.NP1] = P1[0][:, None]
    P[lm.NP1:] = np.ascontiguousarray(P[:lm.NP1].T).reshape(lm.NP1, L)
    TB, TS, TU, SH = _tables(lm)
    for j in range(lm.NX):
        W[lm.R_X + j] = W[lm.R_XS + j] = X01[0, j]
    uext = np.zeros(max(cd.ninputs, 1))
    OK = np.ones(L)
    lo, hi = np.full((3, L), -1e9), np.full((3, L), 1e9)
    names = sorted((n for n in dir(lm) if re.fullmatch(r"lanes_\d+", n)), key=lambda s: int(s[6:]))
    names += ["evaluate_first", "evaluate_inner", "ok"]
    g = _timers(lm, names)
    g["fill"](P, TB, TS, TU, SH)
    g["t_evaluate_first"](W, P, TB, uext, OK, lo, hi, 1)
    with open(lm.__file__, encoding="utf-8") as fh:
        text = fh.read()
    print(f"\n-- each lane function alone ({R} calls, best of 7), ns a lane")
    for n in names:
        f = g[f"t_{n}"]
        f(W, P, TB, uext, OK, lo, hi, 1)
        best = min(_timed(f, W, P, TB, uext, OK, lo, hi, R) for _ in range(7))
        m = re.search(rf"    # ([^\n]*)\n    {n}\(", text)
        print(f"   {n:16s} {best / R / L * 1e9:7.2f}   {m.group(1) if m else ''}")

    print("\n-- the time table's refill alone (one chunk, best of 7 runs of 50), ns a lane-step")
    for label, cfgs in (("every lane the preset's", [cfg] * L),
                        ("each lane its own disturbance", [cfg.replace(dist_cos_amp=(20.0 + 0.1 * k, 10.0))
                                                           for k in range(L)])):
        Pc, _, _ = pack_batch(cd, cfgs)
        Pl = np.zeros((2 * lm.NP1, L))
        Pl[:lm.NP1] = Pc.T
        g["fill_n"](Pl, TB, TS, TU, SH, 1)
        best = min(_timed(g["fill_n"], Pl, TB, TS, TU, SH, 50) for _ in range(7))
        print(f"   {label:32s} {best / 50 / L / lm.CH * 1e9:7.2f}")

    print(f"\n-- parts taken out of a copy of the module (one group of {L}, {STEPS} steps, best of 5), ns a lane-step")
    src = lane_source(cd)
    est = _call_of(text, "est")
    variants = {"full": src,
                "the estimator at the inner stages": _without_call(src, "evaluate_inner", est),
                "the inner evaluations": _empty(src, "evaluate_inner"),
                "both evaluations": _empty(_empty(src, "evaluate_inner"), "evaluate_first"),
                "the time table's refill": src.replace("        if NT > 0 and k % CH == 0:\n",
                                                       "        if NT > 0 and k == 0:\n")}
    Pb, X0, (idx, lo_b, hi_b, on) = pack_batch(cd, [cfg] * L)
    trans, acc, peak = _metric_signals(cd)
    out = np.zeros((L, 6 + trans.size + 2 * acc.size + idx.size + peak.size))
    with tempfile.TemporaryDirectory() as d:
        mods = {k: _copy(s, f"v{i}", d) for i, (k, s) in enumerate(variants.items())}
        for sampled in (True, False):
            for m in mods.values():
                m.run_lanes_metrics(X0, Pb, uext, 0.0, 1e-4, 10, 0.5, 1e300, sampled, idx, lo_b - np.inf,
                                    hi_b + np.inf, on, trans, acc, peak, out)
            best = dict.fromkeys(mods, np.inf)
            for _ in range(5):
                for k, m in mods.items():
                    t0 = time.perf_counter()
                    m.run_lanes_metrics(X0, Pb, uext, 0.0, 1e-4, STEPS, 0.5, 1e300, sampled, idx, lo_b - np.inf,
                                        hi_b + np.inf, on, trans, acc, peak, out)
                    best[k] = min(best[k], time.perf_counter() - t0)
            mode = "sampled" if sampled else "continuous"
            full = best["full"] / L / STEPS * 1e9
            print(f"   {mode}: the full loop {full:6.1f}")
            for k in list(mods)[1:]:
                v = best[k] / L / STEPS * 1e9
                print(f"      without {k:36s} {v:6.1f}   (that part: {full - v:6.1f})")
    return 0


def _timed(f, *args) -> float:
    t0 = time.perf_counter()
    f(*args)
    return time.perf_counter() - t0


def _call_of(text: str, block: str) -> str:
    """The lane function that evaluate_inner calls for ``block``'s output."""
    m = re.search(rf"def evaluate_inner\(.*?# {block} \([^\n]*\n    (lanes_\d+)\(", text, flags=re.DOTALL)
    return m.group(1)


if __name__ == "__main__":
    sys.exit(main())
