"""The paper's loop fused by hand from the toolbox's own kernels: the reference of ``bench_engine.py``
for what the generated code could still gain.

``_baseline.py`` types the equations out again in their direct form; this loop instead calls the
very kernels the compiled diagram inlines (``memsgyro_ctrl.kernels``), with every fast form the
engine uses (the grid sum of the basis (11), the table quantizer (5), the functions of time tabulated
by their recurrences every 128 steps, only ``e_v`` at the inner stages of the sampled mode), and fuses
them by hand: the state in scalar locals, one function per stage, no signal vector, and only what the
baseline checks (the transformed error inside the funnel, no test of finiteness or divergence). The
same arithmetic as the engine in a loop written for this one structure (PPC law (45), MLP (22)-(23),
logarithmic quantizer (5), the paper's plant): the difference between the two is what the generated
code's generality costs. Nothing in the toolbox imports it.
"""

from __future__ import annotations

import numba
import numpy as np
from _baseline import constants

from memsgyro_ctrl.kernels.dsc import dsc_rate
from memsgyro_ctrl.kernels.estimators import (
    diagonal_grid,
    grid_gauss_sum,
    grid_ratio_step,
    mlp_output,
    mlp_rate,
)
from memsgyro_ctrl.kernels.funnel import performance_grid, ppc_in_funnel
from memsgyro_ctrl.kernels.law import auxiliary_control, quantized_law
from memsgyro_ctrl.kernels.plant import disturbance_grid, lumped_disturbance, velocity_rate
from memsgyro_ctrl.kernels.quantizers import log_quantize_table, log_table
from memsgyro_ctrl.kernels.reference import reference_grid

#: Steps per chunk of the time tables (the engine's ``CH``).
CHUNK = 128
#: Columns of the time table: reference (x_pd, x_pd', x_pd'') of axis a at a, a + 2, a + 4; the
#: funnel (rho, rho') at 6 + a, 8 + a; the disturbance xi at 10 + a.
NT = 12


def fused_inputs(cfg):
    """``(c, grid, tabs)``: the baseline's constant vector, the grid of the basis
    ``[n, c0, d, kappa, q]`` (then the funnels' ``rho_0``) and the quantizer's tables (one row per axis)."""
    c = constants(cfg)
    g = diagonal_grid(cfg.estimator.centers)
    if g is None:
        raise ValueError("the fused loop needs the default (even, diagonal) grid of centres")
    c0, d = g
    kappa = c[9]  # 2 / b^2: ||h||^2 is the grid sum at twice the basis' kappa
    grid = np.array([len(cfg.estimator.centers), c0, d, kappa, grid_ratio_step(kappa, d), *cfg.funnel.rho_0])
    tabs = np.stack([log_table(cfg.quantizer.u_min[i], cfg.quantizer.level_ratio[i]) for i in range(2)])
    return c, grid, tabs


@numba.njit(error_model="numpy")
def _fill(t0, h, n, c, grid, TB):
    """The functions of time on the grid ``t0 + i h``, i < n, by the blocks' grid kernels."""
    for a in range(2):
        b = 16 + 24 * a
        reference_grid(t0, h, n, c[b], c[b + 1], TB, a)
        performance_grid(t0, h, n, grid[5 + a], c[b + 8], c[b + 6], TB, 6 + a)
        disturbance_grid(t0, h, n, c[b + 2], c[b + 3], c[b + 4], c[b + 5], TB, 10 + a)


@numba.njit(inline="always", error_model="numpy")
def _axis(xp, xv, ab, W, c, b, a, TB, ti, grid, tabs, law, levels):
    """One axis at one stage: ``(abar', W', u_q, e_p, zeta)`` (u_q = 0 without the law)."""
    e_p, zeta, _z, alpha = ppc_in_funnel(xp, TB[ti, a], TB[ti, a + 2], TB[ti, 6 + a], TB[ti, 8 + a],
                                        c[b + 10], c[b + 9], c[b + 19])  # (12), (18), (26)
    abd = dsc_rate(alpha, ab, c[b + 18])  # (27)
    hsq = grid_gauss_sum(xp, xv, int(grid[0]), grid[1], grid[2], grid[3], grid[4])  # ||h||^2 of (11)
    ev = xv - ab
    wd = mlp_rate(W, ev, hsq, c[b + 16], c[b + 17])  # (23)
    uq = 0.0
    if law:
        v = auxiliary_control(ev, mlp_output(W, hsq), abd, c[b + 20])  # (22), (43)
        u = quantized_law(ev, v, c[b + 11], c[b + 21], c[b + 22], c[b + 23])  # (45)
        uq = log_quantize_table(u, c[b + 11], c[b + 12], levels, tabs[a])  # (5)
    return abd, wd, uq, e_p, zeta


@numba.njit(inline="always", error_model="numpy")
def _stage(x0, x1, x2, x3, x4, x5, x6, x7, c, TB, ti, grid, tabs, law, h0, h1):
    a0, w0, q0, e0, z0 = _axis(x0, x2, x4, x6, c, 16, 0, TB, ti, grid, tabs, law, c[16 + 13])
    a1, w1, q1, e1, z1 = _axis(x1, x3, x5, x7, c, 40, 1, TB, ti, grid, tabs, law, c[40 + 13])
    if not law:
        q0 = h0
        q1 = h1
    F1, F2 = lumped_disturbance(x0, x1, x2, x3, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8],
                                TB[ti, 10], TB[ti, 11])  # (2)
    return (x2, x3, velocity_rate(q0, F1), velocity_rate(q1, F2), a0, a1, w0, w1,  # (4)
            q0, q1, e0, e1, z0, z1)


@numba.njit(error_model="numpy")
def fused_run(c, grid, tabs, x_init, dt, n_steps, sampled, e_out):
    """RK4 over ``n_steps`` as the engine integrates; writes e_p (n_steps+1, 2); returns the number
    of records (fewer when the error leaves the funnel)."""
    TB = np.empty((2 * CHUNK + 1, NT))
    x0, x1, x2, x3, x4, x5, x6, x7 = (x_init[0], x_init[1], x_init[2], x_init[3], x_init[4], x_init[5],
                                      x_init[6], x_init[7])
    h = 0.5 * dt
    inner_law = not sampled
    for k in range(n_steps + 1):
        t = k * dt
        if k % CHUNK == 0:
            _fill(t, h, min(2 * CHUNK, 2 * (n_steps - k)) + 1, c, grid, TB)
        ti = 2 * (k % CHUNK)
        d0, d1, d2, d3, d4, d5, d6, d7, q0, q1, e0, e1, z0, z1 = _stage(x0, x1, x2, x3, x4, x5, x6, x7, c, TB, ti,
                                                                         grid, tabs, True, 0.0, 0.0)
        e_out[k, 0] = e0
        e_out[k, 1] = e1
        if not (-c[26] < z0 < c[25] and -c[50] < z1 < c[49]):
            return k + 1
        if k == n_steps:
            break
        s0, s1, s2, s3, s4, s5, s6, s7, _, _, _, _, _, _ = _stage(
            x0 + h * d0, x1 + h * d1, x2 + h * d2, x3 + h * d3, x4 + h * d4, x5 + h * d5, x6 + h * d6, x7 + h * d7,
            c, TB, ti + 1, grid, tabs, inner_law, q0, q1)
        r0, r1, r2, r3, r4, r5, r6, r7, _, _, _, _, _, _ = _stage(
            x0 + h * s0, x1 + h * s1, x2 + h * s2, x3 + h * s3, x4 + h * s4, x5 + h * s5, x6 + h * s6, x7 + h * s7,
            c, TB, ti + 1, grid, tabs, inner_law, q0, q1)
        p0, p1, p2, p3, p4, p5, p6, p7, _, _, _, _, _, _ = _stage(
            x0 + dt * r0, x1 + dt * r1, x2 + dt * r2, x3 + dt * r3, x4 + dt * r4, x5 + dt * r5, x6 + dt * r6,
            x7 + dt * r7, c, TB, ti + 2, grid, tabs, inner_law, q0, q1)
        w = dt / 6.0
        x0 += w * (d0 + 2.0 * s0 + 2.0 * r0 + p0)
        x1 += w * (d1 + 2.0 * s1 + 2.0 * r1 + p1)
        x2 += w * (d2 + 2.0 * s2 + 2.0 * r2 + p2)
        x3 += w * (d3 + 2.0 * s3 + 2.0 * r3 + p3)
        x4 += w * (d4 + 2.0 * s4 + 2.0 * r4 + p4)
        x5 += w * (d5 + 2.0 * s5 + 2.0 * r5 + p5)
        x6 += w * (d6 + 2.0 * s6 + 2.0 * r6 + p6)
        x7 += w * (d7 + 2.0 * s7 + 2.0 * r7 + p7)
    return n_steps + 1
