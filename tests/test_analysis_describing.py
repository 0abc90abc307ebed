"""The LQ's describing function against numerical Fourier coefficients and its limits."""

import math

import control as ct
import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.analysis import LogQuantizerNonlinearity, sector
from memsgyro_ctrl.kernels.quantizers import log_quantize


def _fourier(F, A, n=400_000):
    """b1/A of F(A sin th) by the midpoint rule over one period (written here, independently)."""
    th = (np.arange(n) + 0.5) * 2 * np.pi / n
    y = np.array([F(A * s) for s in np.sin(th[: n // 4])])  # a quarter period; Q is odd and even about pi/2
    return 4 * np.sum(y * np.sin(th[: n // 4])) * (2 * np.pi / n) / (np.pi * A)


@pytest.fixture(scope="module")
def lq():
    return LogQuantizerNonlinearity(0.5, 0.9, None)


@pytest.mark.parametrize("A", [0.48, 0.5, 0.7, 1.3, 4.0, 37.0, 850.0])
def test_exact_against_fourier_coefficient(lq, A):
    # the midpoint rule's error is about one jump times the cell it misplaces: < 1e-4 here
    assert abs(lq.describing_function(A) - _fourier(lq, A)) < 1e-4


@pytest.mark.parametrize("A", [0.6, 2.0, 50.0])
def test_exact_against_control_numerical_df(lq, A):
    num = complex(np.ravel(ct.describing_function(lq, A, num_points=5000, try_method=False))[0])
    assert abs(num.imag) < 1e-9  # static odd: the DF is real
    assert abs(lq.describing_function(A) - num.real) < 2e-3
    # with try_method (the default) python-control uses the analytic method
    assert float(np.real(np.ravel(ct.describing_function(lq, A))[0])) == pytest.approx(lq.describing_function(A))


def test_below_dead_zone_is_zero(lq):
    dz = 0.5 / (1 + (1 - 0.9) / (1 + 0.9))
    assert lq.dead_zone == pytest.approx(dz, rel=1e-15)
    for A in [0.0, 1e-9, 0.1, 0.999999 * dz, dz]:
        assert lq.describing_function(A) == 0.0
    assert lq.describing_function(1.000001 * dz) > 0.0


def test_large_amplitude_unbounded_tends_to_one_within_the_sector(lq):
    lo, hi = lq.sector
    A = np.geomspace(1e3, 1e8, 400)
    N = np.array([lq.describing_function(a) for a in A])
    assert np.all((N >= lo) & (N <= hi))
    assert np.max(np.abs(N - 1)) < 0.015
    # the LQ is self-similar, Q(u/d) = Q(u)/d, so N(A) is log-periodic at large A: it tends to a
    # ripple about 1 (mean over one log-period within 1e-3 of 1), not to 1 pointwise
    one_period = 1e6 * np.geomspace(1, 1 / 0.9, 201)[:-1]
    Np = np.array([lq.describing_function(a) for a in one_period])
    assert abs(Np.mean() - 1) < 1e-3
    assert lq.describing_function(1e6 / 0.9) == pytest.approx(lq.describing_function(1e6), abs=1e-9)
    # and the ripple vanishes as the quantizer gets finer (d -> 1)
    fine = LogQuantizerNonlinearity(0.5, 0.99, None)
    Nf = np.array([fine.describing_function(a) for a in np.geomspace(1e3, 1e4, 50)])
    assert np.max(np.abs(Nf - 1)) < 2e-3


def test_bounded_quantizer_saturates(paper):
    F = LogQuantizerNonlinearity.from_config(paper, 0)
    uN = paper.quantizer.top_level[0]
    A = 1e3 * uN
    assert F.describing_function(A) == pytest.approx(4 * uN / (math.pi * A), rel=1e-5)
    assert F(10 * uN) == pytest.approx(uN)


def test_call_is_the_kernel(lq):
    xs = np.array([-3.0, -0.2, 0.0, 0.3, 0.49, 0.51, 2.5, 1e4])
    np.testing.assert_array_equal(lq(xs), [log_quantize(x, 0.5, 0.9, math.inf) for x in xs])
    assert lq(-2.5) == -lq(2.5)


def test_sector_and_validation():
    assert sector(0.9) == pytest.approx((1 - 0.1 / 1.9, 1 + 0.1 / 1.9))
    for kw, name in [({"u_min": -1}, "u_min"), ({"level_ratio": 1.0}, "level_ratio"), ({"levels": 0}, "levels")]:
        with pytest.raises(mg.ValidationError, match=name):
            LogQuantizerNonlinearity(**kw)
    with pytest.raises(mg.ValidationError, match="A"):
        LogQuantizerNonlinearity().describing_function(float("nan"))


@pytest.mark.parametrize("A,B", [(1.0, 0.0), (5.0, 3.0), (10.0, 324.0), (40.0, 324.0), (0.3, 0.4), (2.0, -7.0)])
def test_biased_df_against_fourier_coefficient(lq, A, B):
    n = 400_000
    th = (np.arange(n) + 0.5) * 2 * np.pi / n
    y = lq(B + A * np.sin(th))
    b1 = np.sum(y * np.sin(th)) * (2 * np.pi / n) / np.pi
    a1 = np.sum(y * np.cos(th)) * (2 * np.pi / n) / np.pi
    assert abs(a1) < 1e-3 * A  # still real with a bias
    assert lq.describing_function(A, bias=B) == pytest.approx(b1 / A, abs=1e-4)
    if B == 0.0:
        assert lq.describing_function(A, bias=B) == lq.describing_function(A)


def test_limit_cycles_match_control_describing_function_response(paper):
    from memsgyro_ctrl.analysis import frozen_linearization, limit_cycles, loop_at_a_time

    fl = frozen_linearization(paper, times=[0.5], dt=1e-4)
    rows = limit_cycles(fl, paper)
    assert rows, "the sense loop is conditionally stable: harmonic balance finds an intersection"
    r = next(r for r in rows if r["loop"] == 2)
    F = LogQuantizerNonlinearity.from_config(paper, 1)
    assert F.describing_function(r["A"]) == pytest.approx(r["N"], rel=1e-9)
    L = loop_at_a_time(fl.G[0], 1)
    assert complex(L(1j * r["omega"])) * r["N"] == pytest.approx(-1.0, abs=1e-8)  # L = -1/N
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        resp = ct.describing_function_response(L, F, np.geomspace(0.476, 5.0, 60), omega=np.logspace(2, 3, 2000))
    assert resp.intersections
    a_ct, w_ct = resp.intersections[0]
    assert w_ct == pytest.approx(r["omega"], rel=1e-3)
    assert a_ct == pytest.approx(r["A"], rel=1e-2)
