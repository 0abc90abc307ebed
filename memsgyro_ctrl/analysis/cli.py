"""``memsgyro analyze``: the linear analysis (plant, frozen-time loops, Floquet, describing function).

``--out DIR`` must be new or empty unless ``--force``. Everything is written into a staging
directory beside DIR and moved into place when the whole analysis has succeeded, so a failed
run leaves DIR as it was (see :func:`memsgyro_ctrl.analysis.report.analyze`).
"""

from __future__ import annotations

import sys

#: Largest --t-from in s: the analysis simulates the loop up to t_from plus one reference period at dt = 1e-5.
MAX_T_FROM = 10.0
#: Largest --points.
MAX_POINTS = 1000
#: Largest dense scan (--scan-points): about 11 ms a point.
MAX_SCAN_POINTS = 200_000


def add_parser(subparsers) -> None:
    from ..cli import nonneg_float, whole

    p = subparsers.add_parser("analyze", help="linearise the loop along its orbit; write figures and tables")
    p.add_argument("--out", required=True, help="output directory for the PNG figures and CSV/Markdown tables "
                                                "(new or empty unless --force)")
    p.add_argument("--preset", default="paper", choices=["paper", "paper_as_printed"])
    p.add_argument("--points", type=whole(1, MAX_POINTS), default=24,
                   help="frozen-time points over one reference period (24)")
    p.add_argument("--t-from", type=nonneg_float, default=0.5,
                   help=f"first point in s, after the funnel's transient (0.5; at most {MAX_T_FROM:g})")
    p.add_argument("--quick", action="store_true",
                   help="smaller grids (scan of 300 points); Floquet checked by grid refinement")
    p.add_argument("--scan-points", type=whole(2, MAX_SCAN_POINTS), default=None,
                   help="points of the dense frozen-time scan over the window (10000; 300 with --quick)")
    p.add_argument("--force", action="store_true", help="write into a non-empty --out, replacing the analysis's files")
    p.set_defaults(func=run)


def run(args) -> int:
    import memsgyro_ctrl as mg

    from .. import _io
    from ..cli import fail
    from .report import analyze

    prog = "memsgyro analyze"
    if not 0 <= args.t_from <= MAX_T_FROM:
        return fail(prog, "--t-from", args.t_from, f"a time in [0, {MAX_T_FROM:g}] s",
                    "The analysis simulates the loop up to t_from plus one reference period; the funnel's "
                    "transient is over by 0.5 s.")
    _io.check_writable(args.out, "--out")
    existing = _io.listing(args.out)
    if existing and not args.force:
        return fail(prog, "--out", args.out, "a new or empty directory",
                    f"It holds {len(existing)} file(s), e.g. {existing[0]}; pass --force to write into it (the "
                    "analysis's files are replaced, others kept). Nothing was written.")
    cfg = getattr(mg.presets, args.preset)()
    try:
        r = analyze(cfg, args.out, n_points=args.points, t_from=args.t_from, quick=args.quick, verbose=True,
                    scan_points=args.scan_points)
    except mg.SimulationError as exc:
        print(f"{prog}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    res, s = r["resonances"], r["floquet"].summary()
    print(f"resonances (Bode peaks) {res.peaks[0]:.5f}, {res.peaks[1]:.5f} rad/s; sqrt(eig K) "
          f"{res.undamped[0]:.5f}, {res.undamped[1]:.5f} rad/s")
    rows = r["frozen"].table()
    print(f"frozen loops: PM1 {min(x['pm1_deg'] for x in rows):.1f}..{max(x['pm1_deg'] for x in rows):.1f} deg, "
          f"PM2 {min(x['pm2_deg'] for x in rows):.1f}..{max(x['pm2_deg'] for x in rows):.1f} deg, "
          f"peak S up to {max(x['S_peak_db'] for x in rows):.1f} dB, circle margin >= "
          f"{min(x['circle_margin'] for x in rows):.2f}")
    sc = r["scan"]
    ex = sc.extremes()
    iv = ", ".join(f"{a:.3f}-{b:.3f}" for a, b in sc.unstable_intervals) or "none"
    print(f"dense scan ({len(sc.table)} points over {sc.window[0]:g}..{sc.window[1]:.4f} s): frozen loop stable at "
          f"{100 * sc.stable_fraction:.1f} % of them, unstable in {iv} s (max Re pole up to "
          f"{ex['max_re_pole'][2]:.0f} 1/s); median over the stable points: disk margin (both loops) "
          f"{ex['dm'][1]:.3g}, circle margin {ex['circle_margin'][1]:.2f} (both -> 0 at the ends of the unstable "
          f"intervals). Frozen time is only a heuristic for this time-varying loop; see the Floquet line.")
    print(f"orbit: spectral radius {s['spectral_radius']:.3g}, decay rate {s['decay_rate']:.3f} 1/s "
          f"(check {s['decay_rate_check']:.3f}); frozen max Re eig up to {s['frozen_max_re_max']:.1f} 1/s")
    for f in r["files"]:
        print("wrote", f)
    return 0
