"""The paper's errata, checked with the project's own code (docs/paper_errata.md)."""

import numpy as np
import pytest

import memsgyro_ctrl as mg

MODES = ("continuous", "sampled")


@pytest.mark.parametrize("mode", MODES)
def test_E5_table1_as_printed_leaves_the_funnel_early(printed, mode):
    with pytest.raises(mg.FunnelViolation) as info:
        mg.simulate(printed, T=1.0, dt=1e-4, mode=mode)
    e = info.value
    assert e.axis == 1  # the sense axis
    assert 0.015 < e.t < 0.02  # t = 0.0183 s
    assert e.zeta < -0.9  # through its lower bound -eps_lo = -0.9


@pytest.mark.parametrize("mode", MODES)
def test_E5_runnable_preset_stays_inside_the_funnel_for_the_whole_study(paper, mode):
    r = mg.simulate(paper, T=1.0, dt=1e-4, mode=mode)
    assert r.completed and r.t[-1] == pytest.approx(1.0)
    margin = mg.metrics.funnel_margin(r)
    assert np.all(margin > 0.1)  # at least 10 % of rho from either bound, at every sample


def _violates(cfg, mode):
    return mg.simulate(cfg, T=1.0, mode=mode, on_violation="stop").violation


@pytest.mark.parametrize("mode", MODES)
def test_E5_tau_is_the_cause_not_the_quantizer(printed, mode):
    """tau = 0.05 fails even with an unbounded quantizer; tau = 0.005 with N = 91 also fails (later)."""
    v = _violates(printed.replace(levels=None), mode)
    assert v is not None and v["axis"] == 1 and v["t"] < 0.02
    v = _violates(printed.replace(tau=0.005), mode)
    assert v is not None and 0.05 < v["t"] < 0.07  # the saturated top level 6.6e3 is too low


@pytest.mark.parametrize("mode", MODES)
def test_E5_what_holds(printed, mode):
    """The hypothesis holds (tau = 0.005, N >= 95); N = 93 is already enough at tau = 0.005, and
    tau = 0.002 alone (N = 91 as printed) also keeps the loop in its funnel."""
    for change in ({"tau": 0.005, "levels": 93}, {"tau": 0.005, "levels": 95}, {"tau": 0.002}):
        assert _violates(printed.replace(**change), mode) is None, change


def test_E1_printed_k_y2_changes_little(paper):
    """With (58)'s misprinted k_y^2 = 355.3 instead of 532.9 the loop still works: the estimator absorbs it."""
    K = np.asarray(paper.plant.K).copy()
    K[1, 1] = 355.3
    a = mg.simulate(paper, mode="sampled")
    b = mg.simulate(paper.replace(K=K), mode="sampled")
    assert b.completed
    assert np.allclose(mg.metrics.steady_std(a), mg.metrics.steady_std(b), rtol=0.05)


def test_E2_gain_as_printed_is_ten_times_more_aggressive(paper):
    """Dividing (45) by 1 - delta = 0.1 instead of 1 - eta = 0.947 scales u by 9.47."""
    a = mg.simulate(paper, T=0.001, quantizer=None)
    b = mg.simulate(paper.replace(gain_mode="as_printed"), T=0.001, quantizer=None)
    assert b.u[0, 0] / a.u[0, 0] == pytest.approx((1 - paper.quantizer.eta[0]) / 0.1, rel=1e-12)
