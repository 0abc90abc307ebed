"""The whole linear analysis as figures and tables (what ``memsgyro analyze`` writes)."""

from __future__ import annotations

import csv
import math
import os

import control as ct
import numpy as np

from ..errors import ValidationError
from ..params import Config
from .describing import LogQuantizerNonlinearity, describing_function_numeric, limit_cycles
from .floquet import orbit_floquet
from .linearize import frozen_linearization
from .plant import coriolis_coupling, resonances
from .scan import frozen_scan

__all__ = ["FIGURES", "OUTPUTS", "SCAN_POINTS", "analyze", "describing_function_checks", "quantized_spectrum"]

#: The figures :func:`analyze` writes, by file name.
FIGURES = ("plant_bode.png", "loop_bode.png", "margins_along_orbit.png", "circle_check.png",
           "frozen_scan.png", "describing_function.png", "floquet.png")

#: Points of the dense frozen-time scan, full and ``quick``.
SCAN_POINTS = {"full": 10000, "quick": 300}


def describing_function_checks(cfg: Config, axis: int = 0, amplitudes=(0.3, 0.5, 0.6, 1.0, 3.0, 10.0, 100.0, 1e4),
                               n_fourier: int = 200000):
    """Exact DF of the LQ against the numerical Fourier coefficient and ``control.describing_function``.

    ``n_fourier``: points of the midpoint rule. Returns a list of rows ``{A, exact, fourier,
    control, exact_bounded}``.
    """
    Fu = LogQuantizerNonlinearity(cfg.quantizer.u_min[axis], cfg.quantizer.level_ratio[axis], None)
    Fb = LogQuantizerNonlinearity.from_config(cfg, axis)
    rows = []
    for A in amplitudes:
        rows.append({
            "A": float(A), "exact": Fu.describing_function(A), "fourier": describing_function_numeric(Fu, A, n_fourier),
            "control": float(np.real(np.ravel(ct.describing_function(Fu, A, num_points=4000, try_method=False))[0])),
            "exact_bounded": Fb.describing_function(A),
        })
    return rows


def quantized_spectrum(cfg: Config, T: float = 2.0, dt: float = 1e-5, t_from: float = 0.5, band=(100.0, 2000.0)):
    """Does the quantized loop oscillate where harmonic balance says it could? A simulation's answer.

    One run with the LQ (fast engine, continuous RK4 at ``dt``); per axis, over ``t >= t_from``:
    the fraction of time with ``|u| < 1`` (the DF's zero-mean picture needs ``u`` near 0), and
    the strongest spectral line of ``u_q - mean`` (Hann window) inside ``band`` (rad/s) with its
    height relative to the strongest line overall.
    """
    from ..simulate import simulate

    res = simulate(cfg, T=T, dt=dt, mode="continuous", quantizer="log")
    m = res.t >= t_from
    rows = []
    for i in range(2):
        x = res.u_q[m, i] - res.u_q[m, i].mean()
        X = np.abs(np.fft.rfft(x * np.hanning(x.size)))
        w = 2 * np.pi * np.fft.rfftfreq(x.size, dt)
        sel = (w > band[0]) & (w < band[1])
        j = int(np.argmax(X[sel]))
        rows.append({"axis": i + 1, "frac_abs_u_below_1": float(np.mean(np.abs(res.u[m, i]) < 1.0)),
                     "band_peak_omega": float(w[sel][j]), "band_peak_rel": float(X[sel][j] / X.max()),
                     "main_peak_omega": float(w[int(np.argmax(X))])})
    return rows


def _lc_summary(rows, n_points):
    if not rows:
        return f"No intersection of -1/N(A) with the loops at any of the {n_points} points."
    out = []
    for loop in (1, 2):
        r = [x for x in rows if x["loop"] == loop]
        if not r:
            out.append(f"Loop {loop}: no intersection at any of the {n_points} points.")
            continue
        pts = len({x["t"] for x in r})
        st = [x for x in r if x["stable"]]
        out.append(f"Loop {loop}: intersections at {pts} of {n_points} points, omega "
                   f"{min(x['omega'] for x in r):.4g}..{max(x['omega'] for x in r):.4g} rad/s, amplitude of u "
                   f"{min(x['A'] for x in r):.4g}..{max(x['A'] for x in r):.4g} ({len(st)} of {len(r)} stable by Loeb's "
                   f"criterion); see limit_cycles.csv.")
    return "\n".join(out)


def _write_csv(path, rows):
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)


def _fmt(v, nd=4):
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, complex):
        return f"{v.real:.{nd}g}{v.imag:+.{nd}g}j"
    if isinstance(v, float):
        return "inf" if math.isinf(v) else f"{v:.{nd}g}"
    return str(v)


def _md_table(rows, cols, heads=None):
    heads = heads or cols
    out = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(cols)]
    out += ["| " + " | ".join(_fmt(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(out)


def _scan_summary(sc, of, cfg) -> list[str]:
    """The scan's paragraph and table of the summary, with the Floquet result beside it."""
    ex = sc.extremes()
    iv = ", ".join(f"{a:.3f}-{b:.3f}" for a, b in sc.unstable_intervals) or "none"
    s = of.summary()
    heads = {"pm1_deg": "phase margin PM1, drive loop at a time [deg]",
             "pm2_deg": "phase margin PM2, sense loop at a time [deg]",
             "dm1": "disk margin, drive loop at a time [-]", "dm2": "disk margin, sense loop at a time [-]",
             "dm": "disk margin, both loops at once [-]", "dgm_db": "its gain margin [dB]",
             "dpm_deg": "its phase margin [deg]", "S_peak_db": "peak sigma_max S [dB]", "T_peak": "peak sigma_max T",
             "circle_margin": "circle margin 1/(eta ||T||_inf)"}
    rows = [{"q": heads[k], "min": v[0], "median": v[1], "max": v[2]} for k, v in ex.items() if k in heads]
    n = len(sc.table)
    tb = sc.table
    if "in_layer2" in tb and (~tb["stable"]).any():
        layer = (f"Of the unstable points, {100 * tb.loc[~tb['stable'], 'in_layer2'].mean():.0f} % have the sense axis in "
                 f"the law's boundary layer |e_v2 v2| < beta1 (which holds at {100 * tb['in_layer2'].mean():.0f} % of all "
                 f"points) and {100 * tb.loc[~tb['stable'], 'in_layer1'].mean():.0f} % the drive axis (at "
                 f"{100 * tb['in_layer1'].mean():.0f} % of all points); frozen_scan.png marks the layer. ")
    else:
        layer = ""
    return [
        f"## Dense frozen-time scan ({n} points over [{sc.window[0]:g}, {sc.window[1]:.4f}] s)", "",
        (f"The frozen closed loop (quantizer as gain 1) is stable at {100 * sc.stable_fraction:.1f} % of the points "
         f"and unstable in the intervals {iv} s; max Re pole {ex['max_re_pole'][0]:.1f} .. "
         f"{ex['max_re_pole'][2]:.1f} 1/s. {layer}Margins over the stable points (peaks by exact L-infinity norms, "
         f"loop-at-a-time phase margins on the frequency grid; next to an unstable interval every margin goes "
         f"to 0):"), "",
        _md_table(rows, ["q", "min", "median", "max"], ["quantity", "min", "median", "max"]), "",
        (f"A frozen-time picture is only a heuristic for a time-varying loop. Beside it, the Floquet analysis of "
         f"the disturbance-free periodic orbit (next section) gives a spectral radius {s['spectral_radius']:.3g} "
         f"of the monodromy matrix, a decay rate {s['decay_rate']:.2f} 1/s: that orbit is exponentially stable, "
         f"although its own frozen loops are unstable over {100 * s['frozen_unstable_fraction']:.1f} % of its "
         f"period."
         + (" With the disturbance on, the orbit scanned here is not periodic with the reference, so the window "
            "is a window, not a period, and no Floquet result applies to it."
            if any(a != 0 for a in cfg.disturbance.cos_amp + cfg.disturbance.sin_amp) else "")),
        "",
    ]


def analyze(cfg: Config | None = None, out: str | os.PathLike = "analysis_out", n_points: int = 24,
            t_from: float = 0.5, quick: bool = False, overwrite: bool = True, verbose: bool = False,
            scan_points: int | None = None) -> dict:
    """Run the linear analysis and write its figures (PNG) and tables (CSV, Markdown) into ``out``.

    Parameters
    ----------
    cfg : Config, optional
        Default ``presets.paper()``.
    out : path
        Output directory. Everything is written into a staging directory beside it and moved
        into place when the whole analysis has succeeded (one rename when ``out`` does not
        exist or is empty), so a failed run leaves ``out`` as it was.
    n_points : int
        Points of the frozen-time linearisation over one reference period from ``t_from``.
    t_from : float
        First point (after the funnel's transient).
    quick : bool
        Smaller grids: the Floquet product with 1000 steps checked by 2000 (and a QR product
        over 20 periods) instead of 6000 checked by Radau (and 40 periods), a Fourier check with
        2e4 points instead of 2e5, a scan of 300 points instead of 10,000.
    overwrite : bool
        Replace the analysis's files in an existing ``out`` (other files there are kept). When
        False, an ``out`` holding any of them is refused before any work.
    verbose : bool
        Print progress.
    scan_points : int, optional
        Points of the dense scan :func:`~.scan.frozen_scan` over the same window (default
        :data:`SCAN_POINTS`).

    Returns
    -------
    dict
        ``resonances``, ``frozen`` (FrozenLinearization), ``scan`` (FrozenScan), ``floquet`` (OrbitFloquet), ``df``
        (rows of :func:`describing_function_checks`), ``limit_cycles`` (rows of
        :func:`~.describing.limit_cycles`), ``spectrum`` (rows of :func:`quantized_spectrum`),
        ``files`` (written paths).
    """
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "cairo"):
        matplotlib.use("Agg")
    from ..presets import paper

    cfg = paper() if cfg is None else cfg
    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config")
    from .. import _io

    out = os.path.abspath(os.fspath(out))
    _io.check_writable(out, "out")
    _io.recover_directory(out)
    clash = sorted(set(_io.listing(out)) & set(OUTPUTS))
    if clash and not overwrite:
        raise FileExistsError(f"{os.path.join(out, clash[0])} exists; pass overwrite=True (or --force) to replace "
                              "the analysis's files. Nothing was written.")
    with _io.staging_directory(out) as stage:
        say = (lambda msg: print(msg, flush=True)) if verbose else None
        result = _analyze_into(stage, out, cfg, n_points, t_from, quick, scan_points, say=say)
        _io.publish_directory(stage, out, remove=OUTPUTS)  # an earlier analysis's table left out this time goes
    return result


#: Every file :func:`analyze` may write (the tables are left out when they have no rows).
OUTPUTS = FIGURES + ("resonances.csv", "frozen_margins.csv", "frozen_scan.csv", "describing_function.csv", "floquet.csv",
                     "limit_cycles.csv", "quantized_spectrum.csv", "analysis_summary.md")


def _analyze_into(stage, out, cfg, n_points, t_from, quick, scan_points=None, say=None):
    """The analysis, its files written into ``stage``; the paths returned are those in ``out``."""
    import matplotlib.pyplot as plt

    from . import plots

    files = []

    def save(fig, name):
        fig.savefig(os.path.join(stage, name), dpi=120)
        plt.close(fig)
        files.append(os.path.join(out, name))

    say = say or (lambda msg: None)

    say("plant ...")
    res = resonances(cfg)
    cc = coriolis_coupling(cfg, res.damped)
    save(plots.plot_plant_bode(cfg), "plant_bode.png")
    res_rows = [{"mode": ("drive" if k == 0 else "sense"), "sqrt_eig_K": res.undamped[k],
                 "sqrt_K_ii": res.uncoupled[k], "pole_imag": res.damped[k], "damping_ratio": res.damping_ratio[k],
                 "bode_peak": res.peaks[k], "peak_gain_db": res.peak_gain_db[k],
                 "rel_asym_P21_P12": cc["rel_asym"][k]} for k in range(2)]

    say("frozen-time linearisation ...")
    fl = frozen_linearization(cfg, t_from=t_from, n_points=n_points)
    save(plots.plot_loop_bode(fl), "loop_bode.png")
    save(plots.plot_margins(fl), "margins_along_orbit.png")
    save(plots.plot_circle_check(fl), "circle_check.png")
    fr_rows = fl.table()

    n_scan = SCAN_POINTS["quick" if quick else "full"] if scan_points is None else scan_points
    say(f"dense frozen-time scan, {n_scan} points ...")
    sc = frozen_scan(cfg, t_from=t_from, n=n_scan)
    save(sc.plot_summary()[0].figure, "frozen_scan.png")
    sc_rows = sc.table.to_dict("records")

    say("describing function ...")
    df_rows = describing_function_checks(cfg, n_fourier=20000 if quick else 200000)
    lc_rows = limit_cycles(fl, cfg)
    sp_rows = quantized_spectrum(cfg)
    save(plots.plot_describing_function(cfg), "describing_function.png")

    say("Floquet analysis of the periodic orbit ...")
    of = orbit_floquet(cfg, n_steps=1000 if quick else 6000, check="refine" if quick else "solve_ivp",
                       rtol=1e-8, n_periods_qr=20 if quick else 40)
    save(plots.plot_floquet(of, fl), "floquet.png")
    r = of.result
    fq_rows = [{"k": k + 1, "multiplier": complex(r.multipliers[k]), "abs": float(abs(r.multipliers[k])),
                "exponent": complex(r.exponents[k]), "check_exponent": complex(of.check.exponents[k]),
                "qr_exponent": float(of.qr_exponents[k]), "resolved": bool(r.resolved[k])}
               for k in range(r.multipliers.size)]

    for name, rows in (("resonances.csv", res_rows), ("frozen_margins.csv", fr_rows), ("frozen_scan.csv", sc_rows),
                       ("describing_function.csv", df_rows), ("floquet.csv", fq_rows),
                       ("limit_cycles.csv", lc_rows), ("quantized_spectrum.csv", sp_rows)):
        if not rows:
            continue
        _write_csv(os.path.join(stage, name), rows)
        files.append(os.path.join(out, name))

    s = of.summary()
    eta = fl.eta
    md = [
        f"# Linear analysis of the loop, configuration `{cfg.name}`", "",
        "Time is the model's nondimensional time; frequencies in rad/s of it.", "",
        "## Plant resonances (u_q -> x_p)", "",
        _md_table(res_rows, list(res_rows[0].keys()),
                  ["mode", "sqrt eig K", "sqrt K_ii", "Im pole", "zeta", "Bode peak", "peak [dB]",
                   "|P21-P12|/|P| at peak"]),
        "",
        (f"## Frozen-time loops at the plant input (quantizer as gain 1; sector [1-eta, 1+eta], "
        f"eta = {eta[0]:.5f}, {eta[1]:.5f})"), "",
        (f"{len(fr_rows)} points over one reference period; peaks of S and T from exact L-infinity norms; "
         "DM: balanced disk margins, loop at a time (DM1, DM2) and both loops at once (DM)."), "",
        _md_table(fr_rows, ["t", "max_re_pole", "nominal_stable", "pm1_deg", "gm1_db", "pm2_deg", "gm2_db", "sm1", "sm2",
                            "dm1", "dm2", "dm", "dpm_deg", "S_peak_db", "T_peak", "circle_margin", "circle_ok",
                            "corners_stable"],
                  ["t [s]", "max Re pole", "stable", "PM1 [deg]", "GM1 [dB]", "PM2 [deg]", "GM2 [dB]", "min|1+L1|",
                   "min|1+L2|", "DM1", "DM2", "DM", "disk PM [deg]", "peak S [dB]", "peak T", "1/(eta peak T)",
                   "circle ok", "corners stable"]),
        "",
        *_scan_summary(sc, of, cfg),
        "## Periodic orbit (reference only, disturbance off): Floquet", "",
        (f"Period T = {s['period']:.6f} s from t0 = {s['t0']:.4f} s; periodicity of the run "
        f"max|x(t0+T) - x(t0)| = {s['periodicity']:.2e}. Spectral radius of the monodromy matrix "
        f"{s['spectral_radius']:.4g}: decay rate -ln(max|mu|)/T = {s['decay_rate']:.4f} 1/s "
        f"(check: {s['decay_rate_check']:.4f} 1/s, {of.info['check']}); QR leading exponent "
        f"{s['qr_leading_exponent']:.4f} 1/s. Frozen time along the same orbit: max Re eig A(t) reaches "
        f"{s['frozen_max_re_max']:.2f} 1/s, is > 0 over {100 * s['frozen_unstable_fraction']:.1f} % of the period, "
        f"mean {s['frozen_max_re_mean']:.2f} 1/s."), "",
        _md_table(fq_rows, ["k", "abs", "exponent", "check_exponent", "qr_exponent", "resolved"],
                  ["k", "|mu|", "ln(mu)/T", "check", "QR exponent", "resolved"]),
        "",
        "## Describing function of the LQ (axis 1)", "",
        _md_table(df_rows, ["A", "exact", "fourier", "control", "exact_bounded"],
                  ["A", "N(A) exact", "Fourier (midpoint)", "control.describing_function", f"N = {cfg.quantizer.levels}"]),
        "",
        "## Harmonic balance on the frozen loops (zero-mean sinusoid at the quantizer)", "",
        _lc_summary(lc_rows, len(fl.times)),
        "",
        "Simulation with the LQ (continuous RK4, dt = 1e-5, t >= 0.5 s): spectrum of u_q.", "",
        _md_table(sp_rows, ["axis", "frac_abs_u_below_1", "band_peak_omega", "band_peak_rel", "main_peak_omega"],
                  ["axis", "time with abs(u) < 1", "strongest line in 100-2000 rad/s", "its height / main line",
                   "main line [rad/s]"]),
        "",
    ]
    with open(os.path.join(stage, "analysis_summary.md"), "w", encoding="utf-8") as fh:
        fh.write("\n".join(md))
    files.append(os.path.join(out, "analysis_summary.md"))
    return {"resonances": res, "frozen": fl, "scan": sc, "floquet": of, "df": df_rows, "limit_cycles": lc_rows,
            "spectrum": sp_rows, "files": files}
