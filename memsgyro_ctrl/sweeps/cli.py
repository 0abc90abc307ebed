"""``memsgyro sweep`` and ``memsgyro montecarlo``: the design space from the command line.

Both write into ``--out DIR`` (new or empty; ``--force`` to write into a non-empty one) and
print the paths they wrote. ``memsgyro sweep --resume --out DIR`` continues an interrupted
sweep in DIR (the same grid and settings), running only the points that are not in
``DIR/sweep.csv`` yet.

Every option is checked before anything is run or written (the grid, its size, the settings,
the scheduler, whether DIR can be written). While a command runs it holds the lock
``DIR/.memsgyro.lock`` (``filelock``): a second command into the same DIR is refused, naming
the process that holds it. ``montecarlo`` writes its files into a staging directory and moves
them into DIR when all are written; ``sweep`` appends ``sweep.csv`` row by row (each row
flushed to disk) and writes its other files atomically.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

__all__ = ["DEFAULT_GRID", "DEFAULT_UNCERTAINTY", "add_parser", "parse_grid_arg"]

#: The paper's trade-off, swept when no ``--grid`` is given.
DEFAULT_GRID = {"level_ratio": [0.75, 0.8, 0.85, 0.9, 0.95], "u_min": [0.1, 0.25, 0.5, 1.0]}

#: Relative uncertainty used when no ``--K/--D/--Omega-z/--disturbance`` is given.
DEFAULT_UNCERTAINTY = {"K": 0.05, "D": 0.2, "Omega_z": 0.1, "disturbance": 0.2}

SWEEP_FILES = ("sweep.csv", "sweep.csv.meta.json", "pareto.png", "pareto.md")
MC_FILES = ("runs.csv", "summary.csv", "summary.md", "montecarlo.png", "montecarlo.json")


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_grid_arg(text: str) -> tuple[str, list]:
    """``NAME=VALUES`` of ``--grid``: ``level_ratio=0.8,0.85,0.9``, ``u_min=0.1:1.0:4``
    (``start:stop:count``, evenly spaced, both ends included), or a JSON list
    ``tau=[[0.005,0.005],[0.01,0.01]]``. Single values are read as JSON (``null`` is None),
    else as text (``gain_mode=sector,as_printed``)."""
    from ..errors import ValidationError

    if "=" not in text:
        raise ValidationError("--grid", text, "NAME=VALUES, e.g. level_ratio=0.8,0.85,0.9")
    from .sweep import MAX_POINTS

    name, vals = text.split("=", 1)
    name, vals = name.strip(), vals.strip()
    if vals.startswith("["):
        parsed = _value(vals)
        if not isinstance(parsed, list):
            raise ValidationError(f"--grid {name}", vals, "a JSON list of values")
        return name, parsed
    parts = vals.split(":")
    if len(parts) == 3 and all(p.strip() for p in parts):
        try:
            a, b, k = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ValidationError(f"--grid {name}", vals, "START:STOP:COUNT with numbers") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ValidationError(f"--grid {name}", vals, "START:STOP:COUNT with finite START and STOP")
        if not 1 <= k <= MAX_POINTS:
            raise ValidationError(f"--grid {name}", vals, f"START:STOP:COUNT with COUNT in [1, {MAX_POINTS:,}]")
        return name, [float(v) for v in np.linspace(a, b, k)]
    out = [_value(v.strip()) for v in vals.split(",") if v.strip()]
    if not out:
        raise ValidationError(f"--grid {name}", vals, "at least one value")
    return name, out


def _common(p) -> None:
    from ..cli import nonneg_float, positive_float

    p.add_argument("--out", required=True, metavar="DIR", help="output directory (new or empty unless --force)")
    p.add_argument("--preset", default="paper", choices=["paper", "paper_as_printed"])
    p.add_argument("--T", type=positive_float, default=1.0, help="final time of each run in s (default 1)")
    p.add_argument("--dt", type=positive_float, default=1e-4, help="sample interval in s (default 1e-4)")
    p.add_argument("--mode", default="sampled", choices=["continuous", "sampled"], help="default: sampled")
    p.add_argument("--controller", default="ppc", choices=["ppc", "backstepping"])
    p.add_argument("--estimator", default="mlp", choices=["mlp", "rbf"])
    p.add_argument("--quantizer", default="log", choices=["log", "uniform", "hysteresis", "event", "none"])
    p.add_argument("--t-from", type=nonneg_float, default=None,
                   help="start of the steady-state window (default min(0.5, T/2))")
    p.add_argument("--no-progress", action="store_true", help="do not show the progress bar")


def add_parser(subparsers) -> None:
    """Register ``sweep`` and ``montecarlo`` on ``subparsers`` (an argparse subparsers action)."""
    from ..cli import nonneg_float, positive_float, whole
    from .montecarlo import MAX_RUNS

    p = subparsers.add_parser(
        "sweep", help="run a grid of configurations and write their metrics and the Pareto front",
        description="Run the closed loop over a grid of configuration names (the cartesian product of the "
                    "--grid options; default: level_ratio x u_min, the paper's trade-off) and write "
                    "DIR/sweep.csv row by row as results come, the Pareto front of transmissions against steady "
                    "accuracy (pareto.png, pareto.md). --resume continues an interrupted sweep in DIR.")
    _common(p)
    p.add_argument("--grid", action="append", default=None, metavar="NAME=VALUES", type=str,
                   help="a swept name and its values: level_ratio=0.8,0.9 | u_min=0.1:1:4 | tau=[[0.005,0.005]]")
    p.add_argument("--chunk-size", type=whole(1, 100_000), default=16,
                   help="points per compiled batch call (default 16; with --lanes, 256 is better)")
    p.add_argument("--lanes", action="store_true",
                   help="run each chunk in the lane-wise engine (SIMD across points: faster for chunks of 32 or "
                        "more, after a compile of about 40 s the first time on a machine; the same figures to "
                        "rounding)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on the dask.distributed scheduler at ADDRESS (e.g. tcp://host:8786)")
    p.add_argument("--scheduler-timeout", type=positive_float, default=10.0, metavar="S",
                   help="give up connecting to --scheduler after S seconds (default 10)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true",
                   help="continue the sweep in DIR (its grid unless --grid is given; the same --T, --dt, ...)")
    g.add_argument("--force", action="store_true", help="write into a non-empty DIR, replacing the sweep's files")
    p.set_defaults(func=_run_sweep)

    m = subparsers.add_parser(
        "montecarlo", help="run the loop under parameter uncertainty and write per-run metrics and a summary",
        description="Run the loop N times with relative uncertainty on K, D, Omega_z and the disturbance "
                    "amplitudes (reproducible from --seed) and write runs.csv, summary.csv/.md and a figure. "
                    f"Without any uncertainty option: {DEFAULT_UNCERTAINTY}.")
    _common(m)
    m.add_argument("--n", type=whole(1, MAX_RUNS), default=200, help="number of runs (default 200)")
    m.add_argument("--seed", type=whole(0), default=0, help="seed of numpy.random.default_rng (default 0)")
    m.add_argument("--K", type=nonneg_float, default=None, help="relative uncertainty of K (0.05 = 5 %%)")
    m.add_argument("--D", type=nonneg_float, default=None, help="relative uncertainty of D")
    m.add_argument("--Omega-z", type=nonneg_float, default=None, dest="Omega_z",
                   help="relative uncertainty of Omega_z")
    m.add_argument("--disturbance", type=nonneg_float, default=None,
                   help="relative uncertainty of the amplitudes of (60)")
    m.add_argument("--distribution", default="uniform", choices=["uniform", "normal"])
    m.add_argument("--lanes", action="store_true",
                   help="run in the lane-wise engine (SIMD across runs: about twice as fast for large --n, after a "
                        "compile of about 40 s the first time on a machine; the same figures to rounding)")
    m.add_argument("--force", action="store_true", help="write into a non-empty DIR, replacing the study's files")
    m.set_defaults(func=_run_montecarlo)


def _check_out(out: str, force: bool, resume: bool, prog: str) -> None:
    """Refuse (ValidationError) an --out that is a file, cannot be written, or is not empty without --force."""
    from .. import _io
    from ..errors import ValidationError

    _io.check_writable(out, "--out")
    existing = _io.listing(out)
    if existing and not (force or resume):
        raise ValidationError(
            "--out", out, "a new or empty directory",
            hint=f"It is not empty ({len(existing)} file(s), e.g. {existing[0]}); pass --force to write into it"
                 + (" or --resume to continue the sweep in it." if prog.endswith("sweep") else ".")
                 + " Nothing was written.")


def _locked_out(out: str, force: bool, resume: bool, prog: str):
    """Make DIR, take its lock, and check again under the lock that it may be written."""
    from .. import _io

    _check_out(out, force, resume, prog)
    os.makedirs(out, exist_ok=True)
    lock = _io.output_lock(os.path.join(out, _io.LOCK_NAME), out)
    lock.__enter__()
    try:
        _check_out(out, force, resume, prog)  # another run may have written it meanwhile
    except BaseException:
        lock.__exit__(None, None, None)
        raise
    return lock


def _t_from(args) -> float:
    return min(0.5, args.T / 2) if args.t_from is None else args.t_from


def _markdown(df, floatfmt="{:.4g}") -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(str(c) for c in cols) + " |", "|" + "---|" * len(cols)]
    for _, row in df.iterrows():
        cells = [floatfmt.format(v) if isinstance(v, float) else str(v) for v in row.tolist()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _connect(address: str, timeout: float):
    from ..errors import ValidationError

    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - distributed is a dependency
        raise ValidationError("--scheduler", address, "usable: dask.distributed is not installed",
                              hint=str(exc)) from None
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ValidationError(
            "--scheduler", address, "the address of a running dask.distributed scheduler (e.g. tcp://host:8786)",
            hint=f"Connecting failed after up to {timeout:g} s ({type(exc).__name__}: {' '.join(str(exc).split())}). "
                 "Nothing was run.") from None


def _run_sweep(args) -> int:
    import memsgyro_ctrl as mg

    from .. import _io
    from ..errors import ValidationError
    from .sweep import _check_settings, _configs, grid_points

    prog = "memsgyro sweep"
    path = os.path.join(args.out, "sweep.csv")
    if args.grid:
        parsed = [parse_grid_arg(g) for g in args.grid]
        names = [n for n, _ in parsed]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValidationError("--grid", dup[0], "each name given once",
                                  hint=f"--grid {dup[0]}=... appears {names.count(dup[0])} times; put all its values "
                                       "in one option, e.g. --grid tau=0.01,0.02.")
        grid = dict(parsed)
    elif args.resume:  # the grid of the sweep being resumed
        try:
            with open(path + ".meta.json", encoding="utf-8") as f:
                grid = json.load(f)["points"]
        except FileNotFoundError:
            raise ValidationError("--resume", True, "used on a DIR holding a sweep",
                                  hint=f"{path}.meta.json does not exist (nothing to resume).") from None
        except (OSError, ValueError, KeyError, TypeError):
            raise ValidationError("--resume", True, "given the --grid options of the sweep",
                                  hint=f"{path}.meta.json does not give the grid.") from None
    else:
        grid = dict(DEFAULT_GRID)
    cfg = getattr(mg.presets, args.preset)()
    q = None if args.quantizer == "none" else args.quantizer
    # every check that can be made before the work: the grid and its configurations, the settings
    _configs(cfg, grid_points(grid))
    _check_settings({"T": args.T, "dt": args.dt, "mode": args.mode, "controller": args.controller,
                     "estimator": args.estimator, "quantizer": q, "t_from": _t_from(args)})
    if args.resume and not os.path.exists(path):
        raise ValidationError("--resume", True, "used on a DIR holding a sweep",
                              hint=f"{path} does not exist (nothing to resume).")
    _check_out(args.out, args.force, args.resume, prog)
    client = _connect(args.scheduler, args.scheduler_timeout) if args.scheduler else None
    try:
        lock = _locked_out(args.out, args.force, args.resume, prog)
        try:
            res = mg.sweep(cfg, grid, path, T=args.T, dt=args.dt, mode=args.mode, controller=args.controller,
                           estimator=args.estimator, quantizer=q, t_from=_t_from(args), chunk_size=args.chunk_size,
                           client=client, resume=args.resume, overwrite=args.force, progress=not args.no_progress,
                           lanes=args.lanes)
            names = res.names
            png = os.path.join(args.out, "pareto.png")
            res.plot_pareto(png)
            md = os.path.join(args.out, "pareto.md")
            text = [(f"# Sweep over {', '.join(names)}\n\n{len(res.table)} points, {args.T:g} s at dt = {args.dt:g} "
                     f"({args.mode} mode), preset '{args.preset}'. "
                     f"{int((res.table['status'] == 'ok').sum())} stayed inside the funnel.\n\n")]
            for axis in (0, 1):
                front = res.pareto(axis)
                text.append(f"## Pareto front, axis {axis} ({'drive' if axis == 0 else 'sense'}): fewest "
                            "transmissions against smallest steady std of e_p\n\n")
                text.append(_markdown(front[[*names, f"transmissions[{axis}]", f"steady_std[{axis}]",
                                             f"steady_max[{axis}]"]]))
                text.append("\n")
            _io.atomic_write_text(md, "".join(text))
        finally:
            lock.__exit__(None, None, None)
    finally:
        if client is not None:
            client.close()
    print(f"{prog}: {res.n_computed} points run, {res.n_resumed} found done")
    for p in (path, path + ".meta.json", png, md):
        print("wrote", p)
    return 0


def _run_montecarlo(args) -> int:
    import memsgyro_ctrl as mg

    from .. import _io
    from ..errors import ValidationError
    from .montecarlo import _check_uncertainty
    from .sweep import _check_settings

    prog = "memsgyro montecarlo"
    unc = {k: getattr(args, k) for k in ("K", "D", "Omega_z", "disturbance") if getattr(args, k) is not None}
    unc = unc or dict(DEFAULT_UNCERTAINTY)
    try:
        _check_uncertainty(unc, args.distribution)
    except ValidationError as exc:  # name the option
        key = exc.parameter.split("'")[1] if "'" in exc.parameter else exc.parameter
        raise ValidationError(f"--{key.replace('_', '-')}", exc.value, exc.allowed) from None
    q = None if args.quantizer == "none" else args.quantizer
    _check_settings({"T": args.T, "dt": args.dt, "mode": args.mode, "controller": args.controller,
                     "estimator": args.estimator, "quantizer": q, "t_from": _t_from(args)})
    _check_out(args.out, args.force, False, prog)
    out = os.path.abspath(args.out)
    lock = _locked_out(out, args.force, False, prog)
    try:
        cfg = getattr(mg.presets, args.preset)()
        mc = mg.monte_carlo(cfg, unc, n=args.n, seed=args.seed, T=args.T, dt=args.dt, mode=args.mode,
                            controller=args.controller, estimator=args.estimator, quantizer=q,
                            t_from=_t_from(args), distribution=args.distribution, progress=not args.no_progress,
                            lanes=args.lanes)
        with _io.staging_directory(out) as stage:
            staged = [os.path.join(stage, f) for f in MC_FILES]
            _write_montecarlo(mc, args, staged)
            _io.publish_directory(stage, out)
    finally:
        lock.__exit__(None, None, None)
    print(f"{prog}: {mc.n} runs, {mc.in_funnel_share:.1%} inside the funnel")
    for f in MC_FILES:
        print("wrote", os.path.join(out, f))
    return 0


def _write_montecarlo(mc, args, paths) -> None:
    mc.runs.to_csv(paths[0])
    summary = mc.summary
    summary.to_csv(paths[1])
    with open(paths[2], "w", encoding="utf-8") as f:
        f.write(f"# Monte Carlo: {mc.n} runs, seed {mc.seed}, {mc.distribution} relative uncertainty {mc.uncertainty}\n\n"
                f"{args.T:g} s at dt = {args.dt:g} ({args.mode} mode), preset '{args.preset}'.\n\n"
                f"**Share of runs inside the funnel up to T: {mc.in_funnel_share:.1%}** "
                f"({int((mc.runs['status'] == 'ok').sum())} of {mc.n}).\n\n")
        f.write(_markdown(summary.T.reset_index().rename(columns={"index": "metric"})))
        f.write("\nNominal configuration: " + ", ".join(
            f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in mc.nominal.items()
            if k.startswith(("transmissions", "steady_std", "status"))) + "\n")
    _mc_figure(mc, paths[3])
    with open(paths[4], "w", encoding="utf-8") as f:
        json.dump({"n": mc.n, "seed": mc.seed, "uncertainty": mc.uncertainty, "distribution": mc.distribution,
                   "settings": mc.settings, "preset": args.preset, "in_funnel_share": mc.in_funnel_share,
                   "lanes": mc.info["lanes"], "wall_time_s": mc.info["wall_time_s"]}, f, indent=1)


def _mc_figure(mc, path) -> None:
    from .. import plotting

    axes, _ = plotting._axes_grid(None, 2, 2, width=9.0, row_height=2.8)
    with plotting._style():
        _mc_histograms(axes, mc)
        fig = axes[0, 0].figure
        fig.suptitle(f"Monte Carlo, {mc.n} runs, seed {mc.seed}: {mc.in_funnel_share:.1%} inside the funnel")
        fig.savefig(path, dpi=120)


def _mc_histograms(axes, mc) -> None:
    runs = mc.runs
    for i in range(2):
        for j, (col, label) in enumerate((("transmissions", "transmissions"), ("steady_std", "steady std of e_p"))):
            ax = axes[j, i]
            v = runs[f"{col}[{i}]"].to_numpy(float)
            v = v[np.isfinite(v)]
            ax.hist(v, bins=min(30, max(5, len(v) // 5)), color="tab:blue", alpha=0.8)
            nom = mc.nominal[f"{col}[{i}]"]
            ax.axvline(nom, color="k", ls="--", label="nominal")
            ax.set_xlabel(f"{label}[{i}], {('drive', 'sense')[i]} axis")
            ax.set_ylabel("runs")
            ax.legend(fontsize=7)
