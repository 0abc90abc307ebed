"""``memsgyro reproduce`` and ``memsgyro rate``: the studies, each written into a directory."""

from __future__ import annotations

import sys

__all__ = ["add_parser"]


def add_parser(subparsers) -> None:
    """Register the ``reproduce`` subcommand on ``subparsers`` (an argparse subparsers action)."""
    p = subparsers.add_parser(
        "reproduce", help="run the paper's Section V study and write its figures, tables and report",
        description="Run the paper's simulation study (Figs 3-7, Tables 2 and 3, the Table 1 audit) on the "
                    "runnable preset with the fast engine, check the paper's claims, and write figures (PNG, SVG), "
                    "tables (CSV, Markdown), the raw runs (.npz) and report.md into --out.")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (new or empty unless --force)")
    p.add_argument("--quick", action="store_true", help="a smaller study for tests (0.3 s runs, 3 node counts)")
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty DIR: replace the study's files, keep and report anything else "
                        "found there; all or nothing (DIR holds the old study or the new one)")
    p.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    p.set_defaults(func=_run)
    r = subparsers.add_parser(
        "rate", help="the rate readout against the true rate, and the actuator channels' trade-off",
        description="Run the rate study: the force-rebalance readout against the true Omega_z (constant, step, "
                    "sinusoid; scale factor, bias, Allan deviation) and the actuator channels (no quantizer, uniform, "
                    "the LQ at several level ratios, the hysteresis LQ, the event-triggered sender) on the same runs "
                    "and noise seeds: transmissions and bits per second against the rate and tracking errors. Writes "
                    "figures (PNG, SVG), tables (CSV, Markdown), runs (.npz) and report.md into --out.")
    r.add_argument("--out", required=True, metavar="DIR", help="output directory (new or empty unless --force)")
    r.add_argument("--quick", action="store_true",
                   help="a smaller study (4 s runs, a faster readout, 2 seeds, fewer variants)")
    r.add_argument("--force", action="store_true",
                   help="write into a non-empty DIR: replace the study's files, keep and report anything else "
                        "found there; all or nothing (DIR holds the old study or the new one)")
    r.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    r.set_defaults(func=_run_rate)


def _run(args) -> int:
    from ..errors import SimulationError, ValidationError
    from . import reproduce

    cmd = "memsgyro reproduce --out " + args.out + (" --quick" if args.quick else "") + (" --force" if args.force else "")
    try:
        reproduce(args.out, quick=args.quick, force=args.force, progress=not args.no_progress, command=cmd)
    except ValidationError as exc:
        msg = " ".join(str(exc).split())
        if msg.startswith("out:"):
            msg = "--" + msg
        print(f"memsgyro reproduce: error: {msg}", file=sys.stderr)
        return 2
    except SimulationError as exc:  # pragma: no cover - the study stops runs cleanly; kept for safety
        print(f"memsgyro reproduce: the study could not be completed: {exc}", file=sys.stderr)
        return 1
    return 0


def _run_rate(args) -> int:
    from ..errors import SimulationError, ValidationError
    from .rate import rate_study

    cmd = "memsgyro rate --out " + args.out + (" --quick" if args.quick else "") + (" --force" if args.force else "")
    try:
        rate_study(args.out, quick=args.quick, force=args.force, progress=not args.no_progress, command=cmd)
    except ValidationError as exc:
        msg = " ".join(str(exc).split())
        if msg.startswith("out:"):
            msg = "--" + msg
        print(f"memsgyro rate: error: {msg}", file=sys.stderr)
        return 2
    except SimulationError as exc:  # pragma: no cover - the runs stop cleanly; kept for safety
        print(f"memsgyro rate: the study could not be completed: {exc}", file=sys.stderr)
        return 1
    return 0
