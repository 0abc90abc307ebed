"""``memsgyro analyze``: the linear analysis (plant, frozen-time loops, Floquet, describing function)."""

from __future__ import annotations

import sys


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("analyze", help="linearise the loop along its orbit; write figures and tables")
    p.add_argument("--out", required=True, help="output directory for the PNG figures and CSV/Markdown tables")
    p.add_argument("--preset", default="paper", choices=["paper", "paper_as_printed"])
    p.add_argument("--points", type=int, default=24, help="frozen-time points over one reference period (24)")
    p.add_argument("--t-from", type=float, default=0.5, help="first point in s, after the funnel's transient (0.5)")
    p.add_argument("--quick", action="store_true", help="smaller grids; Floquet checked by grid refinement")
    p.add_argument("--force", action="store_true", help="replace existing files in --out")
    p.set_defaults(func=run)


def run(args) -> int:
    import os

    import memsgyro_ctrl as mg

    from .report import analyze

    if args.points < 1:
        print(f"memsgyro analyze: --points must be >= 1 (got {args.points}).", file=sys.stderr)
        return 2
    existing = [f for f in ("analysis_summary.md", "plant_bode.png") if os.path.exists(os.path.join(args.out, f))]
    if existing and not args.force:
        print(f"memsgyro analyze: {args.out} already holds {existing[0]}; pass --force to replace.", file=sys.stderr)
        return 1
    cfg = getattr(mg.presets, args.preset)()
    try:
        r = analyze(cfg, args.out, n_points=args.points, t_from=args.t_from, quick=args.quick, verbose=True)
    except mg.SimulationError as exc:
        print(f"memsgyro analyze: {exc}", file=sys.stderr)
        return 1
    res, s = r["resonances"], r["floquet"].summary()
    print(f"resonances (Bode peaks) {res.peaks[0]:.5f}, {res.peaks[1]:.5f} rad/s; sqrt(eig K) "
          f"{res.undamped[0]:.5f}, {res.undamped[1]:.5f} rad/s")
    rows = r["frozen"].table()
    print(f"frozen loops: PM1 {min(x['pm1_deg'] for x in rows):.1f}..{max(x['pm1_deg'] for x in rows):.1f} deg, "
          f"PM2 {min(x['pm2_deg'] for x in rows):.1f}..{max(x['pm2_deg'] for x in rows):.1f} deg, "
          f"peak S up to {max(x['S_peak_db'] for x in rows):.1f} dB, circle margin >= "
          f"{min(x['circle_margin'] for x in rows):.2f}")
    print(f"orbit: spectral radius {s['spectral_radius']:.3g}, decay rate {s['decay_rate']:.3f} 1/s "
          f"(check {s['decay_rate_check']:.3f}); frozen max Re eig up to {s['frozen_max_re_max']:.1f} 1/s")
    for f in r["files"]:
        print("wrote", f)
    return 0
