"""The study's figures, the check of the paper's claims, and the one-page ``report.md``."""

from __future__ import annotations

import math
import os
import platform

import numpy as np

from .. import metrics, plotting
from . import tables as T
from ._output import claims_markdown
from .runs import Study

__all__ = ["FIGURES", "claims", "make_figures", "make_tables", "render_report"]

#: File stem -> what the figure shows (used as its caption).
FIGURES = {
    "fig3_tracking_errors": "Fig. 3: tracking errors inside their funnels",
    "fig4_tracking": "Fig. 4: position and velocity tracking",
    "fig5_disturbance_estimate": "Fig. 5: lumped disturbance F and its MLP estimate",
    "fig6_quantized_input": "Fig. 6: control u and quantized input Q(u)",
    "fig7_backstepping": "Fig. 7: proposed scheme against backstepping with the same gains",
    "table3_estimators": "Table 3 as a figure: update cost and accuracy against the number of nodes",
    "audit_funnel": "Parameter audit: Table 1 as printed against the runnable preset",
}

#: Table stem -> title.
TABLES = {
    "table2_lq": "Table 2: data size and steady accuracy with and without the LQ",
    "fig7_backstepping": "Fig. 7 table: transient and steady figures",
    "table3_estimators": "Table 3: MLP against RBFNN",
    "audit": "Parameter audit",
    "deviations": "Deviations of the runnable preset from Table 1",
}


def make_figures(study: Study, fig_dir: str, progress=None) -> dict:
    """Draw every figure of the study into ``fig_dir`` (PNG and SVG); return stem -> list of paths.

    ``progress``, if given, is called with the stem of each figure once it is written.
    """
    s = study.settings
    mm = s.main_mode
    main = study.run(f"proposed_{mm}")
    tag = f"(presets.paper(), fast engine, mode '{mm}', dt = {s.dt:g})"
    figs = {
        "fig3_tracking_errors": plotting.tracking_errors(main, t_steady=s.t_steady, title=f"Tracking errors {tag}"),
        "fig4_tracking": plotting.tracking(main, title=f"Tracking {tag}"),
        "fig5_disturbance_estimate": plotting.disturbance_estimate(main, title=f"Disturbance estimation {tag}"),
        "fig6_quantized_input": plotting.quantized_input(main, t_zoom=s.t_steady,
                                                         title=f"Logarithmic quantization of the input {tag}"),
        "fig7_backstepping": plotting.comparison(
            {"proposed (PPC, DSC, LQ)": main, "backstepping [7]": study.run("backstepping")},
            t_transient=min(0.1, s.T), t_steady=s.t_steady, title=f"Proposed scheme against backstepping {tag}"),
        "table3_estimators": plotting.estimator_cost(T.table3(study), title="MLP against RBFNN"),
        "audit_funnel": plotting.funnel_audit(
            {**{study.audit_labels[k]: study.run(k) for k in study.audit_labels if k.endswith(("printed",))},
             **{study.audit_labels[k]: study.run(k) for k in study.audit_labels if "only" in k},
             "runnable preset": main},
            t_max=min(0.08, s.T), title=f"Parameter audit (mode '{mm}')"),
    }
    out = {}
    for stem, fig in figs.items():
        out[stem] = plotting.save_figure(fig, os.path.join(fig_dir, stem))
        if progress:
            progress(f"figure {stem}")
    return out


def make_tables(study: Study) -> dict:
    """Every table of the study, stem -> DataFrame."""
    return {"table2_lq": T.table2(study), "fig7_backstepping": T.backstepping_table(study),
            "table3_estimators": T.table3(study), "audit": T.audit_table(study), "deviations": T.deviations_table(study)}


# ------------------------------------------------------------------------------------ claims
def _axis_name(axis) -> str:
    """``the drive axis [0]`` / ``the sense axis [1]``: an axis by name, with its index in the tables."""
    return f"the {'drive' if int(axis) == 0 else 'sense'} axis [{int(axis)}]"


def _pct(x):
    return f"{x:+.1f}%"


def claims(study: Study, tabs: dict) -> list[dict]:
    """Each of the paper's claims with our verdict and the numbers behind it.

    Returns a list of dicts ``{claim, verdict, evidence}``; ``verdict`` is ``"supported"``,
    ``"partly supported"`` or ``"not supported"``.
    """
    out = []
    s = study.settings
    # 1. LQ: 75-85 % fewer transmissions, accuracy almost unchanged
    t2 = tabs["table2_lq"]
    cut = -t2["variation_percent"].to_numpy()
    dstd = t2["std_change_percent"].to_numpy()
    parts = []
    for mode in ("sampled", "continuous"):
        g = t2[t2["mode"] == mode]
        parts.append(f"{mode}: transmissions {g['transmissions_without_lq'].iloc[0]} -> "
                     f"{' / '.join(str(v) for v in g['transmissions_with_lq'])} "
                     f"({' / '.join(_pct(v) for v in g['variation_percent'])}), steady std of e_p changes by "
                     f"{' / '.join(_pct(v) for v in g['std_change_percent'])}")
    big_cut = bool(np.all(cut >= 50))
    same_acc = bool(np.all(np.abs(dstd) < 5))
    in_range = bool(np.all((cut >= 75) & (cut <= 85)))
    if big_cut and same_acc and in_range:
        verdict = "supported"
    elif big_cut and same_acc:
        verdict = "partly supported"
        parts.append("the cut is large on both axes and the accuracy is almost unchanged, but not every cut "
                     "falls in the paper's 75-85% (paper: -84.41% / -74.53%)")
    elif big_cut:
        verdict = "partly supported"
        parts.append("the cut is large, but the steady std changes by 5% or more on at least one axis "
                     f"(steady window t >= {s.t_steady:g} s of a {s.T:g} s run)")
    else:
        verdict = "not supported"
        parts.append("the transmissions are not cut by half on every axis")
    out.append({"claim": "The LQ cuts the data size by 75-85% with almost the same accuracy (Table 2).",
                "verdict": verdict, "evidence": "; ".join(parts) + "."})

    # 2. the error stays in the funnel
    mm = s.main_mode
    runnable = [study.run(f"proposed_{m}") for m in ("sampled", "continuous")]
    runnable += [study.run(f"{e}_n{n}") for n in s.node_counts for e in ("mlp", "rbf")]
    ok = all(r.completed for r in runnable)
    margins = [float(metrics.funnel_margin(r).min()) for r in runnable if r.completed]
    margin = min(margins) if margins else math.nan
    failed = [f"{r.controller}/{r.estimator}/n={r.config.estimator.n_nodes}/{r.mode} leaves at t = "
              f"{r.violation['t']:.4g} s on {_axis_name(r.violation['axis'])}" for r in runnable if not r.completed]
    aud = tabs["audit"]
    printed = aud[aud["configuration"].str.startswith("Table 1 as printed")]
    leave = "; ".join(f"{row.mode}: leaves at t = {row.leaves_at_t_s:.4g} s on {_axis_name(row.axis)} "
                      f"(zeta = {row.zeta:.4f})" for row in printed.itertuples() if not row.stays_in_funnel)
    which = (f"{len(runnable)} runs: both modes, both estimators, n = {', '.join(str(n) for n in s.node_counts)}")
    if ok:
        ev = (f"with the runnable preset every proposed-scheme run ({which}) stays inside the funnel; the smallest "
              f"normalised margin min(eps_up - zeta, zeta + eps_lo) is {margin:.3f}. ")
    else:
        ev = (f"with the runnable preset {len(failed)} of the proposed-scheme runs ({which}) leave the funnel: "
              f"{'; '.join(failed)}. ")
    ev += f"With Table 1 as printed it does not: {leave}" if leave else "Table 1 as printed stays inside too"
    verdict = "supported" if ok else "not supported"
    if ok and leave:
        verdict = "supported with the runnable preset only"
    out.append({"claim": "The tracking error stays inside the prescribed funnel (Figs 3, 7).", "verdict": verdict,
                "evidence": ev + "."})

    # 3. faster and better tracking than backstepping
    bt = tabs["fig7_backstepping"]
    p = bt[bt["controller"] == "proposed (LQ)"].set_index("axis")
    b = bt[bt["controller"].str.startswith("backstepping")].set_index("axis")
    faster = [p.loc[i, "settling_time_s"] < b.loc[i, "settling_time_s"] for i in (0, 1)]
    better = [p.loc[i, "steady_std"] < b.loc[i, "steady_std"] for i in (0, 1)]
    ev = (f"settling into the rho_inf band (drive / sense): proposed {p.loc[0, 'settling_time_s']:.4g} s / "
          f"{p.loc[1, 'settling_time_s']:.4g} s, backstepping {b.loc[0, 'settling_time_s']:.4g} s / "
          f"{b.loc[1, 'settling_time_s']:.4g} s; steady std of e_p: proposed {p.loc[0, 'steady_std']:.3g} / "
          f"{p.loc[1, 'steady_std']:.3g}, backstepping {b.loc[0, 'steady_std']:.3g} / {b.loc[1, 'steady_std']:.3g} "
          f"({b.loc[0, 'steady_std'] / p.loc[0, 'steady_std']:.1f}x / {b.loc[1, 'steady_std'] / p.loc[1, 'steady_std']:.1f}x "
          f"larger); overshoot: proposed {p.loc[0, 'overshoot']:.3g} / {p.loc[1, 'overshoot']:.3g}, backstepping "
          f"{b.loc[0, 'overshoot']:.3g} / {b.loc[1, 'overshoot']:.3g}")
    if all(faster) and all(better):
        verdict = "supported"
    elif all(better):
        verdict = "partly supported"
        slow = [i for i in range(2) if not faster[i]]
        where = _axis_name(slow[0]) if len(slow) == 1 else "either axis"
        ev += f"; the steady accuracy is better on both axes, but the proposed scheme does not settle faster on {where}"
        if all(p.loc[i, "overshoot"] > b.loc[i, "overshoot"] for i in (0, 1)):
            ev += " and it overshoots more than backstepping (the funnel allows it; backstepping has no funnel)"
    else:
        verdict = "not supported"
    out.append({"claim": "Faster and better tracking than backstepping with the same gains (Fig. 7).",
                "verdict": verdict, "evidence": ev + "."})

    # 4. MLP as accurate as RBFNN at a fraction of the cost
    t3 = tabs["table3_estimators"].set_index(["estimator", "nodes"])
    ns = s.node_counts
    ratio_acc = np.array([[t3.loc[("MLP", n), f"steady_std_e_p[{i}]"] / t3.loc[("RBFNN", n), f"steady_std_e_p[{i}]"]
                           for i in (0, 1)] for n in ns])
    r_upd = np.array([t3.loc[("MLP", n), "update_time_ns"] / t3.loc[("RBFNN", n), "update_time_ns"] for n in ns])
    r_w = np.array([t3.loc[("MLP", n), "weights_time_ns"] / t3.loc[("RBFNN", n), "weights_time_ns"] for n in ns])
    nmax = ns[-1]
    n_tab = 10 if 10 in ns else ns[0]
    acc_ok = bool(np.all(ratio_acc < 1.25))
    acc_tab = bool(np.all(ratio_acc[ns.index(n_tab)] < 1.25))
    cheap = bool(np.all(r_upd < 0.5))
    ev = (f"steady std of e_p, MLP / RBFNN: {ratio_acc[:, 0].min():.2f}-{ratio_acc[:, 0].max():.2f} (drive axis), "
          f"{ratio_acc[:, 1].min():.2f}-{ratio_acc[:, 1].max():.2f} (sense axis) over n = {', '.join(map(str, ns))} "
          f"(at Table 1's n = {n_tab}: {ratio_acc[ns.index(n_tab), 0]:.2f} / {ratio_acc[ns.index(n_tab), 1]:.2f}); "
          f"adapted parameters 2 against 2n; measured time of one whole update (basis + weight step), MLP / RBFNN: "
          f"{r_upd.min():.2f}-{r_upd.max():.2f} (at n = {nmax}: {t3.loc[('MLP', nmax), 'update_time_ns']:.0f} ns "
          f"against {t3.loc[('RBFNN', nmax), 'update_time_ns']:.0f} ns); the weight step alone: "
          f"{r_w.min():.2f}-{r_w.max():.2f} ({t3.loc[('MLP', nmax), 'weights_time_ns']:.1f} ns against "
          f"{t3.loc[('RBFNN', nmax), 'weights_time_ns']:.1f} ns at n = {nmax})")
    notes = []
    if not acc_ok:
        notes.append("accuracy: the MLP is within 25% of the RBFNN (or better) at "
                     + ("Table 1's n" if acc_tab else "some n") + " but 25% or more worse on at least one axis "
                     "at some other n; neither is consistently more accurate")
    if not cheap:
        notes.append("cost: the MLP adapts 1 number per axis instead of n and its weight step is a fraction of "
                     "the RBFNN's, but both evaluate the same n Gaussian basis functions (11) at every update and "
                     "that dominates, so the whole update is not a fraction of the RBFNN's")
    if acc_ok and cheap:
        verdict = "supported"
    elif acc_ok or cheap or acc_tab:
        verdict = "partly supported"
    else:
        verdict = "not supported"
    if notes:
        ev += "; " + "; ".join(notes)
    out.append({"claim": "The MLP is as accurate as the RBFNN at a fraction of the computational cost (Table 3).",
                "verdict": verdict, "evidence": ev + "."})

    # 5. identification of the uncertainty (Fig. 5)
    main = study.run(f"proposed_{mm}")
    fe = T.estimation_error(main, s.t_steady)
    verdict = "supported" if np.all(fe < 0.3) else ("partly supported" if np.any(fe < 0.3) else "not supported")
    ev = (f"RMS of F - F_hat relative to the RMS of F over t >= {s.t_steady:g} s: {fe[0]:.2f} (drive axis), "
          f"{fe[1]:.2f} (sense axis), where 0 is perfect and 1 is no better than F_hat = 0")
    if fe[0] >= 0.3 or fe[1] >= 0.3:
        ev += ("; the Gaussian nodes are centred on [-1, 1] (open choice E4) with b = 1.5, and the drive-axis velocity "
               "(amplitude 4.17) leaves that region for most of the period, so h(x) ~ 0 there and the estimate stays "
               "near zero; the tracking accuracy comes from the funnel and the gains, not from the estimate")
    out.append({"claim": "The uncertainty F is identified accurately despite the quantized input (Fig. 5).",
                "verdict": verdict, "evidence": ev + "."})
    return out


# ------------------------------------------------------------------------------------ report
def _table2_sentence(t2) -> str:
    g = t2[t2["mode"] == "sampled"]
    ratio = (g["paper_std_with_lq"] / g["std_e_p_with_lq"]).to_numpy()
    return (f"Our steady std of e_p is {ratio[0]:.3g} / {ratio[1]:.3g} times smaller than the paper's (drive / "
            "sense, sampled mode); both are far inside rho_inf, and the comparison that matters is the one with and "
            "without the LQ in the same run.")


def _img(stem, caption):
    return f"![{caption}](figures/{stem}.png)"


def render_report(study: Study, tabs: dict, claim_list: list, command: str, elapsed: dict) -> str:
    """The one-page ``report.md`` (Markdown; figures referenced as ``figures/<stem>.png``)."""
    s = study.settings
    mm = s.main_mode
    cfg = study.cfg
    main = study.run(f"proposed_{mm}")
    t2, bt, t3, aud, dev = (tabs[k] for k in ("table2_lq", "fig7_backstepping", "table3_estimators", "audit",
                                               "deviations"))
    fm = metrics.funnel_margin(main)
    sd = metrics.steady_std(main, s.t_steady) if main.completed else (math.nan, math.nan)
    tq = metrics.transmissions(main)
    fe = T.estimation_error(main, s.t_steady) if main.completed else (math.nan, math.nan)
    L = []
    L.append("# The paper's simulation study, reproduced\n")
    L.append(f"Made by `{command}` ({s.name} study: T = {s.T:g} s, dt = {s.dt:g} s, {s.n_samples} samples, steady "
             f"window t >= {s.t_steady:g} s). Configuration `presets.paper()`: Table 1 with "
             + ", ".join(f"`{r.parameter}` = {r.runnable} (Table 1: {r.table_1})" for r in dev.itertuples())
             + " (erratum E5; the audit below shows why). Figs 3-7, Table 3 and the audit use the fast engine's "
             f"`{mm}` mode (a {1 / s.dt:g} Hz digital controller holding Q(u); RK4 within each sample); Table 2 "
             "reports both modes. Time is the paper's nondimensional time, labelled in seconds as in its figures. "
             f"Wall time: {len(study.runs)} simulations {elapsed['simulations_s']:.2f} s, the timing of Table 3 "
             f"{elapsed['timing_s']:.2f} s, the figures {elapsed.get('figures_s', math.nan):.1f} s, writing the runs "
             f"{elapsed.get('runs_files_s', math.nan):.1f} s; the whole study {elapsed['total_s']:.1f} s.\n")
    L.append("## The paper's claims\n")
    L.append(claims_markdown(claim_list))
    L.append("")
    L.append("## Figs 3-6: the proposed scheme\n")
    L.append(_img("fig3_tracking_errors", FIGURES["fig3_tracking_errors"]))
    L.append(f"\nFig. 3: both errors stay inside their funnels (smallest margin {fm[0]:.3f} / {fm[1]:.3f} of rho); the "
             f"steady std of e_p is {sd[0]:.3g} / {sd[1]:.3g}, far inside rho_inf = {cfg.funnel.rho_inf[0]:g} / "
             f"{cfg.funnel.rho_inf[1]:g}.\n")
    L.append(_img("fig4_tracking", FIGURES["fig4_tracking"]))
    st = metrics.settling_time(main)
    L.append(f"\nFig. 4: position and velocity follow the reference (59) after the initial transient; e_p enters "
             f"the rho_inf band at t = {st[0]:.4g} s / {st[1]:.4g} s (the paper: 'only after 0.08 s').\n")
    L.append(_img("fig5_disturbance_estimate", FIGURES["fig5_disturbance_estimate"]))
    L.append(f"\nFig. 5: the MLP estimate follows F on the sense axis only roughly and hardly at all on the drive "
             f"axis (relative RMS error {fe[0]:.2f} / {fe[1]:.2f}; see claim 5).\n")
    L.append(_img("fig6_quantized_input", FIGURES["fig6_quantized_input"]))
    zm = main.window(s.t_steady, s.t_steady + 0.005)
    zc = (np.diff(main.u_q[zm], axis=0) != 0).sum(axis=0)
    L.append(f"\nFig. 6: Q(u) takes values on the logarithmic levels (dotted, ratio {cfg.quantizer.level_ratio[0]:g}); "
             f"it changes at {tq[0]} / {tq[1]} of {s.n_samples} samples. In the zoom u lies between two levels and the "
             f"sampled loop makes Q(u) switch between them ({zc[0]} / {zc[1]} changes in {int(zm.sum()) - 1} samples): "
             "the LQ keeps the word length small, but it does not make the channel quiet.\n")
    L.append("## Fig. 7: against backstepping with the same gains\n")
    L.append(_img("fig7_backstepping", FIGURES["fig7_backstepping"]))
    L.append(f"\nFig. 7 and its table (same k1, k2; backstepping without funnel, filter or quantizer): {claim_list[2]['evidence']} "
             "Settling time is the first time after which |e_p| stays within rho_inf.\n")
    L.append(T.to_markdown(bt, {"controller": "controller", "axis": "axis", "peak_error": "peak |e_p|",
                                "overshoot": "overshoot", "settling_time_s": "settling (s)",
                                "steady_std": "steady std", "steady_max": "steady max |e_p|",
                                "funnel_margin": "funnel margin"}))
    L.append("\n## Table 2: the logarithmic quantizer\n")
    L.append("Transmissions: a sample is sent when Q(u) differs from the previous sample (the first always). "
             "The paper's figures are beside ours; its setup is not fully given, so its digits are not expected. "
             + _table2_sentence(t2) + "\n")
    L.append(T.to_markdown(t2, {"mode": "mode", "input": "input", "transmissions_without_lq": "without LQ",
                                "transmissions_with_lq": "with LQ", "variation_percent": "variation %",
                                "paper_transmissions_with_lq": "paper: with LQ",
                                "paper_variation_percent": "paper: variation %",
                                "std_e_p_without_lq": "std e_p without LQ", "std_e_p_with_lq": "std e_p with LQ",
                                "std_change_percent": "std change %", "paper_std_without_lq": "paper: std without",
                                "paper_std_with_lq": "paper: std with"}))
    L.append("\n## Table 3: MLP against RBFNN\n")
    L.append(_img("table3_estimators", FIGURES["table3_estimators"]))
    mlp = t3[t3["estimator"] == "MLP"]
    worst = mlp.loc[mlp["rel_rms_F_error[1]"].idxmax()]
    L.append(f"\nOn the drive axis the steady std of e_p hardly depends on the estimator or on n "
             f"({t3['steady_std_e_p[0]'].min():.3g} to {t3['steady_std_e_p[0]'].max():.3g}); on the sense axis it ranges "
             f"from {t3['steady_std_e_p[1]'].min():.3g} to {t3['steady_std_e_p[1]'].max():.3g}, with no consistent order "
             f"between the two estimators. With many nodes the MLP's ||h||^2 grows (the Gaussians overlap), so its effective adaptation "
             f"gain Gamma ||h||^4 grows with n and its estimate of F2 overshoots (relative RMS error "
             f"{worst['rel_rms_F_error[1]']:.3g} at n = {int(worst['nodes'])}) while e_p stays accurate.\n")
    L.append(f"Timing method: {s.timing_method} Machine: {platform.processor() or platform.machine()}, "
             f"Python {platform.python_version()}. Accuracy: closed-loop runs with n nodes (default centres, E4).\n")
    L.append(T.to_markdown(t3, {"estimator": "estimator", "nodes": "n", "adapted_parameters": "adapted parameters",
                                "steady_std_e_p[0]": "std e_p[0]", "steady_std_e_p[1]": "std e_p[1]",
                                "rel_rms_F_error[0]": "rel. RMS F error [0]",
                                "rel_rms_F_error[1]": "rel. RMS F error [1]",
                                "update_time_ns": "update (ns)", "weights_time_ns": "weight step (ns)"}))
    L.append("\n## Parameter audit: Table 1 as printed\n")
    L.append(_img("audit_funnel", FIGURES["audit_funnel"]))
    first = aud.iloc[0]
    if first["stays_in_funnel"]:
        sentence = "Table 1 exactly as printed stays inside the funnel in this run."
    else:
        sentence = (f"Table 1 exactly as printed leaves the funnel at t = {first['leaves_at_t_s']:.4g} s on "
                    f"{_axis_name(first['axis'])} (zeta = {first['zeta']:.4f}).")
    singles = [f"{r.configuration}: " + ("stays inside" if r.stays_in_funnel else f"leaves at t = {r.leaves_at_t_s:.4g} s")
               for r in aud.itertuples() if "only" in r.configuration]
    L.append(f"\n{sentence} With one deviation at a time: {'; '.join(singles)}. Only both together keep the error "
             "inside. Runs stopped with `simulate(..., on_violation='stop')`; max |u| is over the run up to that "
             "point, against the top level u_N of the quantizer.\n")
    L.append(T.to_markdown(aud, {"configuration": "configuration", "mode": "mode", "tau": "tau", "levels_N": "N",
                                 "top_level_u_N": "u_N", "stays_in_funnel": "stays in funnel",
                                 "leaves_at_t_s": "leaves at t (s)", "axis": "axis", "zeta": "zeta",
                                 "max_abs_u[0]": "max abs u[0]", "max_abs_u[1]": "max abs u[1]"}))
    L.append("")
    L.append(T.to_markdown(dev, {"parameter": "parameter", "table_1": "Table 1", "runnable": "runnable preset",
                                 "reason": "reason"}))
    L.append("\nEvery deviation from the paper, with its evidence, is listed in the project's "
             "`docs/paper_errata.md`.\n")
    L.append("## Files\n")
    L.append("`figures/` (PNG and SVG of each figure), `tables/` (each table as CSV and Markdown), `runs/` (every run "
             "as `.npz`, `memsgyro_ctrl.SimulationResult.load`), `manifest.json` (every file written).\n")
    return "\n".join(L)
