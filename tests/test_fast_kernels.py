"""The fast forms of the kernels against the direct formulas they replace in the compiled engine.

- the Gaussian basis (11) on an even diagonal grid by its recurrence in j, against the direct sums
  (and numpy), near the centres and far from them (|x| up to 50, where terms underflow);
- the time functions on the grid of stage times by recurrences (rotation, product) against
  ``math.sin``/``math.exp`` over long horizons (the funnel at t = 100);
- the logarithmic quantizer (5) by its table of cells against the kernel by the logarithm: the same
  level bit for bit, at the cells' edges, beside them and at random points.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import memsgyro_ctrl as mg
from memsgyro_ctrl.blocks.estimators import grid_of
from memsgyro_ctrl.kernels import estimators, funnel, plant, quantizers, reference


# ----------------------------------------------------------------------------- the basis on a grid
def _grid(n=10, lo=-1.0, hi=1.0):
    c = np.linspace(lo, hi, n)
    return np.stack([c, c], axis=1)


def _direct_sum(xp, xv, C, kappa):
    """sum_j exp(-kappa ||x - c_j||^2) in numpy, term by term."""
    return float(np.sum(np.exp(-kappa * ((xp - C[:, 0]) ** 2 + (xv - C[:, 1]) ** 2))))


@pytest.mark.parametrize("n, lo, hi, width, walk", [(10, -1.0, 1.0, 1.5, True), (7, -3.0, 2.0, 0.4, False),
                                                    (2, 0.0, 1.0, 2.0, True), (25, 5.0, -5.0, 0.8, False),
                                                    (16, -2.0, 2.0, 3.0, True), (10, 1.0, -1.0, 1.5, True)])
def test_grid_sum_matches_the_direct_sum(n, lo, hi, width, walk):
    C = _grid(n, lo, hi)
    c0, d = estimators.diagonal_grid(C.ravel())
    assert estimators.grid_walk_ok(n, 2.0 / width**2, d) == walk  # both forms of the sum are drawn
    rng = np.random.default_rng(n)
    pts = np.concatenate([rng.normal(0, 1, (300, 2)), rng.uniform(-50, 50, (300, 2)), C + 1e-3,
                          [[50.0, 50.0], [-50.0, -50.0], [50.0, -50.0], [0.0, 0.0]]])
    for kappa in (1.0 / width**2, 2.0 / width**2):
        q = estimators.grid_ratio_step(kappa, d)
        for xp, xv in pts:
            want = _direct_sum(xp, xv, C, kappa)
            got = estimators.grid_gauss_sum(xp, xv, n, c0, d, kappa, q)
            kern = estimators.basis_sq_norm(xp, xv, C.ravel(), width) if kappa == 2.0 / width**2 else None
            # abs: the single walk's first term subnormal, where the sum is below about 1e-277
            assert got == pytest.approx(want, rel=1e-12, abs=1e-290), (xp, xv, kappa)
            if kern is not None:
                assert got == pytest.approx(kern, rel=1e-12, abs=1e-290)
            assert math.isfinite(got) and got >= 0.0


def test_grid_basis_matches_the_direct_basis_term_by_term():
    C = _grid(10)
    c0, d = estimators.diagonal_grid(C.ravel())
    kappa = 1.0 / 1.5**2
    q = estimators.grid_ratio_step(kappa, d)
    h1, h2 = np.empty(10), np.empty(10)
    for xp, xv in np.random.default_rng(3).uniform(-50, 50, (500, 2)):
        estimators.basis(xp, xv, C.ravel(), 1.5, h1)
        estimators.grid_basis(xp, xv, 10, c0, d, kappa, q, h2)
        np.testing.assert_allclose(h2, h1, rtol=1e-12, atol=1e-300)


def test_grid_detection_and_the_fallback():
    assert estimators.diagonal_grid(_grid(10).ravel()) == pytest.approx((-1.0, 2.0 / 9.0))
    off = _grid(10)
    off[3, 1] += 1e-3  # not on the diagonal
    assert estimators.diagonal_grid(off.ravel()) is None
    uneven = _grid(10)
    uneven[4] += 0.05
    assert estimators.diagonal_grid(uneven.ravel()) is None
    assert estimators.diagonal_grid(np.array([[0.3, 0.3]])) is None  # one node: the direct sum
    assert grid_of(uneven, 1.5)[0] == 0.0 and grid_of(_grid(10), 1.5)[0] == 1.0


def test_mlp_block_gives_the_same_output_with_and_without_the_grid():
    cfg = mg.presets.paper()
    uneven = np.array(cfg.estimator.centers)
    uneven[0] += 1e-6  # no longer an even grid: the block takes the direct sum
    cfg2 = cfg.replace(centers=uneven)
    a, b = mg.blocks.mlp_estimator(cfg), mg.blocks.mlp_estimator(cfg2)
    assert a.record.pack()[6] == 1.0 and b.record.pack()[6] == 0.0
    C2 = np.asarray(uneven)
    for u in ([0.3, -0.2, 1.1, 0.4, 0.0, 0.0], [12.0, -30.0, 5.0, 0.1, 0.0, 0.0]):
        ya = a.output(0.0, [0.5, -0.25], u)
        yb = b.output(0.0, [0.5, -0.25], u)
        for i in range(2):
            hsq_a = _direct_sum(u[i], u[2 + i], np.asarray(cfg.estimator.centers), 2.0 / 1.5**2)
            hsq_b = _direct_sum(u[i], u[2 + i], C2, 2.0 / 1.5**2)
            assert ya[2 + i] == pytest.approx(hsq_a, rel=1e-12, abs=1e-300)
            assert yb[2 + i] == pytest.approx(hsq_b, rel=1e-12, abs=1e-300)


# ----------------------------------------------------------------------------- time functions on a grid
@pytest.mark.parametrize("t0", [0.0, 0.731, 100.0])
def test_time_recurrences_match_the_direct_formulas(t0):
    h, n = 0.5e-4, 257  # the engine's grid: half steps of dt = 1e-4, one chunk
    t = t0 + h * np.arange(n)
    Y = np.zeros((n, 6))
    reference.reference_grid(t0, h, n, 0.8, 37.0, Y, 0)
    np.testing.assert_allclose(Y[:, 0], 0.8 * np.sin(37.0 * t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(Y[:, 2], 0.8 * 37.0 * np.cos(37.0 * t), rtol=0, atol=1e-12 * 37)
    np.testing.assert_allclose(Y[:, 4], -0.8 * 37.0**2 * np.sin(37.0 * t), rtol=0, atol=1e-12 * 37**2)
    F = np.zeros((n, 3))
    funnel.performance_grid(t0, h, n, 1.2, 0.05, 3.0, F, 0)
    want = [funnel.performance(tt, 1.2, 0.05, 3.0) for tt in t]
    np.testing.assert_allclose(F[:, 0], [w[0] for w in want], rtol=1e-13)
    np.testing.assert_allclose(F[:, 2], [w[1] for w in want], rtol=1e-12, atol=1e-300)
    D = np.zeros((n, 1))
    plant.disturbance_grid(t0, h, n, 20.0, 30.0, 30.0, 20.0, D, 0)
    np.testing.assert_allclose(D[:, 0], 20.0 * np.cos(30.0 * t) + 30.0 * np.sin(20.0 * t), rtol=0, atol=1e-11)


@pytest.mark.parametrize("freqs", ["own", "shared", "one differs"])
@pytest.mark.parametrize("t0", [0.0, 0.731, 100.0])
def test_disturbance_lane_form_is_the_grid_kernel_scenario_by_scenario(t0, freqs):
    """The lane-wise form of (60) on the grid (every scenario at once, the scenarios innermost)
    gives each scenario's table of the scalar recurrence bit for bit, and (60) itself to rounding:
    with frequencies of each scenario's own, with the same frequencies in all (a Monte Carlo run
    that draws the amplitudes: one rotation for all), and with all the same but one."""
    h, n, L = 0.5e-4, 257, 32
    rng = np.random.default_rng(5)
    ca, cf, sa, sf = (rng.uniform(lo, hi, L) for lo, hi in ((-30, 30), (1, 60), (-30, 30), (1, 60)))
    if freqs != "own":
        cf, sf = np.full(L, cf[0]), np.full(L, sf[0])
    if freqs == "one differs":
        sf[17] = np.nextafter(sf[17], np.inf)
    Y = np.full((n, 3, L), np.nan)
    plant.disturbance_grid_lanes(t0, h, n, ca, cf, sa, sf, Y, 1)
    D = np.zeros((n, 1))
    t = t0 + h * np.arange(n)
    for l in range(L):
        plant.disturbance_grid(t0, h, n, ca[l], cf[l], sa[l], sf[l], D, 0)
        assert np.array_equal(Y[:, 1, l], D[:, 0]), l
        # to the rounding of the arguments w t (about 1e-16 w t) and of the recurrence's n steps
        tol = (abs(ca[l]) + abs(sa[l])) * (4e-16 * max(cf[l], sf[l]) * t[-1] + 1e-13)
        np.testing.assert_allclose(Y[:, 1, l], ca[l] * np.cos(cf[l] * t) + sa[l] * np.sin(sf[l] * t), rtol=0,
                                   atol=tol)
    assert np.isnan(Y[:, [0, 2]]).all()  # only its column


def test_the_disturbance_blocks_grid_lane_form_is_its_grid_kernel_lane_by_lane():
    from memsgyro_ctrl.kernels import vmath

    cfg = mg.presets.paper()
    blk = mg.blocks.disturbance(cfg)
    form = vmath.grid_lanes(blk.grid_kernel)
    assert form is not None and vmath.grid_lanes(mg.blocks.reference(cfg).grid_kernel) is None
    h, n, t0, L = 0.5e-4, 257, 3.21, 8
    cfgs = [cfg.replace(dist_cos_amp=(20 + k, 10 - k), dist_sin_freq=(20 + 0.5 * k, 25.0)) for k in range(L)]
    P = np.ascontiguousarray(np.stack([blk.record.pack_config(c) for c in cfgs], axis=1))
    Y = np.zeros((n, 2, L))
    form(t0, h, n, P, Y)
    for l in range(L):
        want = np.zeros((n, 2))
        blk.grid_kernel(t0, h, n, P[:, l].copy(), want)
        assert np.array_equal(Y[:, :, l], want), l


def test_time_blocks_grid_kernels_agree_with_their_outputs():
    cfg = mg.presets.paper()
    h, n, t0 = 0.5e-4, 257, 12.345
    for blk in (mg.blocks.reference(cfg), mg.blocks.funnel(cfg), mg.blocks.disturbance(cfg)):
        assert blk.time_only and blk.grid_kernel is not None
        Y = np.zeros((n, blk.noutputs))
        blk.grid_kernel(t0, h, n, blk.record.pack(), Y)
        for i in (0, 1, 128, 256):
            np.testing.assert_allclose(Y[i], blk.output(t0 + i * h, [], []), rtol=1e-11, atol=1e-11)


def test_compiled_engine_restarts_its_recurrences_every_chunk():
    """Over 10 s (78 chunks) the tabulated reference in the compiled run equals the direct formula."""
    from memsgyro_ctrl.compiler import TIME_CHUNK

    cfg = mg.presets.paper()
    res = mg.simulate(cfg, T=10.0, dt=1e-4, stride=97)
    t = res.t
    amp, freq = np.asarray(cfg.reference.amp), np.asarray(cfg.reference.freq)
    np.testing.assert_allclose(res.x_pd, amp * np.sin(np.outer(t, freq)), rtol=0, atol=1e-12)
    rho = [[funnel.performance(tt, cfg.funnel.rho_0[i], cfg.funnel.rho_inf[i], cfg.funnel.l[i])[0] for i in (0, 1)]
           for tt in t]
    np.testing.assert_allclose(res.rho, rho, rtol=1e-13)
    assert TIME_CHUNK * 1e-4 < 10.0


# ----------------------------------------------------------------------------- the quantizer by table
LEVEL_RATIOS = st.floats(0.05, 0.98)
U_MINS = st.floats(1e-3, 10.0)
LEVELS = st.one_of(st.integers(1, 400).map(float), st.just(math.inf))


@settings(max_examples=300, deadline=None)
@given(u=st.floats(-1e6, 1e6, allow_nan=False), um=U_MINS, d=LEVEL_RATIOS, levels=LEVELS)
def test_table_quantizer_equals_the_kernel_at_random_points(u, um, d, levels):
    tab = quantizers.log_table(um, d)
    assert quantizers.log_quantize_table(u, um, d, levels, tab) == quantizers.log_quantize(u, um, d, levels)


@settings(max_examples=60, deadline=None)
@given(um=U_MINS, d=LEVEL_RATIOS, levels=LEVELS, r=st.integers(1, quantizers.TABLE_CELLS + 5))
def test_table_quantizer_equals_the_kernel_at_and_beside_cell_edges(um, d, levels, r):
    tab = quantizers.log_table(um, d)
    edge = quantizers.log_cell_lower(float(r), um, d)
    for u in (edge, np.nextafter(edge, 0.0), np.nextafter(edge, np.inf), -edge, -np.nextafter(edge, np.inf)):
        assert quantizers.log_quantize_table(u, um, d, levels, tab) == quantizers.log_quantize(u, um, d, levels), u


@settings(max_examples=200, deadline=None)
@given(um=U_MINS, d=LEVEL_RATIOS, levels=LEVELS, k=st.integers(1, quantizers.TABLE_CELLS),
       start=st.integers(2, quantizers.TABLE_CELLS - 1), frac=st.floats(0.0, 1.0))
def test_the_table_search_finds_the_cell_from_any_start(um, d, levels, k, start, frac):
    """The search behind the table quantizer's window (taken where the guess is more than a cell off,
    or the levels stop below it): the kernel's level from any starting cell, inside cells and at edges."""
    tab = quantizers.log_table(um, d)
    lo, hi = tab[k - 1], tab[k]  # cell k
    for a in (lo + frac * (hi - lo), hi, np.nextafter(lo, np.inf)):
        if lo < a <= hi:
            assert quantizers._table_search(a, start, levels, tab) == quantizers.log_quantize(a, um, d, levels)


def test_table_quantizer_special_values():
    tab = quantizers.log_table(0.5, 0.9)
    assert quantizers.log_quantize_table(0.0, 0.5, 0.9, 95.0, tab) == 0.0
    assert quantizers.log_quantize_table(math.nan, 0.5, 0.9, 95.0, tab) == quantizers.log_quantize(math.nan, 0.5,
                                                                                                     0.9, 95.0)
    top = quantizers.log_level(95.0, 0.5, 0.9)
    assert quantizers.log_quantize_table(1e300, 0.5, 0.9, 95.0, tab) == top
    assert quantizers.log_quantize_table(-math.inf, 0.5, 0.9, 95.0, tab) == -top
    # beyond the table with unbounded levels: the logarithm's answer
    big = 10 * quantizers.log_level(float(quantizers.TABLE_CELLS + 40), 0.5, 0.9)
    assert quantizers.log_quantize_table(big, 0.5, 0.9, math.inf, tab) == quantizers.log_quantize(big, 0.5, 0.9,
                                                                                                  math.inf)


@settings(max_examples=200, deadline=None)
@given(um=st.sampled_from([1e-310, 3e-308, 1e-300, 1e-150]), d=LEVEL_RATIOS, levels=LEVELS,
       scale=st.floats(1e-5, 1e5), sign=st.sampled_from([1.0, -1.0]))
def test_table_quantizer_for_tiny_and_subnormal_magnitudes(um, d, levels, scale, sign):
    # the cell's guess reads the float's exponent bits, which a subnormal has not: only the guess
    tab = quantizers.log_table(um, d)
    for u in (sign * um * scale, sign * um, sign * np.nextafter(um / (1 + (1 - d) / (1 + d)), 0.0)):
        assert quantizers.log_quantize_table(u, um, d, levels, tab) == quantizers.log_quantize(u, um, d, levels), u
