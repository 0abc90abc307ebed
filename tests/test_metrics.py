"""Metrics against hand-computed values on a synthetic run."""

import math

import numpy as np
import pytest

import memsgyro_ctrl as mg


def _result(paper, t, e_p, u_q, rho=None):
    n = t.size
    z = np.zeros((n, 2))
    rho = np.full((n, 2), 0.5) if rho is None else rho
    return mg.SimulationResult.from_signals(
        t, {"x_p": e_p.copy(), "x_v": z, "x_pd": z, "e_p": e_p, "u": u_q.copy(), "u_q": u_q, "rho": rho,
            "zeta": e_p / rho}, config=paper, controller="ppc")


@pytest.fixture
def synthetic(paper):
    t = np.arange(11) * 0.1
    e_p = np.stack([np.array([-0.4, -0.2, 0.1, 0.05, -0.02, 0.01, 0.0, 0.01, -0.01, 0.0, 0.01]),
                    np.array([0.3, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.0, 0.0, 0.0, 0.0])], axis=1)
    u_q = np.stack([np.array([1, 1, 2, 2, 2, 3, 3, 3, 3, 1, 9.0]), np.zeros(11)], axis=1)
    return _result(paper, t, e_p, u_q)


def test_transmissions_count_changes_first_included_last_record_excluded(synthetic):
    # axis 1 held values 1 1 2 2 2 3 3 3 3 1 (the record at T, 9, drives nothing): 4 sends
    assert list(mg.metrics.transmissions(synthetic)) == [4, 1]
    assert list(mg.metrics.distinct_levels(synthetic)) == [4, 1]
    assert list(mg.metrics.bits_per_sample(synthetic)) == [2, 1]


def test_transmission_rate_by_hand(synthetic):
    # dt 0.1; held values 1 1 2 2 2 3 3 3 3 1 at t_k = 0 .. 0.9
    assert synthetic.dt == pytest.approx(0.1)
    np.testing.assert_allclose(mg.metrics.transmission_rate(synthetic), [4 / 1.0, 1 / 1.0])
    # t_k in [0.3, 0.8): 2 2 3 3 3; the first continues the 2 before it: one send in 0.5 s
    np.testing.assert_allclose(mg.metrics.transmission_rate(synthetic, 0.3, 0.8), [2.0, 0.0])
    # t_k >= 0.5: 3 3 3 3 1, the first differs from the 2 before it: two sends in 0.5 s
    np.testing.assert_allclose(mg.metrics.transmission_rate(synthetic, 0.5), [4.0, 0.0])
    with pytest.raises(mg.ValidationError, match="t_from"):
        mg.metrics.transmission_rate(synthetic, 2.0)


def test_transmissions_of_the_study_without_quantizer(paper):
    r = mg.simulate(paper, T=1.0, dt=1e-4, mode="sampled", quantizer=None)
    assert list(mg.metrics.transmissions(r)) == [10000, 10000]  # Table 2, "without LQ"
    np.testing.assert_allclose(mg.metrics.transmission_rate(r, 0.5), [1e4, 1e4])  # every sample, 1/dt


def test_steady_statistics(synthetic):
    w = synthetic.e_p[5:]
    assert np.allclose(mg.metrics.steady_std(synthetic, t_from=0.5), w.std(axis=0))
    assert np.allclose(mg.metrics.steady_max(synthetic, t_from=0.5), [0.01, 0.01])
    assert np.allclose(mg.metrics.peak_error(synthetic), [0.4, 0.3])


def test_funnel_margin(synthetic, paper):
    # zeta = e_p/0.5; axis 1 (eps 1, 1): min(1 - zeta, zeta + 1) = 1 - 0.8 = 0.2 at t = 0
    # axis 2 (eps 0.9, 0.9): zeta max 0.6 -> 0.3
    assert np.allclose(mg.metrics.funnel_margin(synthetic), [0.2, 0.3])


def test_overshoot_and_settling(synthetic):
    # axis 1 starts negative and crosses to +0.1; axis 2 never crosses
    assert np.allclose(mg.metrics.overshoot(synthetic), [0.1, 0.0])
    # band rho_inf = (0.15, 0.1): axis 1 last outside at t = 0.1 (|-0.2|) -> settles at 0.2;
    # axis 2 last outside at t = 0.1 (0.2 > 0.1) -> 0.2
    assert np.allclose(mg.metrics.settling_time(synthetic), [0.2, 0.2])
    assert np.allclose(mg.metrics.settling_time(synthetic, band=0.03), [0.4, 0.4])  # last outside: 0.05 at t = 0.3
    assert mg.metrics.settling_time(synthetic, band=0.001)[0] == math.inf


def test_window_outside_the_run(synthetic):
    with pytest.raises(mg.ValidationError, match="t_from"):
        mg.metrics.steady_std(synthetic, t_from=5.0)
    with pytest.raises(mg.ValidationError, match="signal"):
        mg.metrics.transmissions(synthetic, signal="nope")


def test_summary_keys(synthetic):
    s = mg.metrics.summary(synthetic, t_from=0.5)
    assert set(s) == {"transmissions", "bits_per_sample", "steady_std", "steady_max", "funnel_margin", "peak_error",
                      "overshoot", "settling_time"}
    assert all(np.asarray(v).shape == (2,) for v in s.values())
