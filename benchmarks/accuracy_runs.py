"""The figures of 1,000 Monte Carlo runs of the 1 s study, saved, and two such saves compared.

Run: ``python benchmarks/accuracy_runs.py save DIR`` writes ``DIR/sampled.csv`` and
``DIR/continuous.csv`` (the runs' table of ``mg.monte_carlo``, the spread of ``bench_batch.py``,
seed 1; ``--lanes`` for the lane-wise engine); ``python benchmarks/accuracy_runs.py compare A B``
prints, for each mode, whether every run has the same status in both, in how many scenarios the
transmission counts differ, and the largest relative difference of each figure of merit.

To hold today's engine against an earlier commit, save with each (a worktree of the commit on
``PYTHONPATH``, and caches of its own: ``MEMSGYRO_CACHE_DIR``, ``NUMBA_CACHE_DIR``), then compare.
The tables are CSV written by pandas and read back by it; ``save`` refuses a directory that holds
them already.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pandas as pd

MODES = ("sampled", "continuous")
SPREAD = {"K": 0.05, "D": 0.2, "Omega_z": 0.2, "disturbance": 0.1}
FIGURES = ("steady_std", "steady_max", "funnel_margin", "peak_u")


def save(out: str, lanes: bool) -> int:
    import memsgyro_ctrl as mg

    os.makedirs(out, exist_ok=True)
    paths = {m: os.path.join(out, f"{m}.csv") for m in MODES}
    if any(os.path.exists(p) for p in paths.values()):
        print(f"error: {out} holds a save already", file=sys.stderr)
        return 2
    cfg = mg.presets.paper()
    for mode in MODES:
        kw = {"lanes": True} if lanes else {}  # (commits before the lane-wise engine have no such keyword)
        runs = mg.monte_carlo(cfg, SPREAD, 1000, seed=1, mode=mode, **kw).runs
        tmp = paths[mode] + ".tmp"
        runs.to_csv(tmp, index=False)
        os.replace(tmp, paths[mode])
        print(f"{mode}: {len(runs)} runs -> {paths[mode]}")
    return 0


def compare(a: str, b: str) -> int:
    for mode in MODES:
        paths = [os.path.join(d, f"{mode}.csv") for d in (a, b)]
        missing = [p for p in paths if not os.path.isfile(p)]
        if missing:
            print(f"error: {missing[0]} is missing (make it with: save DIR)", file=sys.stderr)
            return 2
        x, y = (pd.read_csv(p) for p in paths)
        if len(x) != len(y):
            print(f"error: {paths[0]} has {len(x)} runs, {paths[1]} {len(y)}: not saves of the same study",
                  file=sys.stderr)
            return 2
        print(f"{mode}: {len(x)} runs; the same status in every run: {bool((x.status == y.status).all())} "
              f"({ {k: int(v) for k, v in x.status.value_counts().items()} })")
        tr = np.zeros(len(x), dtype=bool)
        for i in range(2):
            tr |= x[f"transmissions[{i}]"].to_numpy() != y[f"transmissions[{i}]"].to_numpy()
        print(f"   scenarios whose transmissions differ: {int(tr.sum())}")
        for f in FIGURES:
            for i in range(2):
                c = f"{f}[{i}]"
                u, v = x[c].to_numpy(), y[c].to_numpy()
                both = np.isfinite(u) & np.isfinite(v)
                apart = int(np.sum(np.isfinite(u) != np.isfinite(v)))  # a figure in one save, NaN in the other
                with np.errstate(divide="ignore", invalid="ignore"):
                    rel = np.where(u[both] == v[both], 0.0, np.abs(u[both] - v[both]) / np.abs(u[both]))
                top = f"{rel.max():.2e}" if rel.size else "none (no finite values)"
                print(f"   {c:18s} largest relative difference {top}"
                      + (f"; finite in one save only in {apart} runs" if apart else ""))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("save")
    s.add_argument("out")
    s.add_argument("--lanes", action="store_true")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    args = ap.parse_args(argv)
    return save(args.out, args.lanes) if args.cmd == "save" else compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
