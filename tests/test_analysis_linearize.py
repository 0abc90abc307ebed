"""Frozen-time linearisation against a finite-difference Jacobian, loop margins against closed forms."""

import math

import control as ct
import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.analysis import (
    build_open_loop,
    frozen_linearization,
    loop_at_a_time,
    loop_margins,
    state_vector,
)


@pytest.fixture(scope="module")
def fl(paper):
    # two points after the funnel's transient; the orbit from a coarse (1e-4) run keeps the test short
    return frozen_linearization(paper, times=[0.6, 0.95], dt=1e-4)


def _central_jacobian(sys, t, x, h=1e-7):
    """Central differences of the InterconnectedSystem's right-hand side (written here)."""
    n = x.size
    J = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h * max(1.0, abs(x[j]))
        J[:, j] = (sys._rhs(t, x + e, np.zeros(0)) - sys._rhs(t, x - e, np.zeros(0))) / (2 * e[j])
    return J


def test_frozen_A_matches_finite_difference_jacobian(fl, paper):
    sys = mg.build_closed_loop(paper, quantizer=None)
    assert fl.state_labels == list(sys.state_labels)
    for k, t in enumerate(fl.times):
        J = _central_jacobian(sys, float(t), fl.states[k])
        A = fl.closed[k].A
        # forward (python-control, 1e-8) vs central differences: the loop is sharply curved
        # in the law's boundary layer, so the agreement is to ~1e-4 of the largest entry
        assert np.abs(A - J).max() < 3e-4 * np.abs(J).max()
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(np.linalg.eigvals(J)),
                                   rtol=1e-3, atol=1e-2)


def test_open_loop_closed_by_unity_is_the_closed_loop(fl, paper):
    # the loop broken at u_q and closed by u_q = u against control.linearize of the whole closed loop
    sys = mg.build_closed_loop(paper, quantizer=None)
    for k in range(len(fl.times)):
        G = fl.G[k]
        assert G.input_labels == ["u_q[0]", "u_q[1]"] and G.output_labels == ["u[0]", "u[1]"]
        Acl = G.A + G.B @ np.linalg.solve(np.eye(2) - G.D, G.C)
        np.testing.assert_allclose(fl.closed[k].A, Acl, rtol=0, atol=1e-12 * np.abs(Acl).max())
        A_direct = ct.linearize(sys, fl.states[k], [], t=float(fl.times[k]), eps=1e-8).A
        np.testing.assert_allclose(Acl, A_direct, rtol=0, atol=1e-6 * np.abs(Acl).max())
        assert fl.margins[k]["nominal_stable"] == bool(np.linalg.eigvals(Acl).real.max() < 0)


def test_operating_points_are_the_simulated_states(fl, paper):
    res = mg.simulate(paper, T=1.0, dt=1e-4, mode="continuous", quantizer=None)
    sys = mg.build_closed_loop(paper, quantizer=None)
    k = round(0.6 / 1e-4)
    np.testing.assert_allclose(fl.states[0], state_vector(res, k, sys.state_labels), rtol=1e-12)
    assert np.allclose(fl.sector, [[1 - 0.1 / 1.9, 1 + 0.1 / 1.9]] * 2)


def test_loop_at_a_time_with_the_other_loop_closed(fl):
    G = fl.G[0]
    w = np.array([3.0, 100.0, 700.0])
    R = G(1j * w)
    for i in range(2):
        j = 1 - i
        expected = -(R[i, i] + R[i, j] * R[j, i] / (1 - R[j, j]))  # the other channel closed by hand
        np.testing.assert_allclose(loop_at_a_time(G, i)(1j * w), expected, rtol=1e-7)


def test_margins_of_a_known_loop():
    # L = 2/(s+1)^3 on each channel, decoupled: GM = 8/2 = 4 at w = sqrt(3);
    # |L| = 1 at w = sqrt(2^(2/3) - 1), PM = 180 - 3 atan(w) deg
    L0 = ct.tf(2, [1, 3, 3, 1])
    G = -ct.ss(ct.append(ct.ss(L0), ct.ss(L0)))
    G = ct.ss(G.A, G.B, G.C, G.D, inputs=["u_q[0]", "u_q[1]"], outputs=["u[0]", "u[1]"])
    omega = np.logspace(-2, 2, 4000)
    m = loop_margins(G, [0.05, 0.05], omega)
    wc = math.sqrt(2 ** (2 / 3) - 1)
    for a in m["axes"]:
        assert a["gm"] == pytest.approx(4.0, rel=1e-3)
        assert a["wpc"] == pytest.approx(math.sqrt(3), rel=1e-3)
        assert a["pm_deg"] == pytest.approx(180 - 3 * math.degrees(math.atan(wc)), abs=0.05)
        assert a["wgc"] == pytest.approx(wc, rel=1e-3)
    # the peaks are exact norms: equal to a dense grid's (2e6 points about them), above the coarse grid's
    Lw = 2 / (1j * omega + 1) ** 3
    wd = np.linspace(0.2, 2.0, 2_000_001)
    Ld = 2 / (1j * wd + 1) ** 3
    assert m["S_peak"] == pytest.approx(np.max(np.abs(1 / (1 + Ld))), rel=3e-9)
    assert m["T_peak"] == pytest.approx(np.max(np.abs(Ld / (1 + Ld))), rel=3e-9)
    assert m["S_peak"] >= np.max(np.abs(1 / (1 + Lw))) and m["T_peak"] >= np.max(np.abs(Lw / (1 + Lw)))
    for a in m["axes"]:  # decoupled: the loop-at-a-time sensitivity is the MIMO one
        assert 1 / a["sm"] == pytest.approx(m["S_peak"], rel=3e-9)
    assert m["nominal_stable"] and m["circle_ok"]
    assert m["circle_margin"] == pytest.approx(1 / (0.05 * m["T_peak"]))


def test_gyroscope_loop_margins_are_finite_and_reported(fl):
    rows = fl.table()
    for r in rows:
        assert r["nominal_stable"]
        assert 0 < r["pm1_deg"] < 90 and 0 < r["pm2_deg"] < 90
        assert np.isfinite(r["S_peak_db"]) and r["S_peak_db"] > 0
        assert r["circle_ok"] == (r["circle_margin"] > 1)


def test_open_loop_structure_and_validation(paper):
    ol = build_open_loop(paper, estimator="rbf")
    cl = mg.build_closed_loop(paper, estimator="rbf", quantizer=None)
    assert list(ol.state_labels) == list(cl.state_labels)
    with pytest.raises(mg.ValidationError, match="controller"):
        build_open_loop(paper, controller="pid")
    with pytest.raises(mg.ValidationError, match="times"):
        frozen_linearization(paper, times=[-1.0])
    with pytest.raises(mg.ValidationError, match="eta"):
        loop_margins(ct.ss(np.zeros((1, 1)), np.zeros((1, 2)), np.zeros((2, 1)), np.zeros((2, 2))), [2.0, 0.1])


def test_closing_through_quantizer_gains(fl):
    for k in range(len(fl.times)):
        np.testing.assert_allclose(fl.closed_at_gain(k, 1.0).A, fl.closed[k].A, rtol=0,
                                   atol=1e-6 * np.abs(fl.closed[k].A).max())
    # the circle criterion is sufficient: where it holds, every constant gain of the sector is stabilising
    for k, row in enumerate(fl.table()):
        if row["circle_ok"]:
            assert row["corners_stable"]
            for g in ([1 - fl.eta[0], 1 + fl.eta[1]], 1.0, 1 + fl.eta[0]):
                assert np.linalg.eigvals(fl.closed_at_gain(k, g).A).real.max() < 0
    with pytest.raises(mg.ValidationError, match="gain"):
        fl.closed_at_gain(0, [np.nan, 1.0])


def test_exact_peaks_and_disk_margins_on_the_gyroscope_loop(fl):
    for k, r in enumerate(fl.table()):
        m = fl.margins[k]
        # the exact norms bound the grid from above and are attained at their frequency
        assert m["S_peak"] >= m["sigma_S"].max() and m["T_peak"] >= m["sigma_T"].max()
        S = ct.feedback(ct.ss([], [], [], np.eye(2)), fl.L(k))
        sv = np.linalg.svd(S(1j * m["w_S_peak"]), compute_uv=False)[0]
        assert sv == pytest.approx(m["S_peak"], rel=1e-9)
        assert r["circle_margin"] == pytest.approx(1 / (fl.eta.max() * m["T_peak"]))
        # both loops at once can tolerate no more than either loop alone, and at least the unstructured bound
        assert r["dm"] <= min(r["dm1"], r["dm2"]) * (1 + 1e-9)
        assert r["dm"] >= m["disk"]["alpha_unstructured"] * (1 - 1e-9)
        assert r["dpm_deg"] == pytest.approx(math.degrees(2 * math.atan(r["dm"] / 2)))
