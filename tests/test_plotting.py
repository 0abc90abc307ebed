"""The plot helpers: what they draw, that they draw it headless, and what they refuse."""

import numpy as np
import pandas as pd
import pytest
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


@pytest.mark.parametrize("fn", [plotting.tracking_errors, plotting.tracking, plotting.disturbance_estimate,
                                plotting.quantized_input])
def test_time_figures_are_labelled(run, fn):
    fig = fn(run)
    assert isinstance(fig, Figure)
    assert _bottom_labels(fig) == {"Time (s)"}
    for ax in fig.axes:
        assert ax.get_ylabel() and ax.get_title()
        assert ax.get_legend() is not None or len(ax.get_lines()) <= 1  # one curve: named by its y label


def test_funnel_is_drawn_at_its_bounds(run):
    _fig, axes = plotting.new_figure(1, 1)
    plotting.draw_funnel(axes[0, 0], run, 1)
    ys = [line.get_ydata() for line in axes[0, 0].get_lines()]
    lo, hi = run.eps_bounds
    assert np.allclose(ys[0], hi[:, 1]) and np.allclose(ys[1], lo[:, 1])
    fig3 = plotting.tracking_errors(run)
    left = fig3.axes[0]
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
    fig = plotting.quantized_input(run, t_zoom=0.05)
    zoom = fig.axes[1]
    labels = [line.get_label() for line in zoom.get_lines()]
    assert "LQ levels" in labels


def test_comparison_and_audit(run, baseline):
    fig = plotting.comparison({"proposed": run, "backstepping": baseline}, t_transient=0.05)
    assert len(fig.axes) == 4 and _bottom_labels(fig) == {"Time (s)"}
    stopped = mg.simulate(mg.presets.paper_as_printed(), T=0.1, dt=1e-4, mode="sampled", on_violation="stop")
    fig = plotting.funnel_audit({"printed": stopped, "runnable": run})
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("leaves at t = 0.0183 s (sense axis (2))" in s for s in labels) and any("stays inside" in s for s in labels)


def test_estimator_cost_figure():
    t = pd.DataFrame({"estimator": ["MLP", "RBFNN"] * 2, "nodes": [5, 5, 10, 10],
                      "update_time_ns": [30.0, 35.0, 55.0, 60.0], "steady_std_e_p[0]": [1e-3] * 4,
                      "steady_std_e_p[1]": [1e-4] * 4})
    fig = plotting.estimator_cost(t)
    assert len(fig.axes) == 3 and all(ax.get_xlabel() == "Number of nodes n" for ax in fig.axes)
    with pytest.raises(mg.ValidationError, match="table"):
        plotting.estimator_cost(t.drop(columns="update_time_ns"))


def test_save_figure_writes_png_and_svg(run, tmp_path):
    paths = plotting.save_figure(plotting.tracking(run), tmp_path / "fig")
    assert [p[-3:] for p in paths] == ["png", "svg"]
    for p in paths:
        assert (tmp_path / p).stat().st_size > 1000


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
