"""What a notebook shows: short reprs and compact HTML tables grouped by block."""

import html as _html
import re

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.params import FLAT_NAMES


def _rows(html):
    """The table's rows as lists of cell texts."""
    return [[_html.unescape(re.sub("<[^>]+>", "", c)) for c in re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", r)]
            for r in re.findall(r"<tr>(.*?)</tr>", html)]


def test_config_repr_is_short_and_names_the_structure(paper, printed):
    text = repr(paper)
    assert len(text) < 160 and "'paper'" in text and "N = 95 levels" in text and "n = 10 nodes" in text
    assert "N = 91 levels" in repr(printed)
    assert str(paper).count("\n") == len(FLAT_NAMES) - 1  # the full listing stays in str()


def test_config_html_lists_every_parameter_once_grouped_by_block(paper):
    rows = _rows(paper._repr_html_())
    assert rows[0] == ["", "[0] drive", "[1] sense"]
    names = [r[0] for r in rows if len(r) > 1]
    assert sorted(n for n in names if n in FLAT_NAMES) == sorted(FLAT_NAMES)
    blocks = [r[0].split(":")[0] for r in rows[1:] if len(r) == 1]
    assert blocks == ["plant", "disturbance", "reference", "funnel", "dsc", "estimator", "law", "quantizer", "rate",
                      "sensor", "readout"]
    by_name = {r[0]: r[1:] for r in rows if len(r) > 1}
    assert by_name["k2"] == ["80", "150"] and by_name["rho_inf"] == ["0.15", "0.1"]  # pairs: drive, sense
    assert by_name["levels"] == ["95"]
    # each parameter sits under its own block
    block = None
    for r in rows[1:]:
        if len(r) == 1:
            block = r[0].split(":")[0]
        elif r[0] in FLAT_NAMES:
            assert FLAT_NAMES[r[0]][0] == block, r[0]


def test_result_html_shows_the_run_and_its_figures_of_merit(paper, printed):
    res = mg.simulate(paper, T=0.1, dt=1e-4, mode="sampled")
    rows = {r[0]: r[1:] for r in _rows(res._repr_html_()) if len(r) > 1}
    tr = mg.metrics.transmissions(res)
    assert rows["transmissions"] == [f"{tr[0]:,}", f"{tr[1]:,}"]
    std = mg.metrics.steady_std(res, 0.05)
    assert rows["steady std e_p, t >= 0.05 s"] == [f"{std[0]:.4g}", f"{std[1]:.4g}"]
    assert rows["samples"] == ["1,001"] and rows["status"] == ["complete"]
    stopped = mg.simulate(printed, T=0.1, dt=1e-4, mode="sampled", on_violation="stop")
    rows = {r[0]: r[1:] for r in _rows(stopped._repr_html_()) if len(r) > 1}
    assert rows["status"] == [f"left the funnel at t = {stopped.violation['t']:.4g} s on axis 1 (sense)"]
    assert not [k for k in rows if k.startswith("steady")]  # a stopped run has no steady state
    assert float(rows["funnel margin"][1]) < 0


def test_html_escapes_names(paper):
    assert "&lt;b&gt;" in paper.replace(name="<b>")._repr_html_()


@pytest.mark.parametrize("obj", ["cfg", "res"])
def test_repr_html_is_a_single_table(paper, obj):
    x = paper if obj == "cfg" else mg.simulate(paper, T=0.02, dt=1e-4, mode="sampled")
    html = x._repr_html_()
    assert html.count("<table") == 1 and html.count("</table>") == 1
    assert np.all([len(r) in (1, 2, 3) for r in _rows(html)])
