"""Monodromy and Floquet multipliers against systems with a known answer, and the gyroscope's orbit."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import memsgyro_ctrl as mg
from memsgyro_ctrl.analysis import (
    floquet,
    monodromy,
    orbit_floquet,
    orbit_jacobian,
    periodic_orbit,
    qr_exponents,
    step_propagators,
)

A_LTI = np.array([[-0.5, 2.0, 0.0], [-2.0, -0.5, 1.0], [0.0, 0.0, -3.0]])  # eigenvalues -0.5 +- 2j, -3


@pytest.mark.parametrize("method,kw", [("solve_ivp", {"rtol": 1e-11, "atol": 1e-14}), ("magnus", {"n_steps": 5})])
def test_lti_multipliers_are_exp_lambda_T(method, kw):
    T = 1.7
    M = monodromy(lambda t: A_LTI, T, 3, method=method, **kw)
    np.testing.assert_allclose(M, expm(A_LTI * T), rtol=0, atol=1e-9)
    fr = floquet(M, T)
    lam = np.linalg.eigvals(A_LTI)
    expected = np.exp(lam * T)
    expected = expected[np.argsort(-np.abs(expected), kind="stable")]
    np.testing.assert_allclose(np.sort_complex(fr.multipliers), np.sort_complex(expected), atol=1e-9)
    np.testing.assert_allclose(np.sort(fr.exponents.real), np.sort(lam.real), atol=1e-8)
    assert fr.decay_rate == pytest.approx(0.5, rel=1e-8) and fr.stable


def test_qr_exponents_of_lti_system():
    T = 1.0
    P = step_propagators(lambda t: A_LTI, T, 3, n_steps=20)
    ex = qr_exponents(P, T, n_periods=200)
    # real parts -0.5, -0.5, -3; the QR average converges like log(cond)/(n_periods T)
    np.testing.assert_allclose(ex, [-0.5, -0.5, -3.0], atol=0.02)


def _mathieu(a=1.3, q=0.4, c=0.1):
    def jac(t):
        return np.array([[0.0, 1.0], [-(a - 2 * q * math.cos(2 * t)), -c]])
    return jac


def _mathieu_reference(jac, T):
    """Columns of Phi(T) by direct integration of x'' + c x' + (a - 2q cos 2t) x = 0 (DOP853, tight)."""
    cols = []
    for x0 in (np.array([1.0, 0.0]), np.array([0.0, 1.0])):
        sol = solve_ivp(lambda t, x: jac(t) @ x, (0, T), x0, method="DOP853", rtol=1e-13, atol=1e-15)
        cols.append(sol.y[:, -1])
    return np.array(cols).T


def test_damped_mathieu_against_direct_integration():
    jac = _mathieu()
    T = math.pi
    ref = _mathieu_reference(jac, T)
    M1 = monodromy(jac, T, 2, method="solve_ivp", rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(M1, ref, atol=1e-8)
    M2 = monodromy(jac, T, 2, method="magnus", n_steps=2000)
    np.testing.assert_allclose(M2, ref, atol=1e-5)
    # Liouville: det M = exp(trace A T) = exp(-c T), whatever the method
    assert np.linalg.det(M1) == pytest.approx(math.exp(-0.1 * T), rel=1e-9)
    mu_ref = np.sort_complex(np.linalg.eigvals(ref))
    np.testing.assert_allclose(np.sort_complex(floquet(M1, T).multipliers), mu_ref, atol=1e-8)


def test_magnus_is_second_order():
    jac = _mathieu(a=0.8, q=0.6, c=0.2)
    ref = _mathieu_reference(jac, math.pi)
    e = [np.abs(monodromy(jac, math.pi, 2, method="magnus", n_steps=n) - ref).max() for n in (100, 200, 400)]
    assert 3.5 < e[0] / e[1] < 4.5 and 3.5 < e[1] / e[2] < 4.5


def test_mathieu_instability_tongue_is_detected():
    # a = 1 (first tongue), q large, light damping: a multiplier outside the unit circle
    jac = _mathieu(a=1.0, q=0.5, c=0.05)
    fr = floquet(monodromy(jac, math.pi, 2, rtol=1e-10), math.pi)
    assert not fr.stable and fr.decay_rate < 0


def test_validation():
    with pytest.raises(mg.ValidationError, match="period"):
        monodromy(lambda t: A_LTI, -1.0, 3)
    with pytest.raises(mg.ValidationError, match="method"):
        monodromy(lambda t: A_LTI, 1.0, 3, method="euler")
    with pytest.raises(mg.ValidationError, match="jac"):
        monodromy(lambda t: np.eye(2), 1.0, 3, method="magnus")
    with pytest.raises(mg.ValidationError, match="M"):
        floquet(np.ones((2, 3)), 1.0)


@pytest.fixture(scope="module")
def orbit(paper):
    return periodic_orbit(paper.replace(dist_cos_amp=0, dist_sin_amp=0), n_settle=3)


def test_orbit_is_periodic_and_funnel_settled(orbit):
    assert orbit.period == pytest.approx(2 * math.pi / 4.17)
    assert orbit.periodicity < 1e-9
    assert orbit.rho_gap < 1e-20
    np.testing.assert_allclose(orbit(orbit.t0 + 0.3), orbit(orbit.t0 + orbit.period + 0.3), atol=1e-12)


def test_engine_jacobian_matches_control_linearize(orbit, paper):
    cfg = paper.replace(dist_cos_amp=0, dist_sin_amp=0)
    Ae = orbit_jacobian(cfg, orbit, source="engine")
    Ac = orbit_jacobian(cfg, orbit, source="control")
    for t in orbit.t0 + np.array([0.1, 0.76]):
        a, b = Ae(t), Ac(t)
        # central differences (engine) vs python-control's forward differences at 1e-8
        assert np.abs(a - b).max() < 3e-4 * np.abs(b).max()


@pytest.mark.slow
def test_gyroscope_orbit_floquet_converges(orbit, paper):
    of = orbit_floquet(paper, n_steps=1500, check="refine", orbit=orbit, n_periods_qr=5)
    r, c = of.result, of.check
    assert r.stable and r.decay_rate > 50  # strongly attracting orbit
    assert r.decay_rate == pytest.approx(c.decay_rate, rel=2e-3)  # 1500 vs 3000 midpoint steps
    # the leading QR exponent agrees with ln|mu_1|/T within its 1/(n T) bias
    assert of.qr_exponents[0] == pytest.approx(-r.decay_rate, abs=2.0)
    # the frozen-time picture is not conclusive: some frozen A(t) are unstable along the stable orbit
    assert of.frozen_max_re.max() > 0


def test_periodic_orbit_needs_disturbance_off(paper):
    with pytest.raises(mg.ValidationError, match="disturbance"):
        periodic_orbit(paper)
