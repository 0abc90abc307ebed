"""The lane-wise reference of ``bench_batch.py`` (``benchmarks/_lanes.py``) against independent
calculations: its ``exp`` and ``log`` against numpy's at random points and at the edges of their
ranges, its fixed-width grid sum against the direct sum of (11), and its loop of L scenarios
against the compiled diagram run scenario by scenario."""

import math
import os
import sys

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import memsgyro_ctrl as mg
from memsgyro_ctrl.simulate import structure_diagram

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
from _lanes import GRID_MAX, grid_gauss_sum_lanes, lanes_batch, lanes_inputs, lanes_run, lanewise, vexp, vlog


@numba.njit
def _exp_all(x, out):
    for i in range(x.size):
        out[i] = vexp(x[i])


@numba.njit
def _log_all(x, out):
    for i in range(x.size):
        out[i] = vlog(x[i])


def _exp(x):
    x = np.asarray(x, dtype=float).ravel()
    out = np.empty_like(x)
    _exp_all(x, out)
    return out


def _log(x):
    x = np.asarray(x, dtype=float).ravel()
    out = np.empty_like(x)
    _log_all(x, out)
    return out


def _ulps(a, b):
    return np.abs(a - b) / np.spacing(np.abs(b))


def test_exp_is_within_one_ulp_of_numpys_over_its_whole_range():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-745, 709.7, 200_000), rng.uniform(-1, 1, 20_000), [0.0, 1.0, -1.0]])
    ref = np.exp(x)
    assert _ulps(_exp(x), ref).max() <= 1.0
    assert _exp([0.0])[0] == 1.0


def test_exp_at_the_edges_of_its_range():
    with np.errstate(over="ignore"):
        x = np.array([709.78, 709.79, 710.0, 1e300, math.inf, -708.4, -720.0, -745.13, -745.14, -746.0, -1e300,
                      -math.inf, 5e-324, -5e-324])
        ref = np.exp(x)
    got = _exp(x)
    np.testing.assert_array_equal(got[~np.isfinite(ref) | (ref == 0)], ref[~np.isfinite(ref) | (ref == 0)])
    fin = np.isfinite(ref) & (ref > 0)
    assert _ulps(got[fin], ref[fin]).max() <= 1.0  # the subnormal results included
    assert np.isnan(_exp([math.nan])[0])


def test_log_is_within_one_ulp_of_numpys_over_its_whole_range():
    rng = np.random.default_rng(2)
    x = np.concatenate([np.exp(rng.uniform(-708, 709, 200_000)), rng.uniform(0.5, 2.0, 20_000),
                        [5e-324, 1e-310, 2.2250738585072014e-308, 1.7976931348623157e308]])
    ref = np.log(x)
    keep = ref != 0.0
    assert _ulps(_log(x)[keep], ref[keep]).max() <= 1.0
    assert _log([1.0])[0] == 0.0


def test_log_of_zero_negatives_infinity_and_nan():
    got = _log([0.0, -0.0, -1.0, -math.inf, math.inf, math.nan])
    assert got[0] == -math.inf and got[1] == -math.inf
    assert np.isnan(got[2]) and np.isnan(got[3]) and np.isnan(got[5])
    assert got[4] == math.inf


@settings(max_examples=300, deadline=None)
@given(st.floats(-50.0, 50.0), st.floats(-50.0, 50.0), st.integers(2, GRID_MAX), st.floats(0.05, 3.0),
       st.floats(-2.0, 2.0), st.floats(0.01, 1.0))
def test_the_fixed_width_grid_sum_is_the_direct_sum(xp, xv, n, width, c0, d):
    kappa = 2.0 / width ** 2
    q = math.exp(-4.0 * kappa * d * d)
    c = c0 + d * np.arange(n)
    direct = float(np.sum(np.exp(-kappa * ((xp - c) ** 2 + (xv - c) ** 2))))
    got = grid_gauss_sum_lanes.py_func(xp, xv, float(n), c0, d, kappa, q)
    assert got == pytest.approx(direct, rel=1e-12, abs=1e-300)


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


def _scenarios(paper, L, seed=0):
    rng = np.random.default_rng(seed)
    return [paper.replace(Omega_z=float(w)) for w in paper.plant.Omega_z * (1 + 0.2 * rng.uniform(-1, 1, L))]


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_the_lanes_are_the_compiled_diagram_run_one_by_one(paper, mode):
    T, dt, L = 0.05, 1e-4, 5
    n = round(T / dt)
    cfgs = _scenarios(paper, L)
    C, grid, tabs = lanes_inputs(cfgs)
    cd = structure_diagram(paper)
    X0 = np.ascontiguousarray(np.stack([cd.x0(cd.pack_config(c), cfg=c)[:8] for c in cfgs], axis=1))
    E = np.full((n + 1, 2, L), np.nan)
    peak = np.empty((2, L))
    stop = np.empty(L, dtype=np.int64)
    lanes_run(C, grid, tabs, X0, dt, n, mode == "sampled", n // 2, E, peak, stop)
    assert (stop == n + 1).all()
    for lane, cfg in enumerate(cfgs):
        res = mg.simulate(cfg, T=T, dt=dt, mode=mode)
        np.testing.assert_allclose(E[:, :, lane], res.e_p, rtol=0, atol=1e-12 * np.abs(res.e_p).max())
        np.testing.assert_allclose(peak[:, lane], np.abs(res.e_p[n // 2:]).max(axis=0), rtol=1e-12)
    assert np.ptp(E[:, 0, 0]) > 0.0
    assert not np.array_equal(E[:, 0, 0], E[:, 0, 1])  # the lanes are different scenarios


def test_the_threaded_batch_is_the_lanes(paper):
    T, dt, B = 0.02, 1e-4, 7
    n = round(T / dt)
    cfgs = _scenarios(paper, B, seed=3)
    C, grid, tabs = lanes_inputs(cfgs)
    cd = structure_diagram(paper)
    X0 = np.ascontiguousarray(np.stack([cd.x0(cd.pack_config(c), cfg=c)[:8] for c in cfgs], axis=1))
    peak, stop = np.empty((2, B)), np.empty(B, dtype=np.int64)
    lanes_batch(C, grid, tabs, X0, dt, n, True, 3, 0, peak, stop)  # groups of 3, 3, 1
    pk1, st1 = np.empty((2, B)), np.empty(B, dtype=np.int64)
    lanes_run(C, grid, tabs, X0, dt, n, True, 0, np.empty((0, 2, B)), pk1, st1)
    np.testing.assert_array_equal(peak, pk1)
    np.testing.assert_array_equal(stop, st1)


def test_a_lane_that_leaves_the_funnel_is_reported_at_its_step(paper):
    cfgs = [paper, paper.replace(x_p0=(0.9, 0.0))]
    C, grid, tabs = lanes_inputs(cfgs)
    C[16 + 9, 1] = C[16 + 10, 1] = 1e-3  # lane 1: a funnel far too narrow for its start
    cd = structure_diagram(paper)
    X0 = np.ascontiguousarray(np.stack([cd.x0(cd.pack_config(c), cfg=c)[:8] for c in cfgs], axis=1))
    peak, stop = np.empty((2, 2)), np.empty(2, dtype=np.int64)
    lanes_run(C, grid, tabs, X0, 1e-4, 100, True, 0, np.empty((0, 2, 2)), peak, stop)
    assert stop[0] == 101 and stop[1] == 1


def test_lanes_refuse_scenarios_that_do_not_share_the_functions_of_time(paper):
    with pytest.raises(ValueError, match="share"):
        lanes_inputs([paper, paper.replace(rho_0=1.5)])
