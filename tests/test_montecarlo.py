"""Monte Carlo: reproducible from the seed, perturbations as specified, summary and share."""

import doctest
import sys

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl import batch
from memsgyro_ctrl.batch import METRIC_COLUMNS
from memsgyro_ctrl.cli import main
from memsgyro_ctrl.sweeps.montecarlo import DRAW_COLUMNS, sample_configs

T, T_FROM = 0.05, 0.025
UNC = {"K": 0.05, "D": 0.2, "Omega_z": 0.2, "disturbance": 0.3}


@pytest.fixture(scope="module")
def mc(paper):
    return mg.monte_carlo(paper, UNC, n=12, seed=7, T=T, t_from=T_FROM, chunk_size=5)


def test_runs_are_reproducible_from_the_seed(paper, mc):
    again = mg.monte_carlo(paper, UNC, n=12, seed=7, T=T, t_from=T_FROM, chunk_size=12)
    assert again.runs.equals(mc.runs)  # also independent of how the runs are chunked
    other = mg.monte_carlo(paper, UNC, n=12, seed=8, T=T, t_from=T_FROM)
    assert not np.allclose(other.runs["K11"], mc.runs["K11"])


def test_an_error_in_a_chunks_run_reaches_the_caller(paper, monkeypatch):
    """A chunk runs in a thread while the next is packed: an error in its run is raised by
    monte_carlo, not lost in the thread, and no chunk after it is tabulated."""
    calls = []
    real = batch._MetricsJob.run

    def run(self):
        calls.append(self.P.shape[0])
        if len(calls) == 3:  # the nominal run, the first chunk, then this one
            raise RuntimeError("the second chunk's compiled run failed")
        real(self)

    monkeypatch.setattr(batch._MetricsJob, "run", run)
    with pytest.raises(RuntimeError, match="second chunk"):
        mg.monte_carlo(paper, UNC, n=12, seed=7, T=T, t_from=T_FROM, chunk_size=4)
    assert calls == [1, 4, 4]  # the nominal run, the first chunk, the second; the third was packed, never run


def test_the_table_has_the_draws_and_the_metrics(mc):
    assert list(mc.runs.columns) == [c for c, _ in DRAW_COLUMNS] + list(METRIC_COLUMNS)
    assert len(mc.runs) == 12 and mc.runs.index.name == "run"
    assert set(mc.runs["status"]) <= {"ok", "funnel", "nonfinite", "diverged"}
    assert mc.in_funnel_share == pytest.approx((mc.runs["status"] == "ok").mean())
    assert 0.0 <= mc.in_funnel_share <= 1.0
    s = mc.summary
    assert {"count", "mean", "std", "min", "5%", "50%", "95%", "max"} <= set(s.index)
    assert s.loc["mean", "transmissions[0]"] == pytest.approx(mc.runs["transmissions[0]"].mean())
    assert mc.nominal["status"] == "ok"


def test_perturbations_stay_in_their_bounds_and_keep_k_symmetric(paper):
    cfgs, vals = sample_configs(paper, UNC, 200, seed=3)
    K0, D0 = np.asarray(paper.plant.K), np.asarray(paper.plant.D)
    for name, nom, r in (("K11", K0[0, 0], UNC["K"]), ("K12", K0[0, 1], UNC["K"]), ("D22", D0[1, 1], UNC["D"]),
                         ("Omega_z", paper.plant.Omega_z, UNC["Omega_z"]),
                         ("dist_sin_amp[1]", paper.disturbance.sin_amp[1], UNC["disturbance"])):
        ratio = vals[name] / nom
        assert ratio.min() >= 1 - r and ratio.max() <= 1 + r
        assert ratio.max() - ratio.min() > r  # the draws spread over the interval
    for c in cfgs[:20]:
        K = np.asarray(c.plant.K)
        assert K[0, 1] == K[1, 0]
    assert cfgs[5].plant.K[0][0] == vals["K11"][5]


def test_groups_without_uncertainty_stay_nominal_and_draws_do_not_shift(paper):
    _, only_k = sample_configs(paper, {"K": 0.1}, 50, seed=1)
    _, k_and_d = sample_configs(paper, {"K": 0.1, "D": 0.1}, 50, seed=1)
    np.testing.assert_array_equal(only_k["K11"], k_and_d["K11"])  # adding D does not change K's draws
    assert np.all(only_k["D11"] == np.asarray(paper.plant.D)[0, 0])
    assert np.all(only_k["Omega_z"] == paper.plant.Omega_z)


def test_zero_uncertainty_reproduces_the_nominal_run(paper):
    mc0 = mg.monte_carlo(paper, {"K": 0.0}, n=3, seed=0, T=T, t_from=T_FROM)
    for col in ("transmissions[0]", "steady_std[1]", "funnel_margin[0]"):
        assert (mc0.runs[col] == mc0.nominal[col]).all()


def test_normal_distribution(paper):
    mcn = mg.monte_carlo(paper, {"Omega_z": 0.1}, n=4, seed=2, T=T, t_from=T_FROM, distribution="normal")
    assert len(mcn.runs) == 4 and mcn.distribution == "normal"


@pytest.mark.parametrize("kw, match", [
    ({"uncertainty": {"mass": 0.1}}, "uncertainty"),
    ({"uncertainty": {"K": 1.5}}, r"uncertainty\['K'\]"),
    ({"uncertainty": {"K": -0.1}}, r"uncertainty\['K'\]"),
    ({"uncertainty": {}}, "uncertainty"),
    ({"uncertainty": {"K": 0.3}, "distribution": "normal"}, "normal"),
    ({"n": 0}, "n"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"), ({"distribution": "cauchy"}, "distribution"),
])
def test_bad_arguments(paper, kw, match):
    args = {"uncertainty": UNC, "n": 2, "seed": 0, **kw}
    with pytest.raises(mg.ValidationError, match=match):
        mg.monte_carlo(paper, T=T, **args)


def test_docstring_example():
    mod = sys.modules["memsgyro_ctrl.sweeps.montecarlo"]
    assert doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE).failed == 0


def test_montecarlo_command(tmp_path, capsys):
    out = tmp_path / "mc"
    argv = ["montecarlo", "--out", str(out), "--T", "0.05", "--n", "6", "--seed", "4", "--K", "0.05", "--no-progress"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    for name in ("runs.csv", "summary.csv", "summary.md", "montecarlo.png", "montecarlo.json"):
        assert (out / name).exists() and str(out / name) in printed
    assert "inside the funnel" in (out / "summary.md").read_text()
    before = (out / "runs.csv").read_text()
    assert main(argv) == 2  # refuses the non-empty DIR
    assert (out / "runs.csv").read_text() == before
    assert main([*argv, "--force"]) == 0
    assert (out / "runs.csv").read_text() == before  # same seed, same runs


def test_montecarlo_columns_count_axes_from_zero_and_html(mc):
    assert "dist_sin_amp[1]" in mc.runs and "steady_std[1]" in mc.runs
    assert not [c for c in mc.runs.columns if c.endswith(("_1", "_2"))]
    assert list(mc.summary.columns) == [c for c in mc.runs.columns if c.endswith(("[0]", "[1]"))
                                        and not c.startswith("dist_")]
    html = mc._repr_html_()
    med = mc.runs["steady_std[1]"].median()
    assert f"{med:.4g}" in html and "[1] sense" in html and f"{mc.n}, {mc.seed}" in html
