"""A hand-written numba kernel of the closed loop, the baseline of ``bench_engine.py``.

This file is the one place outside :mod:`memsgyro_ctrl.kernels` where the equations of the
loop are typed out again, on purpose: it is the baseline the toolbox's engine is measured
against, written as directly as we could (scalar locals for the state, constants
precomputed once, only ``e_p`` recorded). It covers one structure only: the PPC law (45),
the MLP estimator (22)-(23), the logarithmic quantizer (5) and the paper's plant, in the
engine's ``"continuous"`` mode (RK4 over the whole loop, the quantizer at every stage) and
``"sampled"`` mode (Q(u) held over each sample). Nothing in the toolbox imports it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# constant vector layout (per axis i, offset 16 + 24 i)
NCONST = 16 + 2 * 24


def constants(cfg) -> np.ndarray:
    """Everything the kernel needs from a configuration, precomputed once."""
    c = np.zeros(NCONST)
    K, D = np.asarray(cfg.plant.K), np.asarray(cfg.plant.D)
    c[0:4] = K.ravel()
    c[4:8] = D.ravel()
    c[8] = cfg.plant.Omega_z
    c[9] = 2.0 / cfg.estimator.width ** 2
    q, f, r, d, law = cfg.quantizer, cfg.funnel, cfg.reference, cfg.disturbance, cfg.law
    levels = math.inf if q.levels is None else float(q.levels)
    for i in range(2):
        b = 16 + 24 * i
        eta = (1.0 - q.level_ratio[i]) / (1.0 + q.level_ratio[i])
        c[b:b + 24] = (
            r.amp[i], r.freq[i], d.cos_amp[i], d.cos_freq[i], d.sin_amp[i], d.sin_freq[i],
            f.l[i], f.rho_0[i] - f.rho_inf[i], f.rho_inf[i], f.eps_up[i], f.eps_lo[i],
            q.u_min[i], q.level_ratio[i], levels, 1.0 + eta, -math.log(q.level_ratio[i]),
            cfg.estimator.Gamma[i], cfg.estimator.kappa[i], cfg.dsc.tau[i], law.k1[i], law.k2[i],
            law.beta1[i], law.beta2[i], cfg.gain_denominator[i],
        )
    return c


@numba.njit(inline="always", error_model="numpy")
def _lq(u, umin, d, levels, one_eta, neg_log_d):
    a = abs(u)
    if not a > umin * d ** 0.0 / one_eta:
        return 0.0
    r = math.ceil(math.log(a * one_eta / umin) / neg_log_d)
    r = max(r, 1.0)
    while r > 1.0 and not a > umin * d ** (1.0 - r) / one_eta:
        r -= 1.0
    while a > umin * d ** (-r) / one_eta:
        r += 1.0
    r = min(r, levels)
    qv = umin * d ** (1.0 - r)
    return qv if u > 0 else -qv


@numba.njit(inline="always", error_model="numpy")
def _axis(t, xp, xv, ab, W, c, b, C, quantize_here):
    """One axis of the loop: (abar', W', u, u_q_or_0, e_p, zeta, xi)."""
    s = math.sin(c[b + 1] * t)
    xpd = c[b] * s
    xpdd = c[b] * c[b + 1] * math.cos(c[b + 1] * t)
    ex = math.exp(-c[b + 6] * t)
    rho = c[b + 7] * ex + c[b + 8]
    rhod = -c[b + 6] * c[b + 7] * ex
    e = xp - xpd
    zeta = e / rho
    eup = c[b + 9]
    elo = c[b + 10]
    m = 1e-9 * (elo + eup)
    zg = zeta
    if zg < -elo + m:
        zg = -elo + m
    elif zg > eup - m:
        zg = eup - m
    z = 0.5 * math.log((elo + zg) / (eup - zg))
    alpha = -c[b + 19] * z + xpdd + rhod * e / rho
    hsq = 0.0
    for j in range(C.shape[0]):
        d0 = xp - C[j, 0]
        d1 = xv - C[j, 1]
        hsq += math.exp(-(d0 * d0 + d1 * d1) * c[9])
    fhat = 0.5 * W * hsq
    abd = (alpha - ab) / c[b + 18]
    ev = xv - ab
    v = c[b + 20] * ev + fhat - abd
    g = c[b + 23]
    evv = ev * v
    be1 = c[b + 21]
    be2 = c[b + 22]
    u = -(ev * v * v) / (g * math.sqrt(evv * evv + be1 * be1)) - (ev * c[b + 11]) / (g * math.sqrt(ev * ev + be2 * be2))
    wd = c[b + 16] * (ev * hsq - c[b + 17] * W)
    uq = _lq(u, c[b + 11], c[b + 12], c[b + 13], c[b + 14], c[b + 15]) if quantize_here else 0.0
    xi = c[b + 2] * math.cos(c[b + 3] * t) + c[b + 4] * math.sin(c[b + 5] * t)
    return abd, wd, uq, e, zeta, xi


@numba.njit(inline="always", error_model="numpy")
def _rhs(t, x0, x1, x2, x3, x4, x5, x6, x7, c, C, hold, h0, h1):
    a0, w0, q0, e0, z0, xi0 = _axis(t, x0, x2, x4, x6, c, 16, C, not hold)
    a1, w1, q1, e1, z1, xi1 = _axis(t, x1, x3, x5, x7, c, 40, C, not hold)
    if hold:
        q0 = h0
        q1 = h1
    Oz = c[8]
    F1 = -(c[4] * x2 + (c[5] - 2.0 * Oz) * x3) - (c[0] * x0 + c[1] * x1) + xi0
    F2 = -((c[6] + 2.0 * Oz) * x2 + c[7] * x3) - (c[2] * x0 + c[3] * x1) + xi1
    return x2, x3, q0 + F1, q1 + F2, a0, a1, w0, w1, q0, q1, e0, e1, z0, z1


@numba.njit(error_model="numpy")
def baseline_run(c, C, x_init, dt, n_steps, sampled, e_out):
    """RK4 over ``n_steps``; writes e_p (n_steps+1, 2); returns the number of records
    (fewer when the error leaves the funnel)."""
    x0, x1, x2, x3, x4, x5, x6, x7 = x_init[0], x_init[1], x_init[2], x_init[3], x_init[4], x_init[5], x_init[6], x_init[7]
    h = 0.5 * dt
    for k in range(n_steps + 1):
        t = k * dt
        d0, d1, d2, d3, d4, d5, d6, d7, q0, q1, e0, e1, z0, z1 = _rhs(t, x0, x1, x2, x3, x4, x5, x6, x7, c, C,
                                                                      False, 0.0, 0.0)
        e_out[k, 0] = e0
        e_out[k, 1] = e1
        if not (-c[26] < z0 < c[25] and -c[50] < z1 < c[49]):
            return k + 1
        if k == n_steps:
            break
        s0, s1, s2, s3, s4, s5, s6, s7, _q0, _q1, _e0, _e1, _z0, _z1 = _rhs(t + h, x0 + h * d0, x1 + h * d1, x2 + h * d2, x3 + h * d3,
                                                  x4 + h * d4, x5 + h * d5, x6 + h * d6, x7 + h * d7, c, C,
                                                  sampled, q0, q1)
        r0, r1, r2, r3, r4, r5, r6, r7, _q0, _q1, _e0, _e1, _z0, _z1 = _rhs(t + h, x0 + h * s0, x1 + h * s1, x2 + h * s2, x3 + h * s3,
                                                  x4 + h * s4, x5 + h * s5, x6 + h * s6, x7 + h * s7, c, C,
                                                  sampled, q0, q1)
        p0, p1, p2, p3, p4, p5, p6, p7, _q0, _q1, _e0, _e1, _z0, _z1 = _rhs(t + dt, x0 + dt * r0, x1 + dt * r1, x2 + dt * r2, x3 + dt * r3,
                                                  x4 + dt * r4, x5 + dt * r5, x6 + dt * r6, x7 + dt * r7, c, C,
                                                  sampled, q0, q1)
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
