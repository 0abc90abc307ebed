"""The tables of the study, as ``pandas.DataFrame`` objects, and their Markdown form.

Every number comes from :mod:`memsgyro_ctrl.metrics` applied to the study's runs.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import metrics, presets
from .runs import Study

__all__ = [
    "audit_table",
    "backstepping_table",
    "deviations_table",
    "estimation_error",
    "table2",
    "table3",
    "to_markdown",
]


def _steady(study: Study, res, fn):
    """``fn(res, t_from)`` on the steady window, NaN-free: a run stopped before it gives ``nan`` marked later."""
    if not res.completed:
        return np.array([math.nan, math.nan])
    return fn(res, study.settings.t_steady)


def estimation_error(res, t_from: float) -> np.ndarray:
    """RMS of ``F - F_hat`` over ``t >= t_from``, per axis, relative to the RMS of F."""
    m = res.window(t_from)
    err = np.sqrt(np.mean((res.F[m] - res.F_hat[m]) ** 2, axis=0))
    return err / np.sqrt(np.mean(res.F[m] ** 2, axis=0))


def table2(study: Study) -> pd.DataFrame:
    """Table 2: transmissions and steady accuracy with and without the LQ, both modes, beside the paper's."""
    P = presets.PAPER_TABLE2
    rows = []
    for mode in ("sampled", "continuous"):
        q, nq = study.run(f"proposed_{mode}"), study.run(f"nolq_{mode}")
        tq, tn = metrics.transmissions(q), metrics.transmissions(nq)
        sq, sn = _steady(study, q, metrics.steady_std), _steady(study, nq, metrics.steady_std)
        for i in range(2):
            rows.append({
                "mode": mode, "input": f"u[{i}]",
                "transmissions_without_lq": int(tn[i]), "transmissions_with_lq": int(tq[i]),
                "variation_percent": 100.0 * (tq[i] - tn[i]) / tn[i],
                "std_e_p_without_lq": sn[i], "std_e_p_with_lq": sq[i],
                "std_change_percent": 100.0 * (sq[i] - sn[i]) / sn[i],
                "paper_transmissions_with_lq": P["transmissions_with_lq"][i],
                "paper_variation_percent": P["variation_percent"][i],
                "paper_std_without_lq": P["std_without_lq"][i], "paper_std_with_lq": P["std_with_lq"][i],
            })
    return pd.DataFrame(rows)


def backstepping_table(study: Study) -> pd.DataFrame:
    """Fig. 7's table: transient (peak, overshoot, settling into the rho_inf band) and steady figures."""
    mm = study.settings.main_mode
    rows = []
    for label, name in (("proposed (LQ)", f"proposed_{mm}"), ("proposed without LQ", f"nolq_{mm}"),
                        ("backstepping [7], no LQ", "backstepping")):
        r = study.run(name)
        pk, ov, st = metrics.peak_error(r), metrics.overshoot(r), metrics.settling_time(r)
        sd, mx = _steady(study, r, metrics.steady_std), _steady(study, r, metrics.steady_max)
        fm = metrics.funnel_margin(r)
        for i in range(2):
            rows.append({"controller": label, "axis": i, "peak_error": pk[i], "overshoot": ov[i],
                         "settling_time_s": st[i], "steady_std": sd[i], "steady_max": mx[i],
                         "funnel_margin": fm[i]})
    return pd.DataFrame(rows)


def table3(study: Study) -> pd.DataFrame:
    """Table 3: MLP against RBFNN, accuracy, adapted parameters and the measured update time."""
    rows = []
    t = study.timing.set_index(["estimator", "nodes"])
    for n in study.settings.node_counts:
        for est, label in (("mlp", "MLP"), ("rbf", "RBFNN")):
            r = study.run(f"{est}_n{n}")
            sd = _steady(study, r, metrics.steady_std)
            fe = estimation_error(r, study.settings.t_steady) if r.completed else (math.nan, math.nan)
            rows.append({
                "estimator": label, "nodes": n, "adapted_parameters": int(2 * r.est_state.shape[2]),
                "steady_std_e_p[0]": sd[0], "steady_std_e_p[1]": sd[1],
                "rel_rms_F_error[0]": fe[0], "rel_rms_F_error[1]": fe[1],
                "update_time_ns": float(t.loc[(label, n), "update_time_ns"]),
                "weights_time_ns": float(t.loc[(label, n), "weights_time_ns"]),
                "completed": r.completed,
            })
    return pd.DataFrame(rows)


def audit_table(study: Study) -> pd.DataFrame:
    """The parameter audit: each configuration, whether it stays in the funnel, where it leaves."""
    rows = []
    for name, label in study.audit_labels.items():
        r = study.run(name)
        c = r.config
        v = r.violation or {}
        rows.append({
            "configuration": label, "mode": r.mode, "tau": c.dsc.tau[0], "levels_N": c.quantizer.levels,
            "top_level_u_N": c.quantizer.top_level[0], "stays_in_funnel": r.completed,
            "leaves_at_t_s": v.get("t", math.nan), "axis": "" if v.get("axis") is None else v["axis"],
            "zeta": v.get("zeta", math.nan) if v.get("zeta") is not None else math.nan,
            "max_abs_u[0]": float(np.abs(r.u[:, 0]).max()), "max_abs_u[1]": float(np.abs(r.u[:, 1]).max()),
        })
    r = study.run(f"proposed_{study.settings.main_mode}")
    c = r.config
    fm = metrics.funnel_margin(r)
    rows.append({
        "configuration": "runnable preset (presets.paper)", "mode": r.mode, "tau": c.dsc.tau[0],
        "levels_N": c.quantizer.levels, "top_level_u_N": c.quantizer.top_level[0], "stays_in_funnel": r.completed,
        "leaves_at_t_s": math.nan, "axis": "", "zeta": math.nan,
        "max_abs_u[0]": float(np.abs(r.u[:, 0]).max()), "max_abs_u[1]": float(np.abs(r.u[:, 1]).max()),
    })
    df = pd.DataFrame(rows)
    df.attrs["runnable_margin"] = fm
    return df


def deviations_table(study: Study) -> pd.DataFrame:
    """The runnable preset's deviations from Table 1, with the reasons the preset gives."""
    rows = []
    for key, (value, why) in presets.PAPER_DEVIATIONS.items():
        rows.append({"parameter": key, "table_1": str(study.printed.get(key)), "runnable": str(study.cfg.get(key)),
                     "reason": why})
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------- Markdown
def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return "-"
        if math.isinf(x):
            return "never"
        if x == 0:
            return "0"
        if abs(x) >= 1e4 or abs(x) < 1e-3:
            return f"{x:.3e}"
        return f"{x:.4g}"
    return str(v).replace("|", "\\|")


def to_markdown(df: pd.DataFrame, columns: dict | None = None) -> str:
    """A GitHub-flavoured Markdown table of ``df`` (``columns``: name -> header, in order)."""
    columns = columns or {c: c for c in df.columns}
    head = "| " + " | ".join(columns.values()) + " |"
    sep = "| " + " | ".join("---" for _ in columns) + " |"
    body = ["| " + " | ".join(_fmt(row[c]) for c in columns) + " |" for _, row in df.iterrows()]
    return "\n".join([head, sep] + body)
