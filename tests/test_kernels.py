"""Each formula against an independent calculation (closed forms, finite differences, numpy)."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from memsgyro_ctrl.kernels import dsc, estimators, funnel, law, plant, quantizers, reference

U_MIN, D = 0.5, 0.9
ETA = (1 - D) / (1 + D)
us = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
ratios = st.floats(min_value=0.3, max_value=0.99)
umins = st.floats(min_value=1e-3, max_value=10.0)


# ------------------------------------------------------------------ logarithmic quantizer (5)-(8)
@given(u=us, d=ratios, um=umins)
@settings(max_examples=400, deadline=None)
def test_log_quantizer_output_in_level_set(u, d, um):
    q = quantizers.log_quantize(u, um, d, math.inf)
    if q == 0.0:
        assert abs(u) <= um / (1 + (1 - d) / (1 + d)) * (1 + 1e-12)
        return
    r = 1 - math.log(abs(q) / um) / math.log(d)  # u_r = d^(1-r) u_min
    assert abs(r - round(r)) < 1e-7 and round(r) >= 1
    assert math.copysign(1, q) == math.copysign(1, u)


@given(u=us, d=ratios, um=umins)
@settings(max_examples=300, deadline=None)
def test_log_quantizer_is_odd(u, d, um):
    assert quantizers.log_quantize(-u, um, d, 50.0) == -quantizers.log_quantize(u, um, d, 50.0)


@given(a=us, b=us, d=ratios)
@settings(max_examples=300, deadline=None)
def test_log_quantizer_is_monotone(a, b, d):
    lo, hi = min(a, b), max(a, b)
    assert quantizers.log_quantize(lo, U_MIN, d, 60.0) <= quantizers.log_quantize(hi, U_MIN, d, 60.0)


@given(u=us, d=ratios, um=umins)
@settings(max_examples=400, deadline=None)
def test_decomposition_sector_and_T_bounds(u, d, um):
    """(6)-(8) with the sector bound eta (erratum E2): 1-eta <= iota <= 1+eta, |T| <= u_min."""
    assume(u != 0.0)
    eta = (1 - d) / (1 + d)
    q = quantizers.log_quantize(u, um, d, math.inf)
    iota, T = quantizers.decomposition(u, q)
    assert q == pytest.approx(iota * u + T, rel=1e-12, abs=1e-12)
    assert 1 - eta - 1e-12 <= iota <= 1 + eta + 1e-12
    assert abs(T) <= um


@given(r=st.integers(min_value=1, max_value=120), d=ratios)
@settings(max_examples=200, deadline=None)
def test_log_quantizer_cell_boundaries(r, d):
    """Cell r is (u_r/(1+eta), u_r/(1-eta)] with u_r = d^(1-r) u_min, independently computed."""
    eta = (1 - d) / (1 + d)
    ur = d ** (1 - r) * U_MIN
    lo, hi = ur / (1 + eta), ur / (1 - eta)
    for x in (lo * (1 + 1e-9), math.sqrt(lo * hi), hi * (1 - 1e-9)):
        assert quantizers.log_quantize(x, U_MIN, d, math.inf) == pytest.approx(ur, rel=1e-12)
    assert quantizers.log_quantize(hi * (1 + 1e-9), U_MIN, d, math.inf) == pytest.approx(ur / d, rel=1e-12)


def test_log_quantizer_by_hand():
    # eta = 1/19; dead zone |u| <= 0.5/(20/19) = 0.475
    assert quantizers.log_quantize(0.47, U_MIN, D, 91.0) == 0.0
    assert quantizers.log_quantize(0.48, U_MIN, D, 91.0) == 0.5
    assert quantizers.log_quantize(0.5 / (1 - ETA), U_MIN, D, 91.0) == pytest.approx(0.5)
    assert quantizers.log_quantize(0.5 / (1 - ETA) * 1.0001, U_MIN, D, 91.0) == pytest.approx(0.5 / 0.9)
    # saturation above the top level (E3): u_N = 0.5 * 0.9^-90
    assert quantizers.log_quantize(1e9, U_MIN, D, 91.0) == pytest.approx(0.5 * 0.9**-90)
    assert quantizers.log_quantize(-1e9, U_MIN, D, 91.0) == pytest.approx(-0.5 * 0.9**-90)
    assert quantizers.log_quantize(1e5, U_MIN, D, math.inf) > 0.5 * 0.9**-90


@given(u=us, step=st.floats(min_value=1e-3, max_value=100))
@settings(max_examples=300, deadline=None)
def test_uniform_quantizer(u, step):
    q = quantizers.uniform_quantize(u, step)
    assert abs(q - u) <= step / 2 * (1 + 1e-9)
    k = q / step
    assert abs(k - round(k)) < 1e-6
    assert quantizers.uniform_quantize(-u, step) == -q


def test_quantize_dispatch():
    assert quantizers.quantize(0, 1.234, U_MIN, D, 91.0, 0.5) == 1.234
    assert quantizers.quantize(1, 1.234, U_MIN, D, 91.0, 0.5) == quantizers.log_quantize(1.234, U_MIN, D, 91.0)
    assert quantizers.quantize(2, 1.234, U_MIN, D, 91.0, 0.5) == 1.0


def test_compiled_and_python_agree():
    for u in np.linspace(-30, 30, 101):
        assert quantizers.log_quantize(u, U_MIN, D, 91.0) == quantizers.log_quantize.py_func(u, U_MIN, D, 91.0)


# ------------------------------------------------------------------ funnel (14)-(18), (25), (26)
def test_performance_function_closed_form():
    for t in (0.0, 0.01, 0.1, 1.0):
        rho, rho_dot = funnel.performance(t, 1.1, 0.15, 20.0)
        assert rho == pytest.approx(0.95 * math.exp(-20 * t) + 0.15)
        h = 1e-6
        fd = (funnel.performance(t + h, 1.1, 0.15, 20.0)[0] - funnel.performance(t - h, 1.1, 0.15, 20.0)[0]) / (2 * h)
        assert rho_dot == pytest.approx(-20 * 0.95 * math.exp(-20 * t), rel=1e-12)
        assert rho_dot == pytest.approx(fd, rel=1e-5, abs=1e-8)


@given(zeta=st.floats(min_value=-0.899, max_value=0.999), lo=st.sampled_from([0.9, 1.0]), up=st.sampled_from([1.0, 0.9]))
@settings(max_examples=300, deadline=None)
def test_transform_inverts_theta(zeta, lo, up):
    assume(-lo < zeta < up)
    z = funnel.transformed_error(zeta, lo, up)
    assert funnel.theta(z, lo, up) == pytest.approx(zeta, abs=1e-9)


def test_theta_is_the_printed_formula_16():
    for z in (-3.0, -0.2, 0.0, 0.7, 2.5):
        printed = (0.9 * math.exp(z) - 1.0 * math.exp(-z)) / (math.exp(z) + math.exp(-z))
        assert funnel.theta(z, 1.0, 0.9) == pytest.approx(printed, rel=1e-13, abs=1e-15)
    assert funnel.theta(40.0, 1.0, 0.9) == pytest.approx(0.9)  # (17)
    assert funnel.theta(-40.0, 1.0, 0.9) == pytest.approx(-1.0)


@pytest.mark.parametrize("e_p,rho", [(0.3, 1.1), (-0.7, 0.9), (0.01, 0.15), (-0.12, 0.15)])
def test_lambda_is_dz_de_by_finite_differences(e_p, rho):
    lo, up = 1.0, 0.9
    h = 1e-7
    fd = (funnel.transformed_error((e_p + h) / rho, lo, up) - funnel.transformed_error((e_p - h) / rho, lo, up)) / (2 * h)
    assert funnel.transform_gain(e_p / rho, rho, lo, up) == pytest.approx(fd, rel=1e-6)


def test_transform_guard_is_finite_and_exact_inside():
    assert math.isfinite(funnel.transformed_error(5.0, 1.0, 0.9))
    assert math.isfinite(funnel.transformed_error(-5.0, 1.0, 0.9))
    assert funnel.transformed_error(5.0, 1.0, 0.9) > 9  # saturated, large and of the right sign
    assert funnel.transformed_error(0.2, 1.0, 0.9) == 0.5 * math.log(1.2 / 0.7)
    assert math.isnan(funnel.transformed_error(float("nan"), 1.0, 0.9))


def test_virtual_control_26():
    # (26) by hand: z = 0.2, x_pd' = 4.17, rho = 0.5, rho' = -3, e_p = 0.1 (zeta = e_p / rho = 0.2), k1 = 150
    assert funnel.virtual_control(0.2, 4.17, -3.0, 0.1 / 0.5, 150.0) == pytest.approx(-150 * 0.2 + 4.17 - 3.0 * 0.1 / 0.5)
    # in the block's kernel, from the transform's own zeta
    e_p, zeta, z, alpha = funnel.ppc_in_funnel(0.35, 0.25, 4.17, 0.5, -3.0, 1.0, 1.0, 150.0)
    assert (e_p, zeta, z) == pytest.approx((0.1, 0.2, 0.5 * math.log(1.2 / 0.8)))
    assert alpha == pytest.approx(-150 * 0.5 * math.log(1.2 / 0.8) + 4.17 - 3.0 * 0.1 / 0.5, rel=1e-14)


# ------------------------------------------------------------------ reference, plant, DSC
def test_reference_derivatives():
    t, h = 0.3, 1e-6
    x, xd, xdd = reference.reference(t, 1.0, 4.17)
    assert x == pytest.approx(math.sin(4.17 * t))
    assert xd == pytest.approx((reference.reference(t + h, 1.0, 4.17)[0] - reference.reference(t - h, 1.0, 4.17)[0]) / (2 * h), rel=1e-7)
    assert xdd == pytest.approx((reference.reference(t + h, 1.0, 4.17)[1] - reference.reference(t - h, 1.0, 4.17)[1]) / (2 * h), rel=1e-7)


def test_lumped_disturbance_matrix_form():
    rng = np.random.default_rng(1)
    K = rng.normal(size=(2, 2))
    Dm = rng.normal(size=(2, 2))
    Om = 0.37
    xp, xv, xi = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    F = -(Dm + 2 * np.array([[0, -Om], [Om, 0]])) @ xv - K @ xp + xi  # (2), matrix form
    got = plant.lumped_disturbance(xp[0], xp[1], xv[0], xv[1], *K.ravel(), *Dm.ravel(), Om, xi[0], xi[1])
    assert np.allclose(got, F, rtol=1e-13)


def test_disturbance_60():
    t = 0.123
    assert plant.disturbance(t, 20, 30, 30, 20) == pytest.approx(20 * math.cos(30 * t) + 30 * math.sin(20 * t))


def test_dsc_rate():
    assert dsc.dsc_rate(2.0, 0.5, 0.005) == pytest.approx(300.0)


# ------------------------------------------------------------------ estimators (10)-(11), (21)-(23)
def test_basis_against_numpy():
    c = np.array([[s, s] for s in np.linspace(-1, 1, 10)])
    h = np.empty(10)
    estimators.basis(0.3, -0.2, c.ravel(), 1.5, h)
    ref = np.exp(-((0.3 - c[:, 0]) ** 2 + (-0.2 - c[:, 1]) ** 2) / 1.5**2)
    assert np.allclose(h, ref, rtol=1e-14)
    assert estimators.basis_sq_norm(0.3, -0.2, c.ravel(), 1.5) == pytest.approx(np.sum(ref**2), rel=1e-13)
    assert np.allclose(estimators.basis_np(0.3, -0.2, c, 1.5), ref)


def test_mlp_and_rbf_updates():
    c = np.array([[s, s] for s in np.linspace(-1, 1, 4)])
    h = np.empty(4)
    estimators.basis(0.1, 0.2, c.ravel(), 1.5, h)
    hsq = float(h @ h)
    assert estimators.mlp_output(3.0, hsq) == pytest.approx(0.5 * 3.0 * hsq)
    assert estimators.mlp_rate(3.0, -0.2, hsq, 1800.0, 0.1) == pytest.approx(1800 * (-0.2 * hsq - 0.1 * 3.0))
    w = np.array([0.1, -0.2, 0.3, 0.4])
    out = np.empty(4)
    estimators.rbf_rate(w, -0.2, h, 1800.0, 0.1, out)
    assert np.allclose(out, 1800 * (-0.2 * h - 0.1 * w))
    assert estimators.rbf_output(w, h) == pytest.approx(w @ h)


# ------------------------------------------------------------------ law (43), (45) and Lemma (48)
def test_quantized_law_by_hand():
    e_v, v, um, b1, b2, g = 0.3, -40.0, 0.5, 10.0, 20.0, 1 - ETA
    u = -e_v * v**2 / (g * math.sqrt(e_v**2 * v**2 + b1**2)) - e_v * um / (g * math.sqrt(e_v**2 + b2**2))
    assert law.quantized_law(e_v, v, um, b1, b2, g) == pytest.approx(u, rel=1e-14)
    assert law.auxiliary_control(0.3, 2.0, -1.0, 80.0) == pytest.approx(80 * 0.3 + 2.0 + 1.0)


@given(e_v=st.floats(-50, 50), v=st.floats(-1e4, 1e4), d=ratios)
@settings(max_examples=400, deadline=None)
def test_law_with_quantizer_satisfies_48(e_v, v, d):
    """(46)-(48): e_v v + e_v Q(u) <= beta1 + u_min beta2 for the law (45) with g = 1 - eta.

    The proof bounds e_v Q(u) = e_v (iota u + T) by the sector; it holds for the unbounded
    quantizer (N = inf), which is what Lemma 1 assumes.
    """
    eta = (1 - d) / (1 + d)
    b1, b2, um = 10.0, 20.0, 0.5
    u = law.quantized_law(e_v, v, um, b1, b2, 1 - eta)
    q = quantizers.log_quantize(u, um, d, math.inf)
    assert e_v * v + e_v * q <= b1 + um * b2 + 1e-9 * (1 + abs(e_v * v))


def test_backstepping_law():
    u, alpha, z2, alpha_dot = law.backstepping_law(0.1, 2.0, 4.0, -1.0, 0.5, 150.0, 80.0)
    assert alpha == pytest.approx(-15.0 + 4.0)
    assert z2 == pytest.approx(2.0 - alpha)
    assert alpha_dot == pytest.approx(-150.0 * (2.0 - 4.0) - 1.0)
    assert u == pytest.approx(-0.1 - 80.0 * z2 - 0.5 + alpha_dot)
