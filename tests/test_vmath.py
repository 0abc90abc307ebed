"""The lane-wise engine's arithmetic (``memsgyro_ctrl/kernels/vmath.py``) against independent
calculations: ``vexp`` and ``vlog`` against numpy's at random points and at the edges of their
ranges, the fixed-width grid sum against the direct sum of (11), the lane-wise kernels against the
toolbox's own, and the unrolling of short loops against the loops."""

import math

import numba
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from memsgyro_ctrl.compiler._lanes import LANE_FASTMATH
from memsgyro_ctrl.kernels import estimators as _est
from memsgyro_ctrl.kernels.estimators import (
    GRID_LANES,
    grid_gauss_sum,
    grid_lanes_ok,
    grid_walk_ok,
    walk_factors,
)
from memsgyro_ctrl.kernels.estimators import grid_gauss_sum_lanes as _grid_lanes
from memsgyro_ctrl.kernels.vmath import lanewise, vexp, vlog

GRID_MAX = GRID_LANES
grid_gauss_sum_lanes = lanewise(_grid_lanes)


@numba.njit
def _exp_all(x, out):
    for i in range(x.size):
        out[i] = vexp(x[i])


@numba.njit
def _log_all(x, out):
    for i in range(x.size):
        out[i] = vlog(x[i])


# compiled as the lane-wise engine's block loops compile them too: with their fast-math flags
# (multiply-adds fused), which change the rounding of the intermediate steps
_exp_all_fma = numba.njit(fastmath=set(LANE_FASTMATH))(_exp_all.py_func)
_log_all_fma = numba.njit(fastmath=set(LANE_FASTMATH))(_log_all.py_func)
FMA = pytest.mark.parametrize("fma", [False, True], ids=["plain", "lane-loop flags"])


def _exp(x, fma=False):
    x = np.asarray(x, dtype=float).ravel()
    out = np.empty_like(x)
    (_exp_all_fma if fma else _exp_all)(x, out)
    return out


def _log(x, fma=False):
    x = np.asarray(x, dtype=float).ravel()
    out = np.empty_like(x)
    (_log_all_fma if fma else _log_all)(x, out)
    return out


def _ulps(a, b):
    return np.abs(a - b) / np.spacing(np.abs(b))


@FMA
def test_exp_is_within_one_ulp_of_numpys_over_its_whole_range(fma):
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-745, 709.7, 200_000), rng.uniform(-1, 1, 20_000), [0.0, 1.0, -1.0]])
    ref = np.exp(x)
    assert _ulps(_exp(x, fma), ref).max() <= 1.0
    assert _exp([0.0], fma)[0] == 1.0


@FMA
def test_exp_at_the_edges_of_its_range(fma):
    with np.errstate(over="ignore"):
        x = np.array([709.78, 709.79, 710.0, 1e300, math.inf, -708.4, -720.0, -745.13, -745.14, -746.0, -1e300,
                      -math.inf, 5e-324, -5e-324])
        ref = np.exp(x)
    got = _exp(x, fma)
    np.testing.assert_array_equal(got[~np.isfinite(ref) | (ref == 0)], ref[~np.isfinite(ref) | (ref == 0)])
    fin = np.isfinite(ref) & (ref > 0)
    assert _ulps(got[fin], ref[fin]).max() <= 1.0  # the subnormal results included
    assert np.isnan(_exp([math.nan], fma)[0])


@FMA
def test_log_is_within_one_ulp_of_numpys_over_its_whole_range(fma):
    rng = np.random.default_rng(2)
    x = np.concatenate([np.exp(rng.uniform(-708, 709, 200_000)), rng.uniform(0.5, 2.0, 20_000),
                        [5e-324, 1e-310, 2.2250738585072014e-308, 1.7976931348623157e308]])
    ref = np.log(x)
    keep = ref != 0.0
    assert _ulps(_log(x, fma)[keep], ref[keep]).max() <= 1.0
    assert _log([1.0], fma)[0] == 0.0


@FMA
def test_log_of_zero_negatives_infinity_and_nan(fma):
    got = _log([0.0, -0.0, -1.0, -math.inf, math.inf, math.nan], fma)
    assert got[0] == -math.inf and got[1] == -math.inf
    assert np.isnan(got[2]) and np.isnan(got[3]) and np.isnan(got[5])
    assert got[4] == math.inf


@settings(max_examples=300, deadline=None)
@given(st.floats(-50.0, 50.0), st.floats(-50.0, 50.0), st.integers(2, GRID_MAX), st.floats(0.05, 3.0),
       st.floats(-2.0, 2.0), st.one_of(st.floats(0.01, 1.0), st.floats(-1.0, -0.01)))  # d < 0: descending
def test_the_fixed_width_grid_sum_is_the_direct_sum(xp, xv, n, width, c0, d):
    kappa = 2.0 / width ** 2
    q = math.exp(-4.0 * kappa * d * d)
    assume(grid_lanes_ok(n, kappa, d))  # the grids the lane form is for (narrower ones: the scalar engine)
    c = c0 + d * np.arange(n)
    direct = float(np.sum(np.exp(-kappa * ((xp - c) ** 2 + (xv - c) ** 2))))
    got = grid_gauss_sum_lanes(xp, xv, float(n), c0, d, kappa, walk_factors(n, q))
    assert got == pytest.approx(direct, rel=1e-12, abs=1e-290)  # abs: a subnormal first term


def test_lanewise_kernels_are_the_toolbox_kernels_with_another_exp_and_log():
    from memsgyro_ctrl.kernels.funnel import ppc_in_funnel, transformed_error

    lw = lanewise(ppc_in_funnel)
    assert lanewise(ppc_in_funnel) is lw  # made once
    for zeta in (-0.9, -0.3, 0.0, 0.2, 0.7):
        e = 0.05 * zeta
        got = lw(e, 0.0, 0.3, 0.05, -0.2, 1.0, 1.0, 10.0)
        ref = ppc_in_funnel(e, 0.0, 0.3, 0.05, -0.2, 1.0, 1.0, 10.0)
        np.testing.assert_allclose(got, ref, rtol=2e-16 * 4, atol=0)
        assert lanewise(transformed_error)(zeta, 1.0, 1.0) == pytest.approx(0.5 * math.log((1 + zeta) / (1 - zeta)),
                                                                            rel=4e-16)


_walk_start = lanewise(_est._walk_start)


@numba.njit
def _masked_walk(x_p, x_v, n, c0, d, kappa, q):
    """The lane form's walk with the step tested against n instead of its factors (a reference)."""
    s, r = _walk_start(x_p, x_v, float(n), c0, d, kappa)
    g = s
    for k in range(1, n):
        g *= r
        r *= q
        s += g
    return s


def test_walk_factors_are_q_until_the_grids_last_node_then_zero():
    for n in range(2, GRID_LANES + 1):
        w = walk_factors(n, 0.3)
        assert w.shape == (GRID_LANES - 1,)
        assert list(w) == [0.3] * (n - 2) + [0.0] * (GRID_LANES + 1 - n)


def test_the_lane_form_is_the_scalar_grid_sum(paper):
    rng = np.random.default_rng(5)
    checked = refused = 0
    for _ in range(3000):
        xp, xv = rng.uniform(-5, 5, 2)
        n = int(rng.integers(2, GRID_LANES + 1))
        kappa, d, c0 = math.exp(rng.uniform(math.log(0.2), math.log(20))), rng.uniform(0.05, 1.0), rng.uniform(-2, 0)
        d = -d if rng.random() < 0.2 else d  # a descending grid
        q = math.exp(-4.0 * kappa * d * d)
        if not grid_lanes_ok(n, kappa, d):
            refused += 1
            continue
        checked += 1
        a = grid_gauss_sum(xp, xv, n, c0, d, kappa, q)
        b = grid_gauss_sum_lanes(xp, xv, float(n), c0, d, kappa, walk_factors(n, q))
        assert b == pytest.approx(a, rel=1e-14, abs=1e-290)  # the same walk, vexp for exp
        assert b == _masked_walk(xp, xv, n, c0, d, kappa, q)  # zeros past the end: the n terms' sum exactly
    assert checked > 1500 and refused > 100  # both sides of grid_lanes_ok drawn


def test_grid_lanes_ok_asks_the_walks_first_term_to_stay_within_1e30_of_the_peak():
    d = 0.2
    for n in range(2, GRID_LANES + 1):
        s = n // 2
        k_max = -math.log(1e-30) / (2.0 * d * d * (s * s + s))  # exp(-2 kappa d^2 (s^2 + s)) = 1e-30
        assert grid_lanes_ok(n, k_max * (1 - 1e-12), d) and grid_lanes_ok(n, 1e-9, d)
        assert not grid_lanes_ok(n, k_max * (1 + 1e-12), d)
        assert grid_walk_ok(n, k_max * (1 - 1e-12), d) and not grid_walk_ok(n, k_max * (1 + 1e-12), d)
    # the paper's 10 nodes: kappa d^2 <= 1.15
    assert grid_lanes_ok(10, 1.15 / d**2, d) and not grid_lanes_ok(10, 1.16 / d**2, d)
    assert not grid_lanes_ok(GRID_LANES + 1, 1e-3, d) and not grid_lanes_ok(4, math.nan, d)
    assert grid_walk_ok(GRID_LANES + 5, 1e-3, d)  # the scalar engine's walk has no bound on n
    # at the bound, the peak at the node farthest from the walk's start: still the direct sum
    n, c0 = 10, -1.0
    kappa = -math.log(1e-30) / (2.0 * d * d * 30) * (1 - 1e-12)
    q = math.exp(-4.0 * kappa * d * d)
    for m in (c0 + 4.5 * d, c0 + 5 * d, c0 + 4 * d, c0 + 4.4 * d):
        c = c0 + d * np.arange(n)
        direct = float(np.sum(np.exp(-2.0 * kappa * (m - c) ** 2)))
        assert grid_gauss_sum_lanes(m, m, float(n), c0, d, kappa, walk_factors(n, q)) == pytest.approx(direct,
                                                                                            rel=1e-13)
        assert grid_gauss_sum(m, m, n, c0, d, kappa, q) == pytest.approx(direct, rel=1e-13)


def test_a_block_kernel_lanewise_unrolls_its_axis_loop_and_gives_the_same_outputs(paper):
    from memsgyro_ctrl.blocks.estimators import _hsq, _hsq_lanes, hsq_lanes_ok, mlp_out, pack
    from memsgyro_ctrl.kernels import vmath

    p = pack(paper)
    assert hsq_lanes_ok(p)
    assert not hsq_lanes_ok(pack(paper.replace(n_nodes=GRID_LANES + 1)))
    assert not hsq_lanes_ok(pack(paper.replace(width=1e-3)))  # q = exp(-4 kappa d^2) underflows
    assert not hsq_lanes_ok(pack(paper.replace(width=0.2)))  # q < 0.01: the walk's first term below 1e-30
    fn = vmath._unrolled(mlp_out.py_func, dict(mlp_out.py_func.__globals__))
    assert fn is not None and fn.__code__.co_code != mlp_out.py_func.__code__.co_code
    lw = lanewise(mlp_out)
    assert lanewise(_hsq) is lanewise(_hsq_lanes)  # the lane form stands in for _hsq
    rng = np.random.default_rng(7)
    for _ in range(200):
        x, u = rng.normal(0, 1, 2), rng.normal(0, 0.5, 6)
        y0, y1 = np.zeros(4), np.zeros(4)
        mlp_out(0.0, x, u, p, y0)
        lw(0.0, x, u, p, y1)
        np.testing.assert_allclose(y1, y0, rtol=1e-13, atol=0)


def test_unrolling_keeps_what_a_loop_computes():
    from memsgyro_ctrl.kernels import vmath

    def f(a, out):
        s = 0.0
        for i in range(3):
            s += a[i] * (i + 1)
            for j in range(1, 3):
                out[i * 2 + j - 1] = a[i] - j
        out[6] = s
        out[7] = i

    g = vmath._unrolled(f, dict(f.__globals__))
    assert g is not None
    a = np.array([1.5, -2.0, 4.0])
    o1, o2 = np.zeros(8), np.zeros(8)
    f(a, o1)
    g(a, o2)
    np.testing.assert_array_equal(o1, o2)

    def h(a, out):
        for i in range(a.shape[0]):  # not a constant: left alone
            out[i] = a[i]
    assert vmath._unrolled(h, dict(h.__globals__)) is None


def test_a_lane_forms_interleave_count_reaches_the_kernels_that_call_it():
    import memsgyro_ctrl as mg
    from memsgyro_ctrl.blocks.estimators import _hsq, mlp_out, mlp_rhs
    from memsgyro_ctrl.kernels import vmath
    from memsgyro_ctrl.kernels.funnel import ppc_in_funnel

    assert vmath.lane_interleave(_hsq) == 2  # its lane form's own count
    assert vmath.lane_interleave(mlp_out) == 2  # through the kernel it calls
    assert vmath.lane_interleave(mlp_rhs) == 1  # reads ||h||^2 from the output: no lane form
    assert vmath.lane_interleave(ppc_in_funnel) == 1
    for bad in (0, 5, 2.0, "2", True):
        with pytest.raises(mg.ValidationError) as err:
            vmath.lane_form(_hsq, interleave=bad)
        assert err.value.parameter == "interleave"


def test_grid_lane_form_refuses_what_is_not_a_grid_kernel_and_its_form():
    import memsgyro_ctrl as mg
    from memsgyro_ctrl.kernels import vmath

    @numba.njit
    def grid(t0, h, n, p, Y):
        for i in range(n):
            Y[i, 0] = p[0]

    def plain(t0, h, n, P, Y):  # not compiled
        pass

    @numba.njit
    def three(t0, h, n):
        pass

    for of in (plain, three, 1.5):
        with pytest.raises(mg.ValidationError) as err:
            vmath.grid_lane_form(of)
        assert err.value.parameter == "grid_lane_form(of)"
    for form in (plain, three):
        with pytest.raises(mg.ValidationError) as err:
            vmath.grid_lane_form(grid)(form)
        assert err.value.parameter == "grid_lane_form" and "numba.njit" in str(err.value)
    assert vmath.grid_lanes(grid) is None  # nothing registered by the refusals


# ----------------------------------------------------------------------------- lane passes
def _run_passes(passes, t, x, u, p, y, scratch):
    s = np.zeros(scratch)
    for f in passes:
        f(t, x, u, p, y, s)


@pytest.mark.parametrize("lanes", [False, True])
def test_the_estimators_and_the_ppcs_lane_passes_are_their_kernels(paper, lanes):
    """Run in their order for one scenario, the passes of the estimator's ``mlp_out`` and of the PPC
    block's ``out_given_funnel`` give those kernels' outputs bit for bit: compiled as the scalar engine
    compiles (the library's exp and log) and lane-wise (vexp and vlog in both), on random inputs,
    the funnel's guard included (zeta beyond the funnel)."""
    import importlib

    from memsgyro_ctrl.blocks import estimators as be
    from memsgyro_ctrl.kernels import vmath

    bp = importlib.import_module("memsgyro_ctrl.blocks.ppc")  # the module (the package's ppc is its function)
    rng = np.random.default_rng(5)
    p_est = be.pack(paper)
    p_ppc = bp.pack(paper)
    form = lanewise if lanes else (lambda k: k)
    for of, p, nu, ny, nx in ((be.mlp_out, p_est, 6, 4, 2), (bp.out_given_funnel, p_ppc, 10, 8, 0)):
        passes, scratch, _ = vmath.lane_passes_of(of)
        for _ in range(300):
            u = rng.uniform(-3.0, 3.0, nu)
            if of is bp.out_given_funnel:
                u[6:8] = rng.uniform(0.05, 2.0, 2)  # rho > 0
            x = rng.normal(size=nx)
            y1, y2 = np.zeros(ny), np.full(ny, np.nan)
            form(of)(0.1, x, u, p, y1)
            _run_passes([form(f) for f in passes], 0.1, x, u, p, y2, scratch)
            np.testing.assert_array_equal(y2, y1)


def test_lane_passes_refuse_what_is_not_a_kernel_and_its_passes():
    import memsgyro_ctrl as mg
    from memsgyro_ctrl.blocks.estimators import mlp_out, mlp_rhs
    from memsgyro_ctrl.blocks.ppc import out_given_funnel
    from memsgyro_ctrl.kernels import vmath

    @numba.njit
    def of(t, x, u, p, y):
        y[0] = u[0]

    @numba.njit
    def pa(t, x, u, p, y, s):
        s[0] = u[0]

    @numba.njit
    def pb(t, x, u, p, y, s):
        y[0] = s[0]

    @numba.njit
    def five(t, x, u, p, y):
        pass

    def plain(t, x, u, p, y, s):  # not compiled
        pass

    cases = [((plain, (pa, pb), 1), "lane_passes(of)"), ((of, (pa,), 1), "lane_passes(passes)"),
             ((of, pa, 1), "lane_passes(passes)"), ((of, (pa, five), 1), "lane_passes(passes)[1]"),
             ((of, (plain, pb), 1), "lane_passes(passes)[0]"), ((of, (pa, pb), 0), "lane_passes(scratch)"),
             ((of, (pa, pb), 33), "lane_passes(scratch)"), ((of, (pa, pb), 2.0), "lane_passes(scratch)")]
    for args, name in cases:
        with pytest.raises(mg.ValidationError) as err:
            vmath.lane_passes(*args)
        assert err.value.parameter == name
    with pytest.raises(mg.ValidationError) as err:
        vmath.lane_passes(of, (pa, pb), 1, interleave=5)
    assert err.value.parameter == "lane_passes(interleave)"
    assert vmath.lane_passes_of(of) is None  # nothing registered by the refusals
    assert vmath.lane_passes(of, [pa, pb], 1) == (pa, pb)
    assert vmath.lane_passes_of(of) == ((pa, pb), 1, 1)
    vmath._LANE_PASSES.pop(of.py_func)
    # the toolbox's: the estimator's passes keep its interleave count, the PPC's none; none is scalar
    assert vmath.lane_interleave(mlp_out) == 2 and vmath.lane_interleave(out_given_funnel) == 1
    assert vmath.lane_passes_of(mlp_rhs) is None
    assert not vmath.scalar_in_lanes(mlp_out) and not vmath.scalar_in_lanes(out_given_funnel)
