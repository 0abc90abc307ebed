"""The paper's loop over L scenarios at once, the scenarios innermost: what SIMD gives on this machine.

A reference of ``bench_batch.py``, like ``_baseline.py`` and ``_fused.py``, for one structure (PPC
law (45), MLP (22)-(23), logarithmic quantizer (5), the paper's plant). Nothing in the toolbox
imports it. Its state, inputs and parameters are arrays of shape ``(n, L)``: every equation is
evaluated for lane 0..L-1 in a loop of its own, which LLVM compiles to AVX2 code, four scenarios
per instruction. Three things make those loops vectorise (the toolbox's lane-wise engine,
``compiler/_lanes.py``, is built on the same three):

- ``exp`` and ``log`` without a call: the toolbox's ``vexp`` and ``vlog``
  (:mod:`memsgyro_ctrl.kernels.vmath`), straight-line arithmetic on the float's bits;
- the toolbox's kernels recompiled from their own source with ``math.exp`` and ``math.log``
  replaced by those two (``vmath.lanewise``) and inlined into the lane loops, so the kernels are
  the toolbox's, equation by equation;
- the grid sum of the basis (11) in the toolbox's form with a fixed number of terms and no branch
  (``kernels.estimators.grid_gauss_sum_lanes``): one walk from the end node nearer the peak to the
  other end, the terms past the grid's end zero (the walk's factors).

The quantizer's table search (a loop of varying length) stays a scalar loop over the lanes, once
per step in the sampled mode and at every stage in the continuous one.
"""

from __future__ import annotations

import numba
import numpy as np
from _fused import CHUNK, NT, _fill

from memsgyro_ctrl.kernels import estimators as _est
from memsgyro_ctrl.kernels.dsc import dsc_rate
from memsgyro_ctrl.kernels.estimators import mlp_output, mlp_rate
from memsgyro_ctrl.kernels.funnel import ppc_in_funnel
from memsgyro_ctrl.kernels.law import auxiliary_control, quantized_law
from memsgyro_ctrl.kernels.plant import lumped_disturbance, velocity_rate
from memsgyro_ctrl.kernels.quantizers import log_quantize_table
from memsgyro_ctrl.kernels.vmath import lanewise, vexp, vlog  # noqa: F401 (vexp, vlog: the tests read them here)

_JIT = {"inline": "always", "error_model": "numpy"}

_ppc = lanewise(ppc_in_funnel)
_dsc = lanewise(dsc_rate)
_mlp_rate = lanewise(mlp_rate)
_mlp_out = lanewise(mlp_output)
_aux = lanewise(auxiliary_control)
_law = lanewise(quantized_law)
_dist = lanewise(lumped_disturbance)
_vel = lanewise(velocity_rate)

#: The grid sum's walks, each this long at most: grids of up to GRID_MAX nodes.
GRID_MAX = _est.GRID_LANES
#: Where the walk's factors start in ``grid``: after the fused loop's grid ``[n, c0, d, kappa, q, rho_0(2)]``.
WALK = 7
#: The toolbox's fixed-width grid sum (its lane form of the basis (11)), lane-wise.
grid_gauss_sum_lanes = lanewise(_est.grid_gauss_sum_lanes)


# ----------------------------------------------------------------------------- the loop
@numba.njit(**_JIT)
def _axis(xp, xv, ab, W, xpd, xpd_dot, rho, rho_dot, C, b, l, n, grid, law):
    """One axis of one lane at one stage: ``(abar', W', u, e_p, inside the funnel)`` (u = 0 without
    the law). A function of its own so that its locals end with it: LLVM vectorises only a loop
    whose values do not outlive an iteration."""
    e_p, zeta, _z, alpha = _ppc(xp, xpd, xpd_dot, rho, rho_dot, C[b + 10, l], C[b + 9, l], C[b + 19, l])  # (12)-(26)
    abd = _dsc(alpha, ab, C[b + 18, l])  # (27)
    hsq = grid_gauss_sum_lanes(xp, xv, n, grid[1], grid[2], grid[3], grid[WALK:WALK + GRID_MAX - 1])  # (11)
    ev = xv - ab
    wd = _mlp_rate(W, ev, hsq, C[b + 16, l], C[b + 17, l])  # (23)
    u = 0.0
    if law:
        v = _aux(ev, _mlp_out(W, hsq), abd, C[b + 20, l])  # (22), (43)
        u = _law(ev, v, C[b + 11, l], C[b + 21, l], C[b + 22, l], C[b + 23, l])  # (45)
    inside = 1.0 if (zeta > -C[b + 10, l]) & (zeta < C[b + 9, l]) else 0.0
    return abd, wd, u, e_p, inside


@numba.njit(**_JIT)
def _plant(xp1, xp2, xv1, xv2, q1, q2, C, l, xi1, xi2):
    """The plant's derivative (2), (4) of one lane."""
    F1, F2 = _dist(xp1, xp2, xv1, xv2, C[0, l], C[1, l], C[2, l], C[3, l], C[4, l], C[5, l], C[6, l], C[7, l],
                   C[8, l], xi1, xi2)  # (2)
    return xv1, xv2, _vel(q1, F1), _vel(q2, F2)  # (4)


@numba.njit(**_JIT)
def _stage(Y, D, U, Q, C, TB, ti, grid, tabs, law, EK):
    """One RK4 stage of every lane: the state derivative ``D`` at the state ``Y``; with ``law``, the
    control ``U`` and its levels ``Q`` (else ``Q`` as held); e_p and whether it
    is inside the funnel into ``EK`` (2 + 2, L)."""
    L = Y.shape[1]
    n = grid[0]
    for a in range(2):
        b = 16 + 24 * a
        xpd, xpd_dot, rho, rho_dot = TB[ti, a], TB[ti, a + 2], TB[ti, 6 + a], TB[ti, 8 + a]
        for l in range(L):
            abd, wd, u, e_p, inside = _axis(Y[a, l], Y[2 + a, l], Y[4 + a, l], Y[6 + a, l], xpd, xpd_dot, rho,
                                            rho_dot, C, b, l, n, grid, law)
            D[4 + a, l] = abd
            D[6 + a, l] = wd
            U[a, l] = u
            EK[a, l] = e_p
            EK[2 + a, l] = inside
        if law:
            for l in range(L):  # the table search: a scalar loop
                Q[a, l] = log_quantize_table(U[a, l], C[b + 11, l], C[b + 12, l], C[b + 13, l], tabs[a])  # (5)
    for l in range(L):
        d0, d1, d2, d3 = _plant(Y[0, l], Y[1, l], Y[2, l], Y[3, l], Q[0, l], Q[1, l], C, l, TB[ti, 10], TB[ti, 11])
        D[0, l] = d0
        D[1, l] = d1
        D[2, l] = d2
        D[3, l] = d3


@numba.njit(error_model="numpy")
def lanes_run(C, grid, tabs, X0, dt, n_steps, sampled, k_from, E, peak, stop):
    """RK4 over ``n_steps`` for the L lanes of ``X0`` (8, L) with constants ``C`` (64, L), as the
    engine integrates. Writes e_p into ``E`` (its first ``E.shape[0]`` steps: give it n_steps + 1
    rows for all, none for metrics alone), the peak of |e_p| from step ``k_from`` on into ``peak``
    (2, L), and into ``stop[l]`` the number of good steps of lane l (fewer than n_steps + 1 when its
    error leaves the funnel; the lane is computed on, its figures after that are not to be used)."""
    L = X0.shape[1]
    TB = np.empty((2 * CHUNK + 1, NT))
    X = X0.copy()
    Y = X0.copy()
    D = np.empty((4, 8, L))
    U = np.zeros((2, L))
    Q = np.zeros((2, L))
    EK = np.empty((4, L))
    stop[:] = n_steps + 1
    peak[:, :] = 0.0
    h = 0.5 * dt
    w = dt / 6.0
    for k in range(n_steps + 1):
        if k % CHUNK == 0:
            _fill(k * dt, h, min(2 * CHUNK, 2 * (n_steps - k)) + 1, C[:, 0], grid, TB)
        ti = 2 * (k % CHUNK)
        _stage(X, D[0], U, Q, C, TB, ti, grid, tabs, True, EK)
        for a in range(2):
            if k < E.shape[0]:
                E[k, a, :] = EK[a]
            if k >= k_from:
                for l in range(L):
                    peak[a, l] = max(peak[a, l], abs(EK[a, l]))
        for l in range(L):
            if stop[l] > k + 1 and not (EK[2, l] == 1.0 and EK[3, l] == 1.0):
                stop[l] = k + 1
        if k == n_steps:
            break
        for s in range(1, 4):
            hs = h if s < 3 else dt
            for i in range(8):
                for l in range(L):
                    Y[i, l] = X[i, l] + hs * D[s - 1, i, l]
            _stage(Y, D[s], U, Q, C, TB, ti + (1 if s < 3 else 2), grid, tabs, not sampled, EK)
        for i in range(8):
            for l in range(L):
                X[i, l] += w * (D[0, i, l] + 2.0 * D[1, i, l] + 2.0 * D[2, i, l] + D[3, i, l])
    return stop


@numba.njit(error_model="numpy", parallel=True)
def lanes_batch(C, grid, tabs, X0, dt, n_steps, sampled, lanes, k_from, peak, stop):
    """B = X0.shape[1] scenarios in groups of ``lanes``, the groups on numba's threads: the peak of
    |e_p| from step ``k_from`` on into ``peak`` (2, B), each scenario's number of good steps into
    ``stop`` (metrics kept in the loop, as ``simulate_batch(record="metrics")`` keeps its own)."""
    B = X0.shape[1]
    groups = (B + lanes - 1) // lanes
    for gi in numba.prange(groups):
        lo = gi * lanes
        hi = min(B, lo + lanes)
        pk = np.empty((2, hi - lo))
        st = np.empty(hi - lo, dtype=np.int64)
        lanes_run(np.ascontiguousarray(C[:, lo:hi]), grid, tabs, np.ascontiguousarray(X0[:, lo:hi]), dt, n_steps,
                  sampled, k_from, np.empty((0, 2, hi - lo)), pk, st)
        peak[:, lo:hi] = pk
        stop[lo:hi] = st


def lanes_inputs(cfgs):
    """``(C, grid, tabs)`` of :func:`lanes_run` for these configurations: the baseline's constants
    of each in a column of ``C``. The lanes share the grid of centres, the quantizer's tables and the
    functions of time (reference, funnel, disturbance), which the loop tabulates once from lane 0:
    configurations that differ in those are refused."""
    from _fused import fused_inputs

    cols, shared = [], None
    for cfg in cfgs:
        c, grid, tabs = fused_inputs(cfg)
        cols.append(c)
        time_part = [c[16 + 24 * a + j] for a in range(2) for j in (0, 1, 2, 3, 4, 5, 6, 7, 8)]
        key = (grid.tobytes(), tabs.tobytes(), tuple(time_part))
        if shared is None:
            shared = key
        elif key != shared:
            raise ValueError("the lanes must share the centres, the quantizer and the functions of time")
    if not _est.grid_lanes_ok(int(grid[0]), grid[3], grid[2]):
        raise ValueError(f"the lanes' grid sum takes at most {GRID_MAX} nodes, of Gaussians that overlap "
                         "(kernels.estimators.grid_lanes_ok)")
    # the fused loop's grid, then the factors of the lane form's walk (kernels.estimators.walk_factors)
    assert grid.size == WALK
    grid = np.concatenate([grid, _est.walk_factors(int(grid[0]), grid[4])])
    return np.ascontiguousarray(np.stack(cols, axis=1)), grid, tabs
