"""The ``memsgyro`` command line.

Subcommands live in their own modules and are imported only when used:

- ``memsgyro reproduce`` -> :mod:`memsgyro_ctrl.study.cli`
- ``memsgyro analyze``   -> :mod:`memsgyro_ctrl.analysis.cli`
- ``memsgyro sweep`` / ``memsgyro montecarlo`` -> :mod:`memsgyro_ctrl.sweeps.cli`
- ``memsgyro simulate``  -> one run of the loop, its metrics printed (this module)

Each module provides ``add_parser(subparsers)``, which registers its subcommand(s) and sets
``func`` (a callable taking the parsed ``argparse.Namespace`` and returning an exit code).
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMAND_MODULES = ("memsgyro_ctrl.study.cli", "memsgyro_ctrl.analysis.cli", "memsgyro_ctrl.sweeps.cli")


def _add_simulate(sub) -> None:
    p = sub.add_parser("simulate", help="simulate one closed loop and print its metrics")
    p.add_argument("--preset", default="paper", choices=["paper", "paper_as_printed"])
    p.add_argument("--T", type=float, default=1.0, help="final time in s (default 1)")
    p.add_argument("--dt", type=float, default=1e-4, help="sample interval in s (default 1e-4)")
    p.add_argument("--engine", default="fast", choices=["fast", "control"])
    p.add_argument("--mode", default=None, choices=["continuous", "sampled"],
                   help="default: sampled with the fast engine, continuous with engine=control")
    p.add_argument("--controller", default="ppc", choices=["ppc", "backstepping"])
    p.add_argument("--estimator", default="mlp", choices=["mlp", "rbf"])
    p.add_argument("--quantizer", default="log", choices=["log", "uniform", "none"])
    p.add_argument("--max-wall-time", type=float, default=300.0,
                   help="engine=control: give up after this many seconds of wall time (default 300)")
    p.add_argument("--save", default=None, help="write the run as .npz to this path")
    p.add_argument("--force", action="store_true", help="replace an existing --save file")
    p.set_defaults(func=_run_simulate)


def _run_simulate(args) -> int:
    import numpy as np

    import memsgyro_ctrl as mg

    cfg = getattr(mg.presets, args.preset)()
    q = None if args.quantizer == "none" else args.quantizer
    try:
        extra = {"max_wall_time": args.max_wall_time} if args.engine == "control" else {}
        mode = args.mode or ("continuous" if args.engine == "control" else "sampled")
        res = mg.simulate(cfg, T=args.T, dt=args.dt, engine=args.engine, mode=mode,
                          controller=args.controller, estimator=args.estimator, quantizer=q, **extra)
    except mg.SimulationError as exc:
        print(f"memsgyro simulate: {exc}", file=sys.stderr)
        return 1
    except mg.ValidationError as exc:
        print(f"memsgyro simulate: {exc}", file=sys.stderr)
        return 2
    print(res)
    t_from = min(0.5, args.T / 2)
    for k, v in mg.metrics.summary(res, t_from=t_from).items():
        print(f"  {k:16s} [0] {np.asarray(v)[0]:<12.6g} [1] {np.asarray(v)[1]:<12.6g}")
    if args.save:
        print("wrote", res.save(args.save, overwrite=args.force))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="memsgyro",
        description="Neural prescribed-performance control of a MEMS gyroscope with a logarithmic quantizer.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_simulate(sub)
    for modname in SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(modname)
        except ImportError as exc:
            # one broken part of the toolbox must not take the other subcommands with it
            print(f"memsgyro: the subcommands of {modname} are unavailable: {exc}", file=sys.stderr)
            continue
        mod.add_parser(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
