"""Paper-quality figures of simulation results.

Every helper takes :class:`~memsgyro_ctrl.SimulationResult` objects (or tables built from
them) and draws them as matplotlib's and pandas' plotting functions do:

- ``ax=None`` (the default) draws on a new figure; ``ax=`` an :class:`~matplotlib.axes.Axes`
  (for a one-panel helper) or an array of them (for a grid, ``axes.size`` panels, e.g. from
  ``plt.subplots(2, 2)``) draws on those;
- the helper returns what it drew on: the ``Axes`` of a one-panel helper, else a
  ``(nrows, ncols)`` array of ``Axes`` (``axes.flat[0].figure`` is the figure).

New figures are made in one place, :func:`new_figure`, in the toolbox style (:data:`STYLE`).
In a notebook (inline or widget backend) or an interactive ``pyplot`` session they are
``pyplot`` figures, so they display as every other figure there does; elsewhere (scripts,
the command line, the tests) they are plain :class:`matplotlib.figure.Figure` objects on the
non-interactive Agg canvas, never registered with ``pyplot``: the helpers run headless, open no
window and leave no figure behind. :func:`save_figure` writes a figure as PNG and SVG.

Time is the paper's nondimensional time; it is labelled "Time (s)" as in the paper's figures.
Figure labels name the axes as the paper does, "drive axis (1)" and "sense axis (2)"; the
``axis`` arguments are 0 (drive) and 1 (sense), as the signals' columns.

Examples
--------
>>> import memsgyro_ctrl as mg
>>> res = mg.simulate(mg.presets.paper(), T=0.1, dt=1e-4, mode="sampled")
>>> axes = mg.plotting.tracking_errors(res)
>>> axes.shape
(2, 2)
>>> ax = mg.plotting.result_view(res, signals="zeta", ax=axes[:, 0])  # on axes of your own
"""

from __future__ import annotations

import math
import os
import sys
from contextlib import contextmanager

import matplotlib
import matplotlib.ticker
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .errors import ValidationError
from .kernels.quantizers import log_cell_lower, log_quantize

__all__ = [
    "STYLE",
    "allan",
    "channel_pareto",
    "channel_zoom",
    "comparison",
    "disturbance_estimate",
    "draw_funnel",
    "estimator_cost",
    "funnel_audit",
    "new_figure",
    "quantized_input",
    "quantizer_levels",
    "rate_readout",
    "result_view",
    "save_figure",
    "scale_factor_fit",
    "tracking",
    "tracking_errors",
]

#: Matplotlib settings of every figure of the toolbox (applied inside :func:`new_figure`).
STYLE = {
    "font.size": 8.5, "axes.titlesize": 9, "axes.labelsize": 8.5, "legend.fontsize": 7.5,
    "xtick.labelsize": 7.5, "ytick.labelsize": 7.5, "lines.linewidth": 1.0, "axes.grid": True,
    "grid.alpha": 0.3, "grid.linewidth": 0.5, "legend.framealpha": 0.9, "savefig.dpi": 200,
    "svg.fonttype": "none", "axes.formatter.limits": (-3, 4), "axes.formatter.use_mathtext": True,
    "axes.titlepad": 11.0,  # clear of the y axis's offset text (x10^-3) at the top left
}

AXIS_NAMES = ("drive axis (1)", "sense axis (2)")
TIME_LABEL = "Time (s)"
#: Colours: reference/true signal, proposed scheme, comparison, funnel.
C_REF, C_MAIN, C_ALT, C_FUNNEL = "0.15", "tab:blue", "tab:red", "tab:green"


@contextmanager
def _style():
    with matplotlib.rc_context(STYLE):
        yield


def _pyplot_session() -> bool:
    """True where new figures should be ``pyplot`` figures: a notebook or an interactive session.

    Read without resolving the backend (which would import ``pyplot``): only a backend the user
    chose, or that a notebook kernel set, counts.
    """
    get = getattr(matplotlib.rcParams, "_get_backend_or_none", None)
    backend = (get() if get is not None else matplotlib.rcParams.get("backend", "")) or ""
    backend = backend.lower()
    if "inline" in backend or "ipympl" in backend or "widget" in backend:
        return True
    return "matplotlib.pyplot" in sys.modules and matplotlib.is_interactive()


def new_figure(nrows: int = 2, ncols: int = 1, width: float = 6.6, row_height: float = 1.9, **kw):
    """A figure with a grid of axes, in the toolbox style: the one way the helpers make figures.

    In a notebook or an interactive ``pyplot`` session the figure is made by ``pyplot`` (so that
    it displays); elsewhere it is a plain :class:`~matplotlib.figure.Figure` on the Agg canvas,
    not registered with ``pyplot`` (nothing to close, no window).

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
    figsize = (width, row_height * nrows + 0.4)
    with _style():
        if _pyplot_session():
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=figsize, layout="constrained")
        else:
            fig = Figure(figsize=figsize, layout="constrained")
            FigureCanvasAgg(fig)
        axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
        for ax in axes.flat:
            ax.grid(True)
    return fig, axes


def _axes_grid(ax, nrows: int, ncols: int, **figure_kw):
    """The ``(nrows, ncols)`` array of Axes a helper draws on, and whether it made their figure.

    ``ax=None``: a new figure (:func:`new_figure`, ``figure_kw`` passed on); else the Axes
    given, one or an array of ``nrows * ncols`` of them, in row-major order.
    """
    if ax is None:
        _fig, axes = new_figure(nrows, ncols, **figure_kw)
        return axes, True
    arr = np.empty(1, dtype=object)
    arr[0] = ax
    if not isinstance(ax, Axes):
        try:
            arr = np.array(list(np.asarray(ax, dtype=object).flat), dtype=object)
        except TypeError:
            pass
    n = nrows * ncols
    if arr.size != n or not all(isinstance(a, Axes) for a in arr):
        shape = "one matplotlib Axes" if n == 1 else f"an array of {n} matplotlib Axes (shape ({nrows}, {ncols}))"
        raise ValidationError("ax", ax, f"None (a new figure) or {shape}",
                              hint=f"For example: fig, ax = plt.subplots({nrows}, {ncols}).")
    return arr.reshape(nrows, ncols), False


def _drew_on(axes):
    """What a helper returns: its one Axes, or its (nrows, ncols) array of Axes."""
    return axes[0, 0] if axes.size == 1 else axes


def _figure_of(obj) -> Figure:
    if isinstance(obj, Figure):
        return obj
    if isinstance(obj, Axes):
        return obj.figure
    try:
        first = next(iter(np.asarray(obj, dtype=object).flat))
    except (TypeError, StopIteration):
        first = None
    if isinstance(first, Axes):
        return first.figure
    raise ValidationError("fig", type(obj).__name__, "a matplotlib Figure, an Axes or an array of Axes "
                          "(what the plot helpers return)")


def save_figure(fig, path_stem, formats=("png", "svg")) -> list[str]:
    """Write a figure as ``path_stem.png`` and ``path_stem.svg``; return the paths written.

    ``fig`` is a :class:`~matplotlib.figure.Figure`, or what a helper returned (an Axes or an
    array of Axes: their figure is written). Existing files of the same name are replaced: the
    caller decides whether that is allowed (``memsgyro reproduce`` writes into a fresh staging
    directory). The figure's layout is computed once, at the first save, and then kept fixed.
    """
    fig = _figure_of(fig)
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

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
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
    return ax


#: What :func:`result_view` draws by default: the errors in their funnels, u with Q(u).
RESULT_VIEW_SIGNALS = ("e_p", "u")

#: Axis labels of the signals :func:`result_view` draws, by name (LaTeX, the paper's symbols;
#: ``{k}`` is the paper's axis number, 1 drive and 2 sense).
_SYMBOLS = {
    "x_p": "x_{{p{k}}}", "x_v": "x_{{v{k}}}", "x_pd": "x_{{pd{k}}}", "x_pd_dot": r"\dot x_{{pd{k}}}",
    "e_p": "e_{{p{k}}}", "u": "u_{k}", "u_q": "Q(u_{k})", "rho": r"\rho_{k}", "zeta": r"\zeta_{k}",
    "F": "F_{k}", "F_hat": r"\hat F_{k}", "z": "z_{k}", "alpha": r"\alpha_{k}", "abar": r"\bar\alpha_{k}",
    "abar_dot": r"\dot{{\bar\alpha}}_{k}", "e_v": "e_{{v{k}}}", "v": "v_{k}", "xi": r"\xi_{k}",
}


def _symbol(name: str, axis: int) -> str:
    return "$" + _SYMBOLS[name].format(k=axis + 1) + "$"


def _view_signals(signals) -> list[str]:
    if signals is None:
        return list(RESULT_VIEW_SIGNALS)
    names = [signals] if isinstance(signals, str) else list(signals)
    known = sorted(_SYMBOLS)
    if not names or any(not isinstance(n, str) or n not in _SYMBOLS for n in names):
        raise ValidationError("signals", signals, f"None, or a name or list of names of per-axis signals, among {known}",
                              hint="For example: res.plot(signals=['e_p', 'zeta', 'u']).")
    return names


def result_view(res, signals=None, ax=None):
    """The usual view of a run: one row per signal, the drive axis left and the sense axis right.

    ``e_p`` is drawn inside its funnel (13), ``zeta = e_p/rho`` inside its bounds
    ``(-eps_lo, eps_up)``, ``u`` with the quantized input Q(u) held over each sample (on a
    symmetric-log scale: the transient is a hundred times the steady effort), ``F`` with its
    estimate ``F_hat``, ``x_p`` and ``x_v`` with their references; any other signal alone.
    A run stopped at a funnel violation is marked with a cross where it left.

    Parameters
    ----------
    res : SimulationResult
    signals : str or list of str, optional
        Names of per-axis signals of the result, one row each (default ``["e_p", "u"]``).
    ax : array of matplotlib.axes.Axes, optional
        ``2 * len(signals)`` axes to draw on (row-major: signal by signal, drive then sense);
        default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (len(signals), 2)

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> res = mg.simulate(mg.presets.paper(), T=0.1, dt=1e-4, mode="sampled")
    >>> mg.plotting.result_view(res, ["e_p", "zeta", "u"]).shape
    (3, 2)
    """
    names = _view_signals(signals)
    axes, made = _axes_grid(ax, len(names), 2, row_height=1.7, sharex=True)
    v = res.violation if (res.violation or {}).get("kind") == "funnel" else None
    with _style():
        for r, name in enumerate(names):
            for i in range(2):
                a = axes[r, i]
                sym = _symbol(name, i)
                if name in ("e_p", "zeta"):
                    draw_funnel(a, res, i, normalised=name == "zeta", label="funnel")
                    a.plot(res.t, getattr(res, name)[:, i], color=C_MAIN, label=sym)
                    if v is not None and v["axis"] == i:
                        k = res.n - 1
                        y = v["zeta"] if name == "zeta" else res.e_p[k, i]
                        a.plot([v["t"]], [y], marker="x", ms=7, mew=1.6, color=C_ALT, ls="none",
                               label=f"leaves at t = {v['t']:.4g} s")
                    if name == "e_p":  # the funnel starts wide: keep the error in view
                        lo, hi = res.eps_bounds
                        e = res.e_p[:, i]
                        a.set_ylim(1.1 * min(lo[:, i].min(), e.min()), 1.1 * max(hi[:, i].max(), e.max()))
                elif name in ("u", "u_q"):
                    a.plot(res.t, res.u[:, i], color=C_ALT, lw=0.7, label=_symbol("u", i))
                    if res.quantizer is not None:
                        a.plot(res.t, res.u_q[:, i], color=C_MAIN, lw=0.7, label=_symbol("u_q", i),
                               drawstyle="steps-post")
                    a.set_yscale("symlog", linthresh=10.0)
                    sym = _symbol("u", i) + (", " + _symbol("u_q", i) if res.quantizer is not None else "")
                elif name in ("F", "F_hat"):
                    a.plot(res.t, res.F[:, i], color=C_REF, lw=0.9, label=_symbol("F", i))
                    a.plot(res.t, res.F_hat[:, i], color=C_MAIN, lw=1.0, label=_symbol("F_hat", i))
                    sym = _symbol("F", i) + ", " + _symbol("F_hat", i)
                elif name in ("x_p", "x_v"):
                    ref = "x_pd" if name == "x_p" else "x_pd_dot"
                    a.plot(res.t, getattr(res, ref)[:, i], color=C_REF, ls="--", lw=1.1, label=_symbol(ref, i))
                    a.plot(res.t, getattr(res, name)[:, i], color=C_MAIN, label=sym)
                else:
                    a.plot(res.t, getattr(res, name)[:, i], color=C_MAIN, label=sym)
                a.set_ylabel(sym)
                if r == 0:
                    a.set_title(AXIS_NAMES[i][0].upper() + AXIS_NAMES[i][1:])
                if len(a.get_lines()) > 1:
                    a.legend(loc="best", ncols=2)
        for a in axes[-1]:
            a.set_xlabel(TIME_LABEL)
        if made:
            text = repr(res)
            axes[0, 0].figure.suptitle(text[text.index("(") + 1:-1], fontsize=8)
    return axes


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


def _finish(axes, title=None):
    if title:
        axes.flat[0].figure.suptitle(title, fontsize=9.5)
    return _drew_on(axes)


def _legend_below(axes, handles, names, ncols):
    """One legend for all panels, below them (outside the axes where the figure's layout allows it)."""
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    fig = axes.flat[0].figure
    outside = isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
    fig.legend(handles, names, loc="outside lower center" if outside else "lower center", ncols=ncols)


def _steady_window(res, t_steady):
    T = float(res.t[-1])
    return (T / 2 if t_steady is None else t_steady), T


def tracking_errors(res, t_steady: float | None = None, title: str | None = None, *, ax=None):
    """Fig. 3: the tracking errors e_p1, e_p2 inside their funnels.

    Left: the whole run with the funnel (13). Right: the steady state (``t >= t_steady``,
    default half the run) on its own scale, with the band ``+-rho_inf`` where it is in view.

    Parameters
    ----------
    res : SimulationResult
    t_steady : float, optional
        Start of the steady-state panels (default half the run).
    title : str, optional
        Title of the figure.
    ax : array of 4 matplotlib.axes.Axes, optional
        Draw on these (rows: drive, sense; columns: whole run, steady state); default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (2, 2)
    """
    t0, t1 = _steady_window(res, t_steady)
    axes, _ = _axes_grid(ax, 2, 2, gridspec_kw={"width_ratios": [1.15, 1]})
    with _style():
        _tracking_errors(axes, res, t0, t1)
    return _finish(axes, title)


def _tracking_errors(axes, res, t0, t1):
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


def tracking(res, title: str | None = None, *, ax=None):
    """Fig. 4: position and velocity against their references, both axes.

    Parameters
    ----------
    res : SimulationResult
    title : str, optional
        Title of the figure.
    ax : array of 4 matplotlib.axes.Axes, optional
        Draw on these (rows: position, velocity; columns: drive, sense); default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (2, 2)
    """
    axes, _ = _axes_grid(ax, 2, 2)
    with _style():
        _tracking(axes, res)
    return _finish(axes, title)


def _tracking(axes, res):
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


def disturbance_estimate(res, title: str | None = None, *, ax=None):
    """Fig. 5: the lumped disturbance F (2) and its estimate F_hat, both axes.

    Parameters
    ----------
    res : SimulationResult
    title : str, optional
        Title of the figure.
    ax : array of 2 matplotlib.axes.Axes, optional
        Draw on these (drive, sense); default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (2, 1)
    """
    axes, _ = _axes_grid(ax, 2, 1)
    est = "MLP (22)" if res.estimator == "mlp" else "RBFNN (10)"
    with _style():
        for i in range(2):
            a = axes[i, 0]
            a.plot(res.t, res.F[:, i], color=C_REF, lw=0.9, label=f"$F_{i + 1}$ (true)")
            a.plot(res.t, res.F_hat[:, i], color=C_MAIN, lw=1.1, label=rf"$\hat F_{i + 1}$, {est}")
            a.set_ylabel(f"$F_{i + 1}$, $\\hat F_{i + 1}$")
            a.set_title(f"Lumped disturbance and its estimate, {AXIS_NAMES[i]}")
            a.legend(loc="best", ncols=2)
        axes[1, 0].set_xlabel(TIME_LABEL)
    return _finish(axes, title)


def quantized_input(res, window: float = 0.005, t_zoom: float | None = None, title: str | None = None, *,
                    ax=None):
    """Fig. 6: the control u (45) and the quantized input Q(u) (5), both axes.

    Left: the whole run on a symmetric-log axis (the transient is 100 times the steady
    effort). Right: a window of ``window`` s starting at ``t_zoom`` (default: half the run)
    with Q(u) held over each sample and the quantizer's levels drawn as dotted lines.

    Parameters
    ----------
    res : SimulationResult
    window : float
        Length of the zoom, in s.
    t_zoom : float, optional
        Start of the zoom (default half the run).
    title : str, optional
        Title of the figure.
    ax : array of 4 matplotlib.axes.Axes, optional
        Draw on these (rows: drive, sense; columns: whole run, zoom); default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (2, 2)
    """
    t0 = float(res.t[-1]) / 2 if t_zoom is None else float(t_zoom)
    t1 = min(t0 + window, float(res.t[-1]))
    axes, _ = _axes_grid(ax, 2, 2, gridspec_kw={"width_ratios": [1, 1.2]})
    with _style():
        _quantized_input(axes, res, t0, t1)
    return _finish(axes, title)


def _quantized_input(axes, res, t0, t1):
    m = res.window(t0, t1)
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
        if res.quantizer in ("log", "hysteresis", "event") and res.config is not None:  # the levels of (5)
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


def comparison(runs: dict, t_transient: float = 0.1, t_steady: float | None = None, funnel_of=None,
               title: str | None = None, *, ax=None):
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
    title : str, optional
        Title of the figure.
    ax : array of 4 matplotlib.axes.Axes, optional
        Draw on these (rows: drive, sense; columns: transient, steady state); default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (2, 2)
    """
    if not runs:
        raise ValidationError("runs", runs, "a non-empty dict of label -> SimulationResult")
    axes, _ = _axes_grid(ax, 2, 2)
    with _style():
        _comparison(axes, runs, t_transient, t_steady, funnel_of)
    return _finish(axes, title)


def _comparison(axes, runs, t_transient, t_steady, funnel_of):
    labels = list(runs)
    first = runs[labels[0]]
    ts, te = _steady_window(first, t_steady)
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
    handles, names = axes[0, 0].get_legend_handles_labels()
    _legend_below(axes, handles, names, ncols=len(names))


def funnel_audit(runs: dict, t_max: float = 0.08, title: str | None = None, *, ax=None):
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
    title : str, optional
        Title of the figure.
    ax : array of 3 matplotlib.axes.Axes, optional
        Draw on these (zeta drive, zeta sense, |u| sense); default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (3, 1)
    """
    if not runs:
        raise ValidationError("runs", runs, "a non-empty dict of label -> SimulationResult")
    axes, made = _axes_grid(ax, 3, 1, row_height=1.75)
    if made:  # room for the legend below the panels
        fig = axes[0, 0].figure
        fig.set_figheight(fig.get_figheight() + 0.9)
    with _style():
        _funnel_audit(axes, runs, t_max)
    return _finish(axes, title)


def _funnel_audit(axes, runs, t_max):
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
    handles, names = axes[0, 0].get_legend_handles_labels()
    _legend_below(axes, handles, names, ncols=1)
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


def estimator_cost(table, title: str | None = None, *, ax=None):
    """Table 3 as a figure: time of one estimator update and accuracy against the number of nodes.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``estimator`` ("MLP"/"RBFNN"), ``nodes``, ``update_time_ns``,
        ``steady_std_e_p[0]``, ``steady_std_e_p[1]`` and optionally ``weights_time_ns`` (as
        made by :mod:`memsgyro_ctrl.study`).
    title : str, optional
        Title of the figure.
    ax : array of 3 matplotlib.axes.Axes, optional
        Draw on these (update time, accuracy drive, accuracy sense); default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (1, 3)
    """
    need = {"estimator", "nodes", "update_time_ns", "steady_std_e_p[0]", "steady_std_e_p[1]"}  # weights optional
    if not need <= set(table.columns):
        raise ValidationError("table", sorted(table.columns), f"a table with the columns {sorted(need)}")
    axes, _ = _axes_grid(ax, 1, 3, row_height=2.3)
    with _style():
        _estimator_cost(axes, table)
    return _finish(axes, title)


def _estimator_cost(axes, table):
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
        ax.legend(fontsize=6.5, loc="best")
    axes[0, 0].set_yscale("log")


# ----------------------------------------------------------------------------- the rate and the channels
RATE_LABEL = r"$\Omega_z$ (nondimensional; 0.1 = 100 rad/s)"
#: Colour and marker of each actuator channel in the channel figures.
CHANNEL_STYLE = {"none": ("0.2", "*"), "uniform": ("tab:purple", "v"), "LQ": (C_MAIN, "o"),
                 "hysteresis": ("tab:orange", "s"), "event": (C_FUNNEL, "D")}


def rate_readout(runs: dict, predicted: dict | None = None, t_from: float | None = None,
                 settled: float | None = None, title: str | None = None, *, ax=None):
    """The rate readout against the true rate: one panel per run.

    Parameters
    ----------
    runs : dict of str to SimulationResult
        Label -> a run with the readout (``Omega_z_hat``) and, for a time-varying rate, its ``Omega_z``
        signal (otherwise the configuration's constant rate is drawn).
    predicted : dict of str to array, optional
        Label -> a curve on the run's samples to draw beside them (e.g. the readout filter's
        response to the true rate).
    t_from : float, optional
        Draw from this time on (default: the whole run).
    settled : float, optional
        The vertical scale shows the curves from this time on (the readout's initial settling,
        orders of magnitude larger than the rate, then runs off the scale), marked by a dotted line.
    title : str, optional
    ax : array of len(runs) matplotlib.axes.Axes, optional

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (len(runs), 1)
    """
    if not runs:
        raise ValidationError("runs", runs, "a non-empty dict of label -> run")
    axes, _ = _axes_grid(ax, len(runs), 1, row_height=1.7)
    predicted = predicted or {}
    with _style():
        for k, (label, res) in enumerate(runs.items()):
            a = axes[k, 0]
            m = res.window(0.0 if t_from is None else t_from)
            true = res.signal("Omega_z") if res.has("Omega_z") else np.full(res.n, res.config.plant.Omega_z)
            curves = [true, res.signal("Omega_z_hat")]
            a.plot(res.t[m], true[m], color=C_REF, lw=1.2, ls="--", label=r"true $\Omega_z$")
            if label in predicted:
                curves.append(np.asarray(predicted[label]))
                a.plot(res.t[m], curves[-1][m], color=C_ALT, lw=1.1, ls=":",
                       label="readout filter's response to the true rate")
            a.plot(res.t[m], res.signal("Omega_z_hat")[m], color=C_MAIN, lw=0.9, label=r"readout $\hat\Omega_z$")
            if settled is not None:
                ms = res.window(settled)
                lo = min(float(c[ms].min()) for c in curves)
                hi = max(float(c[ms].max()) for c in curves)
                pad = 0.15 * max(hi - lo, 1e-6)
                a.set_ylim(lo - pad, hi + pad)
                a.axvline(settled, color="0.5", ls=":", lw=0.8)
            a.set_ylabel(r"$\Omega_z$, $\hat\Omega_z$")
            a.set_title(label)
            a.set_xlim(res.t[m][0], res.t[m][-1])
        axes[-1, 0].set_xlabel(TIME_LABEL)
        handles, names = [], []
        for a in axes.flat:  # the panel with the most curves has every legend entry
            h, n = a.get_legend_handles_labels()
            if len(n) > len(names):
                handles, names = h, n
        if settled is not None:
            from matplotlib.lines import Line2D

            handles = handles + [Line2D([], [], color="0.5", ls=":", lw=0.8)]
            names = names + [f"t = {settled:g} s: the vertical scale is set from here on"]
        _legend_below(axes, handles, names, ncols=2)
        axes.flat[0].figure.supylabel(RATE_LABEL, fontsize=7.5)
    return _finish(axes, title)


def scale_factor_fit(sf, title: str | None = None, ylabel: str = r"readout $\hat\Omega_z$ (nondimensional)", *,
                     ax=None):
    """A rate sweep: the outputs against the rates with the fitted line, and the residuals.

    Parameters
    ----------
    sf : memsgyro_ctrl.rate.ScaleFactor
        What ``mg.metrics.scale_factor`` or ``fit_scale_factor`` returns.
    title : str, optional
    ylabel : str
        What the outputs are.
    ax : array of 2 matplotlib.axes.Axes, optional
        Draw on these (the line, the residuals); default a new figure.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (1, 2)
    """
    axes, _ = _axes_grid(ax, 1, 2, row_height=2.4)
    r, y = np.asarray(sf.rates), np.asarray(sf.outputs)
    full = float(np.max(np.abs(sf.scale_factor * r)))
    with _style():
        a = axes[0, 0]
        grid = np.linspace(r.min(), r.max(), 50)
        a.plot(grid, sf.scale_factor * grid + sf.bias, color=C_ALT, lw=1.0,
               label=f"fit: {sf.scale_factor:.5f} rate {sf.bias:+.2e}")
        a.plot(r, y, "o", color=C_MAIN, ms=4, label="readout")
        a.set_xlabel(r"true $\Omega_z$ (nondimensional)")
        a.set_ylabel(ylabel)
        a.set_title("Scale factor")
        a.legend(loc="upper left")
        a = axes[0, 1]
        a.axhline(0.0, color="0.5", lw=0.7)
        a.plot(r, 1e6 * np.asarray(sf.residuals) / full, "o-", color=C_MAIN, ms=4,
               label=f"nonlinearity {1e6 * sf.nonlinearity:.0f} ppm")
        a.set_xlabel(r"true $\Omega_z$ (nondimensional)")
        a.set_ylabel("residual (ppm of full scale)")
        a.set_title("Distance from the line")
        a.legend(loc="best")
    return _finish(axes, title)


def allan(curves: dict, title: str | None = None, *, ax=None):
    """Allan deviations against the averaging time, on log-log axes.

    Parameters
    ----------
    curves : dict of str to memsgyro_ctrl.rate.AllanDeviation
        Label -> what ``mg.metrics.allan_deviation`` returns.
    title : str, optional
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    if not curves:
        raise ValidationError("curves", curves, "a non-empty dict of label -> AllanDeviation")
    axes, _ = _axes_grid(ax, 1, 1, row_height=2.6, width=4.2)
    a = axes[0, 0]
    colours = (C_MAIN, C_ALT, C_FUNNEL, "0.3")
    with _style():
        for k, (label, ad) in enumerate(curves.items()):
            c = colours[k % len(colours)]
            a.errorbar(ad.taus, ad.adev, yerr=ad.adev_error, color=c, marker="o", ms=3, lw=1.0, capsize=2,
                       label=label)
        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xlabel(r"averaging time $\tau$ (s)")
        a.set_ylabel(r"Allan deviation of $\hat\Omega_z$ (nondimensional rate)")
        a.set_title("Allan deviation of the readout")
        a.legend(loc="best")
    return _finish(axes, title)


def _front(x, y):
    """Indices of the points no other point beats in both x and y (both smaller is better), by x."""
    order = np.lexsort((y, x))
    out, best = [], np.inf
    for k in order:
        if y[k] < best:
            out.append(k)
            best = y[k]
    return np.array(out, dtype=int)


def channel_pareto(table, x=("tx_per_s", "bits_per_s"), y=("rate_error", "rms_e_p[0]", "rms_e_p[1]"),
                   title: str | None = None, *, ax=None):
    """The actuator channels' trade-off: what each sends against the errors it leaves.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per channel variant with the columns ``channel`` (``none``, ``uniform``, ``LQ``,
        ``hysteresis``, ``event``), ``value`` (its swept parameter), ``default`` (bool) and the
        columns named in ``x`` and ``y`` (as made by :mod:`memsgyro_ctrl.study.rate`).
    x, y : sequences of str
        The columns across (what is sent) and down (the errors); both on log axes.
    title : str, optional
    ax : array of len(y) x len(x) matplotlib.axes.Axes, optional

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (len(y), len(x))

    Notes
    -----
    Each panel draws every variant (the defaults with a black edge), the variants of one channel
    joined in the order of their parameter, and the Pareto front of the panel (the variants no other
    beats on both axes) as a grey staircase.
    """
    x, y = list(x), list(y)
    need = {"channel", "value", "default"} | set(x) | set(y)
    if not need <= set(table.columns):
        raise ValidationError("table", sorted(table.columns), f"a table with the columns {sorted(need)}")
    axes, _ = _axes_grid(ax, len(y), len(x), row_height=2.2)
    xlabels = {"tx_per_s": "transmissions per second (both axes)", "bits_per_s": "bits per second (both axes)"}
    ylabels = {"rate_error": "rate error (nondim.)", "rms_e_p[0]": r"RMS $e_{p1}$ (nondim.), drive",
               "rms_e_p[1]": r"RMS $e_{p2}$ (nondim.), sense"}
    with _style():
        for i, yc in enumerate(y):
            for j, xc in enumerate(x):
                a = axes[i, j]
                xv, yv = table[xc].to_numpy(float), table[yc].to_numpy(float)
                ok = np.isfinite(xv) & np.isfinite(yv) & (xv > 0) & (yv > 0)
                f = _front(xv[ok], yv[ok])
                if f.size:
                    fx, fy = xv[ok][f], yv[ok][f]
                    a.step(np.r_[fx, fx[-1] * 1.6], np.r_[fy, fy[-1]], where="post", color="0.6", lw=2.2, alpha=0.5,
                           label="Pareto front", zorder=1)
                for ch, g in table.groupby("channel", sort=False):
                    c, mk = CHANNEL_STYLE.get(ch, ("0.4", "x"))
                    g = g.sort_values("value")
                    a.plot(g[xc], g[yc], color=c, lw=0.8, alpha=0.7, zorder=2)
                    a.scatter(g[xc], g[yc], color=c, marker=mk, s=22, zorder=3, label=ch,
                              edgecolors=np.where(g["default"].to_numpy(bool), "black", "none"), linewidths=1.0)
                a.set_xscale("log")
                a.xaxis.set_minor_locator(matplotlib.ticker.LogLocator(subs=(2.0, 5.0)))
                a.xaxis.set_minor_formatter(matplotlib.ticker.LogFormatterSciNotation(labelOnlyBase=False,
                                                                                      minor_thresholds=(10, 10)))
                pos = yv[ok]
                if pos.size and pos.max() > 5 * pos.min():  # a decade or more: log; else a linear scale reads better
                    a.set_yscale("log")
                    a.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
                a.set_xlabel(xlabels.get(xc, xc))
                a.set_ylabel(ylabels.get(yc, yc))
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color="0.6", lw=2.2, alpha=0.5)]
        names = ["Pareto front"]
        for ch in table["channel"].drop_duplicates():
            c, mk = CHANNEL_STYLE.get(ch, ("0.4", "x"))
            handles.append(Line2D([], [], color=c, marker=mk, ls="-", lw=0.8, ms=5))
            names.append(ch)
        handles.append(Line2D([], [], color="none", marker="o", mfc="white", mec="black", ms=5))
        names.append("default (black edge)")
        _legend_below(axes, handles, names, ncols=4)
    return _finish(axes, title)


def channel_zoom(runs: dict, t0: float, window: float = 0.005, title: str | None = None, *, ax=None):
    """u and what each channel sends, held over each sample, over a short window: one column a channel.

    Parameters
    ----------
    runs : dict of str to SimulationResult
        Label -> a run of one channel.
    t0, window : float
        Start and length (s) of the window.
    title : str, optional
    ax : array of 2 x len(runs) matplotlib.axes.Axes, optional
        Rows: drive, sense.

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (2, len(runs))
    """
    if not runs:
        raise ValidationError("runs", runs, "a non-empty dict of label -> run")
    axes, _ = _axes_grid(ax, 2, len(runs), row_height=2.0, width=max(6.6, 2.4 * len(runs)))
    with _style():
        for j, (label, res) in enumerate(runs.items()):
            m = res.window(t0, t0 + window)
            for i in range(2):
                a = axes[i, j]
                n_changes = int((np.diff(res.u_q[m, i]) != 0).sum())
                a.plot(res.t[m], res.u[m, i], color=C_ALT, lw=0.9, label=f"$u_{i + 1}$")
                a.plot(res.t[m], res.u_q[m, i], color=C_MAIN, lw=1.0, drawstyle="steps-post",
                       label=f"$u_{{q{i + 1}}}$ ({n_changes} change{'' if n_changes == 1 else 's'})")
                seg = np.r_[res.u[m, i], res.u_q[m, i]]
                pad = 0.08 * max(float(seg.max() - seg.min()), 1e-9)
                a.set_ylim(float(seg.min()) - pad, float(seg.max()) + 3 * pad)
                a.set_title(f"{label}, {AXIS_NAMES[i]}")
                a.set_ylabel(f"$u_{i + 1}$, $u_{{q{i + 1}}}$")
                a.legend(loc="upper right", fontsize=6.5)
                a.set_xlim(t0, t0 + window)
            axes[1, j].set_xlabel(TIME_LABEL)
    return _finish(axes, title)
