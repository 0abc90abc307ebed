"""Compact HTML tables of the toolbox's objects, for notebooks (``_repr_html_``).

Every table has the same shape: a caption that names the object, then rows grouped under
bold block headers, and per-axis values in two columns ``[0] drive`` and ``[1] sense`` (the
index of the signals' columns). Only numbers the object already holds or that cost a pass
over its arrays are shown; nothing is run.
"""

from __future__ import annotations

import html
import math

import numpy as np

__all__ = ["config_html", "montecarlo_html", "result_html", "sweep_html"]

_STYLE = ("border-collapse:collapse;font-size:0.85em;font-family:monospace;text-align:right;"
          "margin:0.2em 0")
_HEAD = "<th style='text-align:left;padding:0.1em 0.6em;border-bottom:1px solid #999'>{}</th>"
_GROUP = "<tr><td colspan='3' style='text-align:left;font-weight:bold;padding-top:0.4em'>{}</td></tr>"


def _fmt(v) -> str:
    """A value as a short string: 4 significant digits, tuples and matrices compactly."""
    if v is None:
        return "None"
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return f"{int(v):,}"
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return "nan" if math.isnan(v) else f"{v:.4g}"
    if isinstance(v, (tuple, list, np.ndarray)):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return str(v)


def _cell(text, left=False, colspan=1) -> str:
    style = "padding:0.1em 0.6em" + (";text-align:left" if left else "")
    span = f" colspan='{colspan}'" if colspan > 1 else ""
    return f"<td style='{style}'{span}>{html.escape(text)}</td>"


def _row(name, value) -> str:
    """One parameter: a pair in two columns, anything else across both."""
    if isinstance(value, (tuple, list, np.ndarray)) and len(value) == 2 and not isinstance(value[0], (tuple, list)):
        cells = _cell(_fmt(value[0])) + _cell(_fmt(value[1]))
    else:
        cells = _cell(_fmt(value), colspan=2)
    return f"<tr>{_cell(name, left=True)}{cells}</tr>"


def _table(caption: str, groups, headers=("", "[0] drive", "[1] sense")) -> str:
    """``groups``: a list of ``(title, [(name, value), ...])``."""
    out = [f"<table style='{_STYLE}'>",
           f"<caption style='text-align:left;font-weight:bold;caption-side:top'>{html.escape(caption)}</caption>",
           "<tr>" + "".join(_HEAD.format(html.escape(h)) for h in headers) + "</tr>"]
    for title, rows in groups:
        if title:
            out.append(_GROUP.format(html.escape(title)))
        out.extend(_row(n, v) for n, v in rows)
    out.append("</table>")
    return "".join(out)


#: The blocks of a configuration, in the order of the loop, with what each is.
_BLOCKS = (
    ("plant", "gyroscope (1)-(4)"), ("disturbance", "disturbance (60)"), ("reference", "reference (59)"),
    ("funnel", "funnel (13)-(14)"), ("dsc", "dynamic surface filter (27)"),
    ("estimator", "estimator (10) / (22)-(23)"), ("law", "control law (43)-(45)"),
    ("quantizer", "logarithmic quantizer (5)"),
    ("rate", "angular rate Omega_z(t)"), ("sensor", "measurements (noise, ADC, delay)"),
    ("readout", "rate readout"),
)


def config_html(cfg) -> str:
    """A configuration by block, each parameter under its flat name (what ``cfg.replace`` takes)."""
    from .params import FLAT_NAMES

    by_group: dict[str, list] = {}
    for flat, (g, f) in FLAT_NAMES.items():
        by_group.setdefault(g, []).append((flat, f))
    groups = []
    for g, what in _BLOCKS:
        rows = []
        for flat, f in by_group.get(g, []):
            v = getattr(getattr(cfg, g), f)
            if flat == "centers":
                c = np.asarray(v, float)
                v = f"{c.shape[0]} centres in [{c.min():.3g}, {c.max():.3g}]" if c.size else "none"
            elif flat in ("K", "D"):
                v = "((" + ", ".join(_fmt(x) for x in v[0]) + "), (" + ", ".join(_fmt(x) for x in v[1]) + "))"
            rows.append((flat, v))
        if g == "quantizer":
            rows.append(("top level u_N", cfg.quantizer.top_level))
        groups.append((f"{g}: {what}", rows))
    return _table(f"Config '{cfg.name}'", groups)


def result_html(res) -> str:
    """A run: its structure and settings, then its figures of merit per axis."""
    from . import metrics

    v = res.violation
    if v is None:
        status = "complete"
    elif v.get("kind") == "funnel":
        status = f"left the funnel at t = {v['t']:.4g} s on axis {v['axis']} ({'drive' if v['axis'] == 0 else 'sense'})"
    else:
        status = f"stopped at t = {v['t']:.4g} s ({v['kind']} in {v.get('where', '')})"
    structure = (f"{res.controller} / {res.estimator} / {res.quantizer or 'no quantizer'}" if res.controller
                 else f"diagram '{res.system_name}'")
    run = [("structure", structure), ("engine, mode", f"{res.engine}, {res.mode}"), ("dt (s)", res.dt),
           ("samples", res.n), ("t (s)", f"[{res.t[0]:.4g}, {res.t[-1]:.4g}]"), ("status", status),
           ("configuration", res.config.name if res.config is not None else "(the diagram's own parameters)")]
    if "wall_time_s" in res.info:
        run.append(("wall time (s)", float(res.info["wall_time_s"])))
    t_from = float(res.t[-1]) / 2
    merit = []
    if res.has("u_q"):
        merit.append(("transmissions", metrics.transmissions(res)))
    if res.completed and res.has("e_p"):  # a stopped run has no steady state
        merit += [(f"steady std e_p, t >= {t_from:.3g} s", metrics.steady_std(res, t_from)),
                  (f"steady max |e_p|, t >= {t_from:.3g} s", metrics.steady_max(res, t_from))]
    if res.has("zeta") and res.config is not None:
        merit.append(("funnel margin", metrics.funnel_margin(res)))
    if res.has("u"):
        merit.append(("peak |u|", np.abs(res.u).max(axis=0)))
    sections = [("run", run)] + ([("figures of merit", merit)] if merit else [])
    return _table("SimulationResult", sections)


def _per_axis_rows(stats, columns, stat):
    """Rows ``name: (value[0], value[1])`` of a table whose columns are ``name[0]``, ``name[1]``."""
    names = []
    for c in columns:
        if c.endswith("[0]") and c[:-3] + "[1]" in columns:
            names.append(c[:-3])
    return [(n, (stats.loc[stat, f"{n}[0]"], stats.loc[stat, f"{n}[1]"])) for n in names]


def montecarlo_html(mc) -> str:
    """A Monte Carlo study: how it was drawn, then the median and 5-95 % range of each figure."""
    s = mc.settings
    ok = int((mc.runs["status"] == "ok").sum())
    how = [("runs, seed", f"{mc.n}, {mc.seed}"), ("distribution", mc.distribution),
           ("relative uncertainty", ", ".join(f"{k} {v:g}" for k, v in mc.uncertainty.items())),
           ("run", f"T = {s['T']:g} s, dt = {s['dt']:g}, {s['mode']}, steady from {s['t_from']:g} s"),
           ("inside the funnel", f"{ok} of {mc.n} ({mc.in_funnel_share:.1%})")]
    summary = mc.summary
    cols = list(summary.columns)
    groups = [("Monte Carlo", how)]
    for stat, title in (("50%", "median"), ("5%", "5 %"), ("95%", "95 %")):
        groups.append((title, _per_axis_rows(summary, cols, stat)))
    return _table("MonteCarloResult", groups)


def sweep_html(sw) -> str:
    """A sweep: its grid and settings, how many points stayed inside, and its Pareto fronts."""
    t = sw.table
    ok = int((t["status"] == "ok").sum()) if "status" in t else 0
    s = sw.info.get("settings", {})
    how = [("grid names", ", ".join(sw.names)), ("points", len(t)),
           ("run here, resumed", f"{sw.n_computed}, {sw.n_resumed}"), ("inside the funnel", f"{ok} of {len(t)}"),
           ("file", sw.path or "(in memory)")]
    if s:
        how.append(("run", f"T = {s['T']:g} s, dt = {s['dt']:g}, {s['mode']}, steady from {s['t_from']:g} s"))
    front = [(f"Pareto front size ({'drive' if a == 0 else 'sense'})", len(sw.pareto(a))) for a in (0, 1)]
    cols = [*sw.names, "status", *(f"{m}[{a}]" for m in ("transmissions", "steady_std") for a in (0, 1))]
    head = t[[c for c in cols if c in t]].head(8).to_html(index=False, float_format=lambda x: f"{x:.4g}", border=0)
    if len(t) > 8:
        head += f"<p style='font-size:0.85em'>first 8 of {len(t)} rows: see .table</p>"
    return _table("SweepResult", [("sweep", how), ("transmissions against steady std", front)]) + head
