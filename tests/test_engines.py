"""The two engines hold each other: python-control's solver and the compiled fused loop.

MODEL.md, numerical character: the loop is stiff in its first tens of milliseconds, so the
engines are compared at a fine fixed step (1e-6) through the transient, or on a smooth
configuration (the loop started on its reference) at the study's step.
"""

import numpy as np
import pytest

import memsgyro_ctrl as mg


def test_engines_agree_without_quantizer_smooth(smooth):
    T = 0.2
    rc = mg.simulate(smooth, T=T, dt=1e-4, engine="control", quantizer=None, rtol=1e-10, atol=1e-12)
    rf = mg.simulate(smooth, T=T, dt=1e-4, engine="fast", mode="continuous", quantizer=None)
    assert rc.t.shape == rf.t.shape
    assert np.abs(rc.e_p - rf.e_p).max() < 1e-6
    assert np.abs(rc.F_hat - rf.F_hat).max() < 1e-4 * np.abs(rf.F_hat).max()
    assert np.abs(rc.est_state - rf.est_state).max() < 1e-6 * max(1.0, np.abs(rf.est_state).max())


def test_engines_agree_through_the_stiff_transient(paper):
    """The paper's loop with its initial transient (|u| ~ 1e4): adaptive solver vs RK4 at 1e-6."""
    T = 0.2
    rc = mg.simulate(paper, T=T, dt=1e-4, engine="control", quantizer=None, method="LSODA", rtol=1e-9, atol=1e-11)
    rf = mg.simulate(paper, T=T, dt=1e-6, engine="fast", mode="continuous", quantizer=None, stride=100)
    assert np.allclose(rc.t, rf.t)
    assert np.abs(rc.e_p - rf.e_p).max() < 1e-6
    assert np.abs(rc.u - rf.u).max() < 1e-4 * np.abs(rf.u).max()


def test_engines_agree_with_rbf_and_backstepping(smooth):
    T = 0.05
    for controller, estimator in (("ppc", "rbf"), ("backstepping", "mlp")):
        rc = mg.simulate(smooth, T=T, engine="control", controller=controller, estimator=estimator, quantizer=None,
                         rtol=1e-10, atol=1e-12)
        rf = mg.simulate(smooth, T=T, engine="fast", mode="continuous", controller=controller, estimator=estimator,
                         quantizer=None)
        assert np.abs(rc.e_p - rf.e_p).max() < 1e-6, (controller, estimator)
        inner = "abar" if controller == "ppc" else "alpha"  # the law's input from the filter, or its own alpha
        a, b = rc.signal(inner), rf.signal(inner)
        assert np.abs(a - b).max() < 1e-4 * max(1.0, np.abs(b).max())


@pytest.fixture(scope="module")
def quantized_runs(smooth):
    T = 0.1
    rc = mg.simulate(smooth, T=T, engine="control", quantizer="log", rtol=1e-6, atol=1e-8)
    return T, rc, {m: mg.simulate(smooth, T=T, engine="fast", mode=m, quantizer="log") for m in ("continuous", "sampled")}


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_engines_agree_with_quantizer_statistically(quantized_runs, mode):
    """With the LQ the trajectories switch at slightly different instants; the statistics agree."""
    T, rc, rf = quantized_runs
    rf = rf[mode]
    s_c = mg.metrics.steady_std(rc, t_from=T / 2)
    s_f = mg.metrics.steady_std(rf, t_from=T / 2)
    assert np.all(np.abs(s_f / s_c - 1) < 0.05), (s_c, s_f)
    tx_c, tx_f = mg.metrics.transmissions(rc), mg.metrics.transmissions(rf)
    assert np.all(np.abs(tx_f / tx_c - 1) < 0.05), (tx_c, tx_f)
    assert np.abs(rc.e_p - rf.e_p).max() < 1e-4


def test_fast_modes_converge_to_each_other(smooth):
    """Without a quantizer, sampled (ZOH) and continuous RK4 differ by O(dt), shrinking with dt."""
    d = []
    for dt in (1e-4, 1e-5):
        a = mg.simulate(smooth, T=0.05, dt=dt, mode="continuous", quantizer=None, stride=round(1e-4 / dt))
        b = mg.simulate(smooth, T=0.05, dt=dt, mode="sampled", quantizer=None, stride=round(1e-4 / dt))
        d.append(np.abs(a.e_p - b.e_p).max())
    assert d[1] < d[0] / 5


def test_rk4_converges_at_fourth_order(smooth):
    """Continuous mode, no quantizer, smooth start: error ratio ~16 per halving of dt."""
    ref = mg.simulate(smooth, T=0.02, dt=2.5e-6, mode="continuous", quantizer=None, stride=400)
    errs = []
    for dt, s in ((4e-5, 25), (2e-5, 50)):
        r = mg.simulate(smooth, T=0.02, dt=dt, mode="continuous", quantizer=None, stride=s)
        errs.append(np.abs(r.x_v - ref.x_v).max())
    assert 8 < errs[0] / errs[1] < 24
