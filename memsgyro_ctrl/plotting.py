"""Paper-quality figures of simulation results.

Every function takes :class:`~memsgyro_ctrl.SimulationResult` objects (or tables built from
them), draws onto a new Matplotlib figure and returns it; nothing is shown. The library uses
Matplotlib's non-interactive ``Agg`` canvas (figures are made with
:class:`matplotlib.figure.Figure`, not ``pyplot``), so it runs headless and never opens a
window. :func:`save_figure` writes a figure as PNG and SVG.

Time is the paper's nondimensional time; it is labelled "Time (s)" as in the paper's figures.
Figure labels name the axes as the paper does, "drive axis (1)" and "sense axis (2)"; the
``axis`` arguments are 0 (drive) and 1 (sense), as the signals' columns.

Examples
--------
>>> import memsgyro_ctrl as mg
>>> res = mg.simulate(mg.presets.paper(), T=0.1, dt=1e-4, mode="sampled")
>>> fig = mg.plotting.tracking_errors(res)
>>> len(fig.axes)
4
"""

from __future__ import annotations

import math
import os
from contextlib import contextmanager

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .errors import ValidationError
from .kernels.quantizers import log_cell_lower, log_quantize

__all__ = [
    "STYLE",
    "comparison",
    "disturbance_estimate",
    "draw_funnel",
    "estimator_cost",
    "funnel_audit",
    "new_figure",
    "quantized_input",
    "quantizer_levels",
    "save_figure",
    "tracking",
    "tracking_errors",
]

#: Matplotlib settings of every figure of the toolbox (applied inside :func:`new_figure`).
STYLE = {
    "font.size": 8.5, "axes.titlesize": 9, "axes.labelsize": 8.5, "legend.fontsize": 7.5,
    "xtick.labelsize": 7.5, "ytick.labelsize": 7.5, "lines.linewidth": 1.0, "axes.grid": True,
    "grid.alpha": 0.3, "grid.linewidth": 0.5, "legend.framealpha": 0.9, "savefig.dpi": 200,
    "svg.fonttype": "none", "axes.formatter.limits": (-3, 4), "axes.formatter.use_mathtext": True,
}

AXIS_NAMES = ("drive axis (1)", "sense axis (2)")
TIME_LABEL = "Time (s)"
#: Colours: reference/true signal, proposed scheme, comparison, funnel.
C_REF, C_MAIN, C_ALT, C_FUNNEL = "0.15", "tab:blue", "tab:red", "tab:green"


@contextmanager
def _style():
    with matplotlib.rc_context(STYLE):
        yield


def new_figure(nrows: int = 2, ncols: int = 1, width: float = 6.6, row_height: float = 1.9, **kw):
    """A figure with a grid of axes, in the toolbox style, on the Agg canvas.

    Parameters
    ----------
    nrows, ncols : int
        Grid of axes.
    width, row_height : float
        Figure width and height of one row, in inches (6.6 in is a two-column paper width).
    **kw
        Passed to :meth:`matplotlib.figure.Figure.subplots`.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : numpy.ndarray of matplotlib.axes.Axes, shape (nrows, ncols)
    """
    with _style():
        fig = Figure(figsize=(width, row_height * nrows + 0.4), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
        for ax in axes.flat:
            ax.grid(True)
    return fig, axes


def save_figure(fig: Figure, path_stem, formats=("png", "svg")) -> list[str]:
    """Write ``fig`` as ``path_stem.png`` and ``path_stem.svg``; return the paths written.

    Existing files of the same name are replaced: the caller decides whether that is allowed
    (``memsgyro reproduce`` writes into a fresh staging directory). The figure's layout is
    computed once, at the first save, and then kept fixed.
    """
    stem = os.fspath(path_stem)
    out = []
    with _style():
        if fig.get_layout_engine() is not None:
            # lay the figure out once, then keep that layout for every format (one layout pass, not one per file)
            fig.canvas.draw()
            fig.set_layout_engine("none")
        for ext in formats:
            p = f"{stem}.{ext}"
            fig.savefig(p, dpi=200 if ext == "png" else None)
            out.append(p)
    return out


def _axis(axis) -> int:
    if axis not in (0, 1):
        raise ValidationError("axis", axis, "0 (drive) or 1 (sense)")
    return axis


def draw_funnel(ax, res, axis: int, *, normalised: bool = False, label: str | None = "funnel",
                fill: bool = True):
    """Draw the prescribed funnel ``-eps_lo rho < e_p < eps_up rho`` (13) of one axis.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    res : SimulationResult
        Its ``rho`` and configuration give the bounds.
    axis : {0, 1}
    normalised : bool
        Draw the bounds of ``zeta = e_p/rho`` instead, ``-eps_lo`` and ``eps_up``.
    label : str or None
        Legend label of the bounds.
    fill : bool
        Shade the admissible region lightly.
    """
    axis = _axis(axis)
    lo, hi = res.eps_bounds
    lo, hi = lo[:, axis], hi[:, axis]
    if normalised:
        f = res.config.funnel
        lo = np.full_like(lo, -f.eps_lo[axis])
        hi = np.full_like(hi, f.eps_up[axis])
    ax.plot(res.t, hi, color=C_FUNNEL, ls="--", lw=0.9, label=label)
    ax.plot(res.t, lo, color=C_FUNNEL, ls="--", lw=0.9)
    if fill:
        ax.fill_between(res.t, lo, hi, color=C_FUNNEL, alpha=0.07, lw=0)


def quantizer_levels(cfg, axis: int) -> np.ndarray:
    """The positive output levels ``u_1 < ... < u_N`` of the logarithmic quantizer (5) of one axis.

    Computed by the quantizer kernel itself (each level is the output on its cell), so it is
    exactly what the loop applies. An unbounded quantizer (``levels=None``) is listed up to
    ``1e6``.
    """
    axis = _axis(axis)
    q = cfg.quantizer
    um, d = q.u_min[axis], q.level_ratio[axis]
    top = math.inf if q.levels is None else float(q.levels)
    out = []
    r = 1.0
    while r <= top:
        edge = log_cell_lower(r + 1.0, um, d)  # upper edge of cell r: its point closest to cell r+1
        level = log_quantize(edge, um, d, top)
        out.append(level)
        if level > 1e6:
            break
        r += 1.0
    return np.array(out)


def _finish(fig, title=None):
    if title:
        fig.suptitle(title, fontsize=9.5)
    return fig


def _steady_window(res, t_steady):
    T = float(res.t[-1])
    return (T / 2 if t_steady is None else t_steady), T


def tracking_errors(res, t_steady: float | None = None, title: str | None = None) -> Figure:
    """Fig. 3: the tracking errors e_p1, e_p2 inside their funnels.

    Left: the whole run with the funnel (13). Right: the steady state (``t >= t_steady``,
    default half the run) on its own scale, with the band ``+-rho_inf`` where it is in view.
    """
    t0, t1 = _steady_window(res, t_steady)
    fig, axes = new_figure(2, 2, gridspec_kw={"width_ratios": [1.15, 1]})
    m = res.window(t0, t1)
    for i in range(2):
        ax = axes[i, 0]
        draw_funnel(ax, res, i, label=r"funnel $(-\varepsilon_{lo}\rho, \varepsilon_{up}\rho)$")
        ax.plot(res.t, res.e_p[:, i], color=C_MAIN, label=f"$e_{{p{i + 1}}}$")
        ax.set_ylabel(f"$e_{{p{i + 1}}}$")
        ax.set_title(f"Tracking error, {AXIS_NAMES[i]}")
        lo, hi = res.eps_bounds
        ax.set_ylim(1.1 * min(lo[:, i].min(), res.e_p[:, i].min()), 1.9 * max(hi[:, i].max(), res.e_p[:, i].max()))
        ax.legend(loc="upper right")
        ax2 = axes[i, 1]
        ax2.plot(res.t[m], res.e_p[m, i], color=C_MAIN, lw=0.8, label=f"$e_{{p{i + 1}}}$")
        ax2.set_ylabel(f"$e_{{p{i + 1}}}$")
        ax2.set_title(f"Steady state, {AXIS_NAMES[i]}")
        ax2.annotate(f"funnel at $\\pm${res.config.funnel.rho_inf[i]:g}, off this scale", xy=(0.02, 0.95),
                     xycoords="axes fraction", fontsize=7, color="0.3", va="top",
                     bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85})
        ax2.set_xlim(t0, t1)
    for ax in axes[1]:
        ax.set_xlabel(TIME_LABEL)
    return _finish(fig, title)


def tracking(res, title: str | None = None) -> Figure:
    """Fig. 4: position and velocity against their references, both axes."""
    fig, axes = new_figure(2, 2)
    for i in range(2):
        ax = axes[0, i]
        ax.plot(res.t, res.x_pd[:, i], color=C_REF, ls="--", lw=1.2, label=f"$x_{{pd{i + 1}}}$ (reference)")
        ax.plot(res.t, res.x_p[:, i], color=C_MAIN, label=f"$x_{{p{i + 1}}}$")
        ax.set_ylabel(f"Position $x_{{p{i + 1}}}$")
        ax.set_title(f"Position, {AXIS_NAMES[i]}")
        ax.legend(loc="lower left" if i == 0 else "upper right")
        ax = axes[1, i]
        ax.plot(res.t, res.x_pd_dot[:, i], color=C_REF, ls="--", lw=1.2, label=rf"$\dot x_{{pd{i + 1}}}$ (reference)")
        ax.plot(res.t, res.x_v[:, i], color=C_MAIN, label=f"$x_{{v{i + 1}}}$")
        ax.set_ylabel(f"Velocity $x_{{v{i + 1}}}$")
        ax.set_title(f"Velocity, {AXIS_NAMES[i]}")
        ax.set_xlabel(TIME_LABEL)
        # the initial velocity transient is far larger than the reference: keep the reference in view
        ref = np.abs(res.x_pd_dot[:, i]).max()
        late = np.abs(res.x_v[res.window(0.1), i]).max() if np.any(res.window(0.1)) else ref
        lim = 1.6 * max(ref, late, 0.05)
        peak = np.abs(res.x_v[:, i]).max()
        if peak > lim:
            ax.set_ylim(-lim, lim)
            ax.annotate(f"transient peak |x_v| = {peak:.3g}", xy=(0.98, 0.04), xycoords="axes fraction",
                        ha="right", fontsize=7, color="0.3")
        ax.legend(loc="upper right")
    return _finish(fig, title)


def disturbance_estimate(res, title: str | None = None) -> Figure:
    """Fig. 5: the lumped disturbance F (2) and its estimate F_hat, both axes."""
    fig, axes = new_figure(2, 1)
    est = "MLP (22)" if res.estimator == "mlp" else "RBFNN (10)"
    for i in range(2):
        ax = axes[i, 0]
        ax.plot(res.t, res.F[:, i], color=C_REF, lw=0.9, label=f"$F_{i + 1}$ (true)")
        ax.plot(res.t, res.F_hat[:, i], color=C_MAIN, lw=1.1, label=rf"$\hat F_{i + 1}$, {est}")
        ax.set_ylabel(f"$F_{i + 1}$, $\\hat F_{i + 1}$")
        ax.set_title(f"Lumped disturbance and its estimate, {AXIS_NAMES[i]}")
        ax.legend(loc="best", ncols=2)
    axes[1, 0].set_xlabel(TIME_LABEL)
    return _finish(fig, title)


def quantized_input(res, window: float = 0.005, t_zoom: float | None = None, title: str | None = None) -> Figure:
    """Fig. 6: the control u (45) and the quantized input Q(u) (5), both axes.

    Left: the whole run on a symmetric-log axis (the transient is 100 times the steady
    effort). Right: a window of ``window`` s starting at ``t_zoom`` (default: half the run)
    with Q(u) held over each sample and the quantizer's levels drawn as dotted lines.
    """
    t0 = float(res.t[-1]) / 2 if t_zoom is None else float(t_zoom)
    t1 = min(t0 + window, float(res.t[-1]))
    m = res.window(t0, t1)
    fig, axes = new_figure(2, 2, gridspec_kw={"width_ratios": [1, 1.2]})
    for i in range(2):
        ax = axes[i, 0]
        ax.plot(res.t, res.u[:, i], color=C_ALT, lw=0.7, label=f"$u_{i + 1}$")
        ax.plot(res.t, res.u_q[:, i], color=C_MAIN, lw=0.7, label=f"$Q(u_{i + 1})$", drawstyle="steps-post")
        ax.set_yscale("symlog", linthresh=10.0)
        ax.set_ylabel(f"$u_{i + 1}$, $Q(u_{i + 1})$")
        ax.set_title(f"Control input, {AXIS_NAMES[i]}")
        ax.legend(loc="lower center", ncols=2)
        ax = axes[i, 1]
        seg = np.concatenate([res.u[m, i], res.u_q[m, i]])
        lo, hi = float(seg.min()), float(seg.max())
        if res.quantizer == "log":
            lv = quantizer_levels(res.config, i)
            lv = np.concatenate([-lv[::-1], [0.0], lv])
            # show the levels the signal uses and one more on each side
            k0 = max(int(np.searchsorted(lv, lo)) - 1, 0)
            k1 = min(int(np.searchsorted(lv, hi, side="right")), lv.size - 1)
            lo, hi = min(lo, lv[k0]), max(hi, lv[k1])
            for k, y in enumerate(lv[k0:k1 + 1]):
                ax.axhline(y, color="0.55", ls=":", lw=0.7, label="LQ levels" if k == 0 else None)
        pad = 0.08 * max(hi - lo, 1e-9)
        ax.plot(res.t[m], res.u[m, i], color=C_ALT, lw=0.9, label=f"$u_{i + 1}$")
        ax.plot(res.t[m], res.u_q[m, i], color=C_MAIN, lw=1.0, label=f"$Q(u_{i + 1})$", drawstyle="steps-post")
        ax.set_ylim(lo - pad, hi + 3.5 * pad)
        ax.set_ylabel(f"$u_{i + 1}$, $Q(u_{i + 1})$")
        ax.set_xlim(t0, t1)
        ax.set_title(f"Zoom on {t0:g}-{t1:g} s, {AXIS_NAMES[i]}")
        ax.legend(loc="upper right", ncols=3)
    for ax in axes[1]:
        ax.set_xlabel(TIME_LABEL)
    return _finish(fig, title)


def comparison(runs: dict, t_transient: float = 0.1, t_steady: float | None = None, funnel_of=None,
               title: str | None = None) -> Figure:
    """Fig. 7: tracking errors of several controllers, transient and steady state.

    Parameters
    ----------
    runs : dict of str to SimulationResult
        Label -> run; drawn in this order (the first in the main colour).
    t_transient : float
        The left column shows ``0 <= t <= t_transient``.
    t_steady : float, optional
        The right column shows ``t >= t_steady`` (default half the first run).
    funnel_of : SimulationResult, optional
        Draw this run's funnel in the left column (default: the first run's).
    """
    if not runs:
        raise ValidationError("runs", runs, "a non-empty dict of label -> SimulationResult")
    labels = list(runs)
    first = runs[labels[0]]
    ts, te = _steady_window(first, t_steady)
    fig, axes = new_figure(2, 2)
    colours = [C_MAIN, C_ALT, "tab:orange", "tab:purple"]
    styles = ["-", "-", "--", "-."]
    fres = funnel_of or first
    for i in range(2):
        axl, axr = axes[i]
        m = fres.window(0, t_transient)
        lo, hi = fres.eps_bounds
        axl.plot(fres.t[m], hi[m, i], color=C_FUNNEL, ls="--", lw=0.9, label="funnel")
        axl.plot(fres.t[m], lo[m, i], color=C_FUNNEL, ls="--", lw=0.9)
        for k, lab in enumerate(labels):
            r = runs[lab]
            mt, ms = r.window(0, t_transient), r.window(ts, te)
            c, s = colours[k % 4], styles[k % 4]
            axl.plot(r.t[mt], r.e_p[mt, i], color=c, ls=s, label=lab)
            axr.plot(r.t[ms], r.e_p[ms, i], color=c, ls=s, lw=0.8, label=lab)
        axl.set_xlim(0, t_transient)
        axr.set_xlim(ts, te)
        axl.set_ylabel(f"$e_{{p{i + 1}}}$")
        axr.set_ylabel(f"$e_{{p{i + 1}}}$")
        axl.set_title(f"Transient, {AXIS_NAMES[i]}")
        axr.set_title(f"Steady state, {AXIS_NAMES[i]}")
        axr.margins(y=0.1)
    for ax in axes[1]:
        ax.set_xlabel(TIME_LABEL)
    # one legend for the four panels, below them: no curve is hidden behind a legend box
    with _style():
        handles, names = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, names, loc="outside lower center", ncols=len(names))
    return _finish(fig, title)


def funnel_audit(runs: dict, t_max: float = 0.08, title: str | None = None) -> Figure:
    """The parameter audit: ``zeta = e_p/rho`` of several configurations against the funnel bounds.

    A run stopped at a funnel violation (``res.violation``) is marked with a cross at the
    point where it left. The bottom row shows ``|u|`` on the sense axis against the top
    level ``u_N`` of each configuration's quantizer.

    Parameters
    ----------
    runs : dict of str to SimulationResult
        Label -> run (the runs may be stopped early, ``simulate(..., on_violation="stop")``).
    t_max : float
        Right end of the time axis.
    """
    if not runs:
        raise ValidationError("runs", runs, "a non-empty dict of label -> SimulationResult")
    fig, axes = new_figure(3, 1, row_height=1.75)
    fig.set_figheight(fig.get_figheight() + 0.9)
    colours = [C_ALT, "tab:orange", "tab:purple", C_MAIN]
    first = next(iter(runs.values()))
    f = first.config.funnel
    for i in range(2):
        ax = axes[i, 0]
        ax.axhline(f.eps_up[i], color=C_FUNNEL, ls="--", lw=0.9,
                   label=r"bounds $\varepsilon_{up}$, $-\varepsilon_{lo}$" if i == 0 else None)
        ax.axhline(-f.eps_lo[i], color=C_FUNNEL, ls="--", lw=0.9)
        for k, (lab, r) in enumerate(runs.items()):
            m = r.window(0, t_max)
            c = colours[k % 4]
            v = r.violation
            if v and v.get("kind") == "funnel":
                lab = f"{lab}: leaves at t = {v['t']:.4g} s ({AXIS_NAMES[v['axis']]})"
            elif r.completed:
                lab = f"{lab}: stays inside"
            ax.plot(r.t[m], r.zeta[m, i], color=c, lw=1.0, label=lab if i == 0 else None)
            if v and v.get("kind") == "funnel" and v["axis"] == i and v["t"] <= t_max:
                ax.plot([v["t"]], [v["zeta"]], marker="x", ms=7, mew=1.6, color=c, ls="none")
        ax.set_xlim(0, t_max)
        ax.set_ylabel(rf"$\zeta_{i + 1} = e_{{p{i + 1}}}/\rho_{i + 1}$")
        ax.set_title(f"Normalised error, {AXIS_NAMES[i]}")
        ax.set_ylim(-1.25 * f.eps_lo[i], 1.25 * f.eps_up[i])
    fig.legend(loc="outside lower center", ncols=1)
    ax = axes[2, 0]
    for k, (lab, r) in enumerate(runs.items()):
        m = r.window(0, t_max)
        c = colours[k % 4]
        ax.plot(r.t[m], np.abs(r.u[m, 1]), color=c, lw=0.9)
    tops = sorted({(r.config.quantizer.levels, r.config.quantizer.top_level[1]) for r in runs.values()},
                  key=lambda x: x[1])
    for k, (N, top) in enumerate(tops):
        if math.isfinite(top):
            ax.axhline(top, color="0.35", ls=":", lw=0.9)
            ax.annotate(f"top level $u_N$ = {top:.3g} (N = {N})", xy=(t_max, top), xytext=(-4, -9 if k == 0 else 3),
                        textcoords="offset points", ha="right", fontsize=7, color="0.3")
    ax.set_yscale("log")
    ax.set_xlim(0, t_max)
    ax.set_ylabel(r"$|u_2|$")
    ax.set_title("Control effort, sense axis, against the quantizer's top level")
    ax.set_xlabel(TIME_LABEL)
    return _finish(fig, title)


def estimator_cost(table, title: str | None = None) -> Figure:
    """Table 3 as a figure: time of one estimator update and accuracy against the number of nodes.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``estimator`` ("MLP"/"RBFNN"), ``nodes``, ``update_time_ns``,
        ``steady_std_e_p[0]``, ``steady_std_e_p[1]`` and optionally ``weights_time_ns`` (as made
        by :mod:`memsgyro_ctrl.study`).
    """
    need = {"estimator", "nodes", "update_time_ns", "steady_std_e_p[0]", "steady_std_e_p[1]"}  # weights_time_ns optional
    if not need <= set(table.columns):
        raise ValidationError("table", sorted(table.columns), f"a table with the columns {sorted(need)}")
    fig, axes = new_figure(1, 3, row_height=2.3)
    colours = {"MLP": C_MAIN, "RBFNN": C_ALT}
    for name, g in table.groupby("estimator", sort=False):
        g = g.sort_values("nodes")
        c = colours.get(name, "0.3")
        axes[0, 0].plot(g["nodes"], g["update_time_ns"], marker="o", ms=3.5, color=c, label=f"{name}, whole update")
        if "weights_time_ns" in g:
            axes[0, 0].plot(g["nodes"], g["weights_time_ns"], marker="s", ms=3, ls="--", color=c,
                            label=f"{name}, weight step")
        axes[0, 1].plot(g["nodes"], g["steady_std_e_p[0]"], marker="o", ms=3.5, color=c, label=name)
        axes[0, 2].plot(g["nodes"], g["steady_std_e_p[1]"], marker="o", ms=3.5, color=c, label=name)
    axes[0, 0].set_ylabel("Time of one update (ns)")
    axes[0, 0].set_title("Cost of one update")
    axes[0, 1].set_ylabel(r"steady std $e_{p1}$")
    axes[0, 1].set_title("Accuracy, drive axis")
    axes[0, 2].set_ylabel(r"steady std $e_{p2}$")
    axes[0, 2].set_title("Accuracy, sense axis")
    for ax in axes[0]:
        ax.set_xscale("log")
        ax.set_xlabel("Number of nodes n")
        ax.legend(fontsize=6.5)
    axes[0, 0].set_yscale("log")
    return _finish(fig, title)
