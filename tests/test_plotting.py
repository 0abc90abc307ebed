"""The plot helpers: what they draw, that they draw it headless, and what they refuse."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure

import memsgyro_ctrl as mg
from memsgyro_ctrl import plotting
from memsgyro_ctrl.kernels.quantizers import log_quantize


@pytest.fixture(scope="module")
def run():
    return mg.simulate(mg.presets.paper(), T=0.1, dt=1e-4, mode="sampled")


@pytest.fixture(scope="module")
def baseline():
    return mg.simulate(mg.presets.paper(), T=0.1, dt=1e-4, mode="sampled", controller="backstepping", quantizer=None)


def _bottom_labels(fig):
    return {ax.get_xlabel() for ax in fig.axes if ax.get_xlabel()}


def _fig(axes):
    return np.asarray(axes, dtype=object).flat[0].figure


TIME_HELPERS = [plotting.tracking_errors, plotting.tracking, plotting.disturbance_estimate, plotting.quantized_input]


@pytest.mark.parametrize("fn", TIME_HELPERS)
def test_time_figures_are_labelled(run, fn):
    axes = fn(run)
    assert isinstance(axes, np.ndarray) and all(isinstance(a, Axes) for a in axes.flat)
    fig = _fig(axes)
    assert isinstance(fig, Figure) and list(axes.flat) == fig.axes
    assert _bottom_labels(fig) == {"Time (s)"}
    for ax in fig.axes:
        assert ax.get_ylabel() and ax.get_title()
        assert ax.get_legend() is not None or len(ax.get_lines()) <= 1  # one curve: named by its y label


def test_funnel_is_drawn_at_its_bounds(run):
    _fig, axes = plotting.new_figure(1, 1)
    assert plotting.draw_funnel(axes[0, 0], run, 1) is axes[0, 0]
    ys = [line.get_ydata() for line in axes[0, 0].get_lines()]
    lo, hi = run.eps_bounds
    assert np.allclose(ys[0], hi[:, 1]) and np.allclose(ys[1], lo[:, 1])
    left = plotting.tracking_errors(run)[0, 0]
    assert any(np.allclose(line.get_ydata(), hi[:, 0]) for line in left.get_lines())
    assert any(np.allclose(line.get_ydata(), lo[:, 0]) for line in left.get_lines())


def test_quantizer_levels_are_the_quantizers_outputs():
    cfg = mg.presets.paper()
    q = cfg.quantizer
    lv = plotting.quantizer_levels(cfg, 0)
    assert lv.size == q.levels
    assert lv[0] == pytest.approx(q.u_min[0]) and lv[-1] == pytest.approx(q.top_level[0])
    assert np.allclose(lv[1:] / lv[:-1], 1 / q.level_ratio[0])
    for y in lv[::10]:
        assert log_quantize(y, q.u_min[0], q.level_ratio[0], float(q.levels)) == pytest.approx(y)


def test_quantized_input_shows_levels(run):
    zoom = plotting.quantized_input(run, t_zoom=0.05)[0, 1]
    labels = [line.get_label() for line in zoom.get_lines()]
    assert "LQ levels" in labels


def test_comparison_and_audit(run, baseline):
    fig = _fig(plotting.comparison({"proposed": run, "backstepping": baseline}, t_transient=0.05))
    assert len(fig.axes) == 4 and _bottom_labels(fig) == {"Time (s)"}
    stopped = mg.simulate(mg.presets.paper_as_printed(), T=0.1, dt=1e-4, mode="sampled", on_violation="stop")
    axes = plotting.funnel_audit({"printed": stopped, "runnable": run})
    assert axes.shape == (3, 1)
    labels = [t.get_text() for t in _fig(axes).legends[0].get_texts()]
    assert any("leaves at t = 0.0183 s (sense axis (2))" in s for s in labels) and any("stays inside" in s for s in labels)
    # the cross where the printed run leaves sits on the sense axis's panel, at the violation
    marks = [ln for ln in axes[1, 0].get_lines() if ln.get_marker() == "x"]
    assert len(marks) == 1 and marks[0].get_xdata()[0] == pytest.approx(stopped.violation["t"])
    assert not [ln for ln in axes[0, 0].get_lines() if ln.get_marker() == "x"]


def test_estimator_cost_figure():
    t = pd.DataFrame({"estimator": ["MLP", "RBFNN"] * 2, "nodes": [5, 5, 10, 10],
                      "update_time_ns": [30.0, 35.0, 55.0, 60.0], "steady_std_e_p[0]": [1e-3] * 4,
                      "steady_std_e_p[1]": [1e-4] * 4})
    axes = plotting.estimator_cost(t)
    fig = _fig(axes)
    assert axes.shape == (1, 3) and len(fig.axes) == 3 and all(ax.get_xlabel() == "Number of nodes n" for ax in fig.axes)
    with pytest.raises(mg.ValidationError, match="table"):
        plotting.estimator_cost(t.drop(columns="update_time_ns"))


def test_save_figure_writes_png_and_svg(run, tmp_path):
    axes = plotting.tracking(run)
    paths = plotting.save_figure(axes, tmp_path / "fig")  # what a helper returns, or its figure
    assert [p[-3:] for p in paths] == ["png", "svg"]
    for p in paths:
        assert (tmp_path / p).stat().st_size > 1000
    assert plotting.save_figure(_fig(axes), tmp_path / "again", formats=("png",)) == [f"{tmp_path / 'again'}.png"]
    with pytest.raises(mg.ValidationError, match="fig"):
        plotting.save_figure("not a figure", tmp_path / "x")


HELPER_GRIDS = [(plotting.tracking_errors, (2, 2)), (plotting.tracking, (2, 2)),
                (plotting.disturbance_estimate, (2, 1)), (plotting.quantized_input, (2, 2)),
                (lambda r, ax=None: plotting.comparison({"a": r}, t_transient=0.05, ax=ax), (2, 2)),
                (lambda r, ax=None: plotting.funnel_audit({"a": r}, ax=ax), (3, 1)),
                (lambda r, ax=None: plotting.result_view(r, ax=ax), (2, 2))]


@pytest.mark.parametrize(("fn", "shape"), HELPER_GRIDS)
def test_helpers_draw_on_the_axes_given_and_return_them(run, fn, shape):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    fig = Figure()
    given = fig.subplots(*shape, squeeze=False)
    out = fn(run, ax=given.ravel())  # a flat array is taken in row-major order
    assert out.shape == shape and all(a is b for a, b in zip(out.flat, given.flat))
    assert fig.axes == list(given.flat) and all(a.get_lines() for a in given.flat)
    # a new figure otherwise, of the same layout, not registered with pyplot outside a notebook
    new = fn(run)
    assert new.shape == shape and _fig(new) is not fig
    assert plt.get_fignums() == before
    with pytest.raises(mg.ValidationError, match="ax: must be None"):
        fn(run, ax=given.flat[0] if given.size > 1 else [given.flat[0]] * 2)


def test_an_interactive_pyplot_session_gets_pyplot_figures(run):
    import matplotlib
    import matplotlib.pyplot as plt

    was = matplotlib.is_interactive()
    try:
        matplotlib.interactive(True)
        axes = plotting.tracking(run)
        assert _fig(axes).number in plt.get_fignums()
    finally:
        matplotlib.interactive(was)
        plt.close("all")


def test_result_view_draws_errors_in_funnels_and_u_with_q(run):
    axes = plotting.result_view(run)
    assert axes.shape == (2, 2) and _bottom_labels(_fig(axes)) == {"Time (s)"}
    lo, hi = run.eps_bounds
    for i in range(2):
        ys = [ln.get_ydata() for ln in axes[0, i].get_lines()]
        assert any(np.array_equal(y, run.e_p[:, i]) for y in ys)
        assert any(np.allclose(y, hi[:, i]) for y in ys) and any(np.allclose(y, lo[:, i]) for y in ys)
        lines = {ln.get_label(): ln for ln in axes[1, i].get_lines()}
        assert np.array_equal(lines[f"$u_{i + 1}$"].get_ydata(), run.u[:, i])
        q = lines[f"$Q(u_{i + 1})$"]
        assert np.array_equal(q.get_ydata(), run.u_q[:, i]) and q.get_drawstyle() == "steps-post"
        assert axes[1, i].get_yscale() == "symlog"
    assert [a.get_title() for a in axes[0]] == ["Drive axis (1)", "Sense axis (2)"]


def test_result_view_signals_and_the_plot_method(run):
    axes = run.plot(signals=["zeta", "F"])
    assert axes.shape == (2, 2)
    f = run.config.funnel
    ys = [ln.get_ydata() for ln in axes[0, 1].get_lines()]
    assert any(np.allclose(y, f.eps_up[1]) for y in ys) and any(np.allclose(y, -f.eps_lo[1]) for y in ys)
    assert any(np.array_equal(y, run.F_hat[:, 0]) for y in (ln.get_ydata() for ln in axes[1, 0].get_lines()))
    assert run.plot("x_v").shape == (1, 2)
    with pytest.raises(mg.ValidationError, match="signals"):
        run.plot(signals=["e_q"])
    with pytest.raises(mg.ValidationError, match="signals"):
        run.plot(signals=[])


def test_bad_arguments_are_refused(run):
    with pytest.raises(mg.ValidationError, match="axis"):
        plotting.quantizer_levels(mg.presets.paper(), 2)
    with pytest.raises(mg.ValidationError, match="runs"):
        plotting.comparison({})
    with pytest.raises(mg.ValidationError, match="runs"):
        plotting.funnel_audit({})


@pytest.mark.parametrize("name", ["memsgyro_ctrl.plotting", "memsgyro_ctrl.study", "memsgyro_ctrl.study.timing"])
def test_docstring_examples(name):
    import doctest
    import importlib

    res = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0 and res.attempted > 0
