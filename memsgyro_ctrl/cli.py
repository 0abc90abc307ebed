"""The ``memsgyro`` command line.

Subcommands live in their own modules and are imported only when used:

- ``memsgyro reproduce``, ``memsgyro rate`` -> :mod:`memsgyro_ctrl.study.cli`
- ``memsgyro analyze``   -> :mod:`memsgyro_ctrl.analysis.cli`
- ``memsgyro sweep`` / ``memsgyro montecarlo`` -> :mod:`memsgyro_ctrl.sweeps.cli`
- ``memsgyro simulate``  -> one run of the loop, its metrics printed (this module)

Each module provides ``add_parser(subparsers)``, which registers its subcommand(s) and sets
``func`` (a callable taking the parsed ``argparse.Namespace`` and returning an exit code).

Exit status: 0 on success; 1 when a simulation could not be completed (it left the funnel,
diverged ...); 2 for every error, which is reported as one line on stderr naming the option,
the value and what is allowed, without a traceback (``--debug`` shows it). 130 when
interrupted. The checks that can be made before the work (the options, the output's
writability, the memory a run needs) are made before it.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
import warnings

SUBCOMMAND_MODULES = ("memsgyro_ctrl.study.cli", "memsgyro_ctrl.analysis.cli", "memsgyro_ctrl.sweeps.cli")

#: float64 values recorded per sample of a run besides the estimator's states (18 signals x 2
#: axes in the engine's buffer and again in the result, with the 6 states).
_VALUES_PER_SAMPLE = 2 * (18 * 2 + 6)


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line: ``memsgyro CMD: error: ...``."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}. See '{self.prog} --help'.\n")


# ----------------------------------------------------------------------------- option types
def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def finite_float(text: str) -> float:
    """``type=`` of an option taking a finite number."""
    x = _number(text)
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be a finite number (got {text!r})")
    return x


def positive_float(text: str) -> float:
    """``type=`` of an option taking a finite number > 0."""
    x = _number(text)
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0 (got {text!r})")
    return x


def nonneg_float(text: str) -> float:
    """``type=`` of an option taking a finite number >= 0."""
    x = _number(text)
    if not (math.isfinite(x) and x >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0 (got {text!r})")
    return x


def seconds(text: str) -> float:
    """``type=`` of a time budget: a number > 0, ``inf`` for none."""
    x = _number(text)
    if not x > 0:
        raise argparse.ArgumentTypeError(f"must be a number of seconds > 0, or inf (got {text!r})")
    return x


def whole(lo: int, hi: int | None = None):
    """``type=`` of an option taking a whole number in ``[lo, hi]``."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number (got {text!r})") from None
        if n < lo or (hi is not None and n > hi):
            rng = f">= {lo}" if hi is None else f"in [{lo}, {hi:,}]"
            raise argparse.ArgumentTypeError(f"must be a whole number {rng} (got {text!r})")
        return n

    parse.__name__ = "whole number"
    return parse


def fail(prog: str, option: str, value, allowed: str, hint: str = "") -> int:
    """Print the one-line error of an option and return the exit status 2."""
    print(f"{prog}: error: {option}: must be {allowed} (got {value!r}).{' ' + hint if hint else ''}", file=sys.stderr)
    return 2


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (``MemAvailable``), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return None


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover


# ----------------------------------------------------------------------------- simulate
def _add_simulate(sub) -> None:
    p = sub.add_parser("simulate", help="simulate one closed loop and print its metrics")
    p.add_argument("--preset", default="paper", choices=["paper", "paper_as_printed"])
    p.add_argument("--T", type=positive_float, default=1.0, help="final time in s (default 1)")
    p.add_argument("--dt", type=positive_float, default=1e-4, help="sample interval in s (default 1e-4)")
    p.add_argument("--stride", type=whole(1), default=1,
                   help="record every STRIDE-th sample (fast engine; the step stays dt; default 1)")
    p.add_argument("--engine", default="fast", choices=["fast", "control"])
    p.add_argument("--mode", default=None, choices=["continuous", "sampled"],
                   help="default: sampled with the fast engine, continuous with engine=control")
    p.add_argument("--controller", default="ppc", choices=["ppc", "backstepping"])
    p.add_argument("--estimator", default="mlp", choices=["mlp", "rbf"])
    p.add_argument("--quantizer", default="log", choices=["log", "uniform", "hysteresis", "event", "none"])
    p.add_argument("--max-wall-time", type=seconds, default=None,
                   help="engine=control: give up after this many seconds of wall time (default 600, as "
                        "mg.simulate; inf: never)")
    p.add_argument("--save", default=None, metavar="FILE.npz",
                   help="write the run as .npz to this path (atomically; the directory must exist)")
    p.add_argument("--force", action="store_true", help="replace an existing --save file")
    p.set_defaults(func=_run_simulate)


def _run_simulate(args) -> int:
    import numpy as np

    import memsgyro_ctrl as mg

    from ._io import check_writable

    prog = "memsgyro simulate"
    save = None
    if args.save is not None:  # refused before the run, not after it
        save = args.save if args.save.endswith(".npz") else args.save + ".npz"
        check_writable(save, "--save", kind="file")
        if os.path.exists(save) and not args.force:
            return fail(prog, "--save", save, "a file that does not exist yet",
                        "Pass --force to replace it, or choose another path. Nothing was run.")
    n_steps = args.T / args.dt
    samples = n_steps / args.stride + 1
    cfg = getattr(mg.presets, args.preset)()
    ne = 1 if args.estimator == "mlp" else cfg.estimator.n_nodes
    need = samples * 8 * (_VALUES_PER_SAMPLE + 4 * ne)
    avail = available_memory()
    if avail is not None and need > avail / 2:
        stride = math.ceil(need / (avail / 2) * args.stride)
        return fail(prog, "--T", args.T, f"short enough for the record to fit in memory (at most half of the "
                    f"{_size(avail)} available)",
                    f"With --dt {args.dt:g} the run records {samples:.3g} samples, about {_size(need)}; shorten --T, "
                    f"or record every k-th sample with --stride k (stride= of mg.simulate), e.g. --stride {stride}.")
    q = None if args.quantizer == "none" else args.quantizer
    extra = {"max_wall_time": args.max_wall_time} if args.engine == "control" else {}
    mode = args.mode  # None: mg.simulate's default (sampled; continuous with engine=control)
    try:
        res = mg.simulate(cfg, T=args.T, dt=args.dt, engine=args.engine, mode=mode, controller=args.controller,
                          estimator=args.estimator, quantizer=q, stride=args.stride, **extra)
    except mg.SimulationError as exc:
        print(f"{prog}: {_one_line(exc)}", file=sys.stderr)
        return 1
    print(res)
    t_from = min(0.5, args.T / 2)
    for k, v in mg.metrics.summary(res, t_from=t_from).items():
        print(f"  {k:16s} [0] {np.asarray(v)[0]:<12.6g} [1] {np.asarray(v)[1]:<12.6g}")
    if save:
        print("wrote", res.save(save, overwrite=args.force))
    return 0


# ----------------------------------------------------------------------------- dispatch
def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="memsgyro",
        description="Neural prescribed-performance control of a MEMS gyroscope with a logarithmic quantizer.",
        epilog="Errors are one line and exit with status 2; --debug (anywhere on the line) shows the traceback.",
    )
    parser.add_argument("--debug", action="store_true", help="show the Python traceback of an error")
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


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _options_of(parser: argparse.ArgumentParser, command: str) -> dict:
    """``dest -> --option`` of a subcommand, so that an API error's parameter is shown as its option."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return {a.dest: a.option_strings[-1] for a in action.choices[command]._actions if a.option_strings}
    return {}  # pragma: no cover


def report_error(prog: str, exc: BaseException, options: dict | None = None) -> int:
    """Print ``exc`` as one line on stderr and return its exit status.

    ``options`` (``dest -> --option``) renames the parameter of a ``ValidationError`` raised by
    the API (``t_from``) to the option the user typed (``--t-from``).
    """
    from .errors import OutputLockedError, SimulationError, ValidationError

    if isinstance(exc, KeyboardInterrupt):
        print(f"{prog}: interrupted.", file=sys.stderr)
        return 130
    if isinstance(exc, SimulationError):
        print(f"{prog}: {_one_line(exc)}", file=sys.stderr)
        return 1
    if isinstance(exc, (ValidationError, OutputLockedError)):
        msg = _one_line(exc)
        param = getattr(exc, "parameter", None)
        if options and param in options and msg.startswith(f"{param}:"):
            msg = options[param] + msg[len(param):]
    elif isinstance(exc, OSError) and exc.strerror:
        where = f"{exc.filename}: " if exc.filename else ""
        msg = f"{where}{exc.strerror}" + (f" (-> {exc.filename2})" if exc.filename2 else "")
        if isinstance(exc, FileExistsError):
            msg += "; pass --force to replace it"
        msg += ". Check the path and its permissions."
    elif isinstance(exc, (OSError, FileExistsError)):
        msg = _one_line(exc)
    elif isinstance(exc, MemoryError):
        msg = "not enough memory for this run; make it smaller (a shorter --T, fewer points or runs)."
    else:
        msg = (f"unexpected {type(exc).__name__}: {_one_line(exc)} (this is a bug of memsgyro_ctrl; run again with "
               "--debug for the traceback and report it)")
    print(f"{prog}: error: {msg}", file=sys.stderr)
    return 2


def _show_warning(prog):
    def show(message, category, filename, lineno, file=None, line=None):
        print(f"{prog}: warning: {_one_line(message)}", file=sys.stderr)

    return show


def main(argv=None) -> int:
    """Run the ``memsgyro`` command with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    prog = f"memsgyro {args.command}"
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning(prog)
        try:
            return int(args.func(args) or 0)
        except BaseException as exc:
            if debug or isinstance(exc, SystemExit):
                raise
            return report_error(prog, exc, _options_of(parser, args.command))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
