"""Exact peak gains (L-infinity norm), mu for two scalar blocks, disk margins: closed forms and the library."""

import math

import control as ct
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import memsgyro_ctrl as mg
from memsgyro_ctrl.analysis import DEFAULT_OMEGA, disk_margin_mimo, disk_margin_siso, linf_norm, mu_diag2
from memsgyro_ctrl.analysis.norms import sigma_max


def _second_order(z, wn=1.0):
    return ct.tf(wn * wn, [1, 2 * z * wn, wn * wn])


@pytest.mark.parametrize("z", [0.6, 0.3, 0.1, 1e-2, 1e-3, 1e-5])
def test_second_order_peak_in_closed_form(z):
    # |G| peaks at w = wn sqrt(1 - 2 z^2) with 1/(2 z sqrt(1 - z^2)) for z < 1/sqrt(2)
    wn = 381.0
    g, w = linf_norm(_second_order(z, wn))
    assert g == pytest.approx(1 / (2 * z * math.sqrt(1 - z * z)), rel=3e-9)
    assert w == pytest.approx(wn * math.sqrt(1 - 2 * z * z), rel=1e-4)


def test_a_grid_steps_over_a_light_resonance_and_the_norm_does_not():
    # the gyroscope's case: a pole -1.16 +- 381j; the analysis' 1500-point log grid misses its peak
    z = 1.16 / 381.0
    G = _second_order(z, 381.0)
    grid = np.abs(G(1j * DEFAULT_OMEGA)).max()
    g, _ = linf_norm(G)
    assert grid < 0.8 * g
    assert g == pytest.approx(1 / (2 * z * math.sqrt(1 - z * z)), rel=3e-9)


def test_mimo_static_and_feedthrough_cases():
    # block diagonal: the larger of the two peaks
    G = ct.append(ct.ss(_second_order(0.05, 2.0)), ct.ss(3 * _second_order(0.2, 10.0)))
    g, w = linf_norm(G)
    assert g == pytest.approx(max(1 / (2 * 0.05 * math.sqrt(1 - 0.05**2)), 3 / (2 * 0.2 * math.sqrt(1 - 0.04))),
                              rel=3e-9)
    # a static gain: its largest singular value
    D = np.array([[1.0, 2.0], [0.0, 1.0]])
    assert linf_norm(ct.ss([], [], [], D))[0] == pytest.approx(np.linalg.svd(D, compute_uv=False)[0])
    # high-pass: the peak is the feedthrough, at infinite frequency
    g, w = linf_norm(ct.tf([2, 0], [1, 1]))
    assert g == pytest.approx(2.0, rel=3e-9) and w == math.inf
    # a pole on the imaginary axis: an infinite peak at its frequency
    assert linf_norm(ct.tf(1, [1, 0, 4])) == (math.inf, pytest.approx(2.0))
    with pytest.raises(mg.ValidationError, match="sys"):
        linf_norm(ct.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]]))


def _random_stable(rng, n):
    """A random stable 2x2 system of order n (its own generator: control.rss draws from numpy's global one)."""
    M = rng.normal(size=(n, n))
    A = M - (np.linalg.eigvals(M).real.max() + rng.uniform(0.05, 1.0)) * np.eye(n)
    return ct.ss(A, rng.normal(size=(n, 2)), rng.normal(size=(2, n)), rng.normal(size=(2, 2)))


def test_random_systems_against_a_dense_grid():
    rng = np.random.default_rng(7)
    w = np.concatenate([[0.0], np.logspace(-3, 3, 40001)])
    for _ in range(15):
        sys = _random_stable(rng, int(rng.integers(2, 9)))
        g, wp = linf_norm(sys)
        dense = sigma_max(sys.A, sys.B, sys.C, sys.D, w).max()
        assert dense <= g * (1 + 1e-8)  # nothing on the grid above the norm
        at = sigma_max(sys.A, sys.B, sys.C, sys.D, [wp])[0] if math.isfinite(wp) else np.linalg.norm(sys.D, 2)
        assert at == pytest.approx(g, rel=1e-12)  # and the norm is attained at the returned frequency


def test_against_slicot_where_slycot_is_installed():
    pytest.importorskip("slycot")
    rng = np.random.default_rng(3)
    for _ in range(20):
        sys = _random_stable(rng, int(rng.integers(1, 10)))
        assert linf_norm(sys)[0] == pytest.approx(ct.linfnorm(sys, tol=1e-12)[0], rel=1e-8)


def test_mu_of_two_scalar_blocks_against_a_scaling_search():
    rng = np.random.default_rng(11)
    M = rng.normal(size=(30, 2, 2)) + 1j * rng.normal(size=(30, 2, 2))
    mu = mu_diag2(M)
    for k in range(M.shape[0]):
        r = minimize_scalar(lambda lx, m=M[k]: np.linalg.norm(np.diag([np.exp(lx), 1]) @ m @ np.diag([np.exp(-lx), 1]), 2),
                            bounds=(-12, 12), method="bounded", options={"xatol": 1e-12})
        assert mu[k] == pytest.approx(r.fun, rel=1e-7)
        rho = np.abs(np.linalg.eigvals(M[k])).max()
        assert rho * (1 - 1e-12) <= mu[k] <= np.linalg.norm(M[k], 2) * (1 + 1e-12)
    assert mu_diag2(np.diag([0.3, -2j]))[()] == pytest.approx(2.0)
    with pytest.raises(mg.ValidationError, match="M"):
        mu_diag2(np.zeros((3, 3)))


def test_disk_margin_of_an_integrator_and_against_control_disk_margins():
    # L = k/s: S - 1/2 = (s - k)/(2 (s + k)) is all-pass of gain 1/2, so alpha = 2: any gain, 90 deg
    # a closed-loop pole on the imaginary axis (L = 1/(s^2 + 1)): no margin
    assert disk_margin_siso(ct.tf(1, [1, 0, 1])) == {"alpha": 0.0, "dgm_db": 0.0, "dpm_deg": 0.0,
                                                     "w": pytest.approx(math.sqrt(2))}
    d = disk_margin_siso(ct.tf(5, [1, 0]))
    assert d["alpha"] == pytest.approx(2.0, rel=1e-9) and d["dgm_db"] == math.inf and d["dpm_deg"] == 90.0
    L = ct.tf(2, [1, 3, 3, 1])
    d = disk_margin_siso(L)
    dm, dgm, dpm = ct.disk_margins(L, np.linspace(0.01, 5, 200001))
    assert d["alpha"] == pytest.approx(dm, rel=1e-7)
    assert d["dgm_db"] == pytest.approx(dgm, rel=1e-6) and d["dpm_deg"] == pytest.approx(dpm, rel=1e-6)


def test_multiloop_disk_margin_of_decoupled_and_coupled_loops():
    L1, L2 = ct.tf(2, [1, 3, 3, 1]), ct.tf(4, [1, 2, 0])
    dec = disk_margin_mimo(ct.append(ct.ss(L1), ct.ss(L2)), np.logspace(-2, 2, 3000))
    a1, a2 = disk_margin_siso(L1)["alpha"], disk_margin_siso(L2)["alpha"]
    assert dec["alpha"] == pytest.approx(min(a1, a2), rel=1e-6)  # decoupled: the worse loop
    # a coupled loop (the classical spinning-body example): loop at a time overstates the margin
    a = 10.0
    P = ct.ss([[0, a], [-a, 0]], np.eye(2), [[1, a], [-a, 1]], np.zeros((2, 2)))
    m = disk_margin_mimo(P, np.logspace(-2, 3, 4000))
    Pw = ct.feedback(P, np.diag([0.0, 1.0]))[0, 0]  # channel 1 with channel 2 closed
    assert m["alpha"] < 0.5 * disk_margin_siso(Pw)["alpha"]
    assert m["alpha_unstructured"] <= m["alpha"] * (1 + 1e-9)


@pytest.mark.parametrize("name", ["norms", "scan", "linearize", "describing", "floquet"])
def test_analysis_docstring_examples(name):
    import doctest
    import importlib

    mod = importlib.import_module(f"memsgyro_ctrl.analysis.{name}")
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0
