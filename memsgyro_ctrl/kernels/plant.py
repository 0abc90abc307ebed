"""Gyroscope dynamics (1)-(4) and the external disturbance (60)."""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .reference import rotate, rotation


@kernel
def disturbance_of(cos_amp, c, sin_amp, s):
    """(60) from its two sinusoids, ``c = cos(w t)`` and ``s = sin(v t)``: ``a c + b s``."""
    return cos_amp * c + sin_amp * s


@kernel
def disturbance(t, cos_amp, cos_freq, sin_amp, sin_freq):
    """External disturbance of one axis, (60): ``a cos(w t) + b sin(v t)``."""
    return disturbance_of(cos_amp, math.cos(cos_freq * t), sin_amp, math.sin(sin_freq * t))


@kernel
def disturbance_grid(t0, h, n, cos_amp, cos_freq, sin_amp, sin_freq, Y, col):
    """(60) of one axis on the grid ``t0 + i h``, i < n, into ``Y[i, col]``: both sinusoids by
    rotation recurrences from ``t0``. Within rounding of :func:`disturbance`."""
    sa, ca, sah, cah = rotation(cos_freq, t0, h)
    sb, cb, sbh, cbh = rotation(sin_freq, t0, h)
    for i in range(n):
        Y[i, col] = disturbance_of(cos_amp, ca, sin_amp, sb)
        sa, ca = rotate(sa, ca, sah, cah)
        sb, cb = rotate(sb, cb, sbh, cbh)


@kernel
def disturbance_grid_lanes(t0, h, n, cos_amp, cos_freq, sin_amp, sin_freq, Y, col):
    """:func:`disturbance_grid` for L scenarios at once, the scenarios innermost: ``cos_amp`` ...
    are their parameters (length L), ``Y[i, col, l]`` scenario l's (60) at ``t0 + i h``. The same
    operations in the same order, scenario by scenario: the same numbers, bit for bit."""
    L = cos_amp.shape[0]
    if _all_equal(cos_freq) and _all_equal(sin_freq):
        # The frequencies are the same in every scenario (a Monte Carlo run that draws only the
        # amplitudes): each scenario's rotations would be the same operations on the same numbers,
        # so they are made once, and a row is each scenario's (60) from them, the same numbers bit
        # for bit. Per row a product and a multiply-add a scenario, where the rotations of every
        # scenario took eight more loads and four stores (docs/performance.md, section 3).
        sa, ca, sah, cah = rotation(cos_freq[0], t0, h)
        sb, cb, sbh, cbh = rotation(sin_freq[0], t0, h)
        for i in range(n):
            _disturbance_row_shared(Y[i, col], cos_amp, sin_amp, ca, sb)
            sa, ca = rotate(sa, ca, sah, cah)
            sb, cb = rotate(sb, cb, sbh, cbh)
        return
    R = np.empty((8, L))  # the two rotations of each scenario: sin, cos and their steps
    for l in range(L):
        R[0, l], R[1, l], R[2, l], R[3, l] = rotation(cos_freq[l], t0, h)
        R[4, l], R[5, l], R[6, l], R[7, l] = rotation(sin_freq[l], t0, h)
    for i in range(n):
        _disturbance_row(Y[i, col], cos_amp, sin_amp, R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7])


@kernel(inline=True)
def _disturbance_row(y, a, b, sa, ca, sah, cah, sb, cb, sbh, cbh):
    """One row of :func:`disturbance_grid_lanes` (a loop over the scenarios alone, for LLVM to
    vectorise): ``y[l]`` and one step of both rotations of each scenario."""
    for l in range(y.shape[0]):
        y[l] = disturbance_of(a[l], ca[l], b[l], sb[l])
        sa[l], ca[l] = rotate(sa[l], ca[l], sah[l], cah[l])
        sb[l], cb[l] = rotate(sb[l], cb[l], sbh[l], cbh[l])


@kernel(inline=True)
def _disturbance_row_shared(y, a, b, c, s):
    """One row of :func:`disturbance_grid_lanes` where every scenario has the same frequencies:
    ``y[l] = (60)`` from the shared ``c = cos(w t)``, ``s = sin(v t)`` and scenario l's amplitudes."""
    for l in range(y.shape[0]):
        y[l] = disturbance_of(a[l], c, b[l], s)


@kernel(inline=True)
def _all_equal(v):
    """Whether every entry of ``v`` equals the first (a NaN never does)."""
    same = True
    for j in range(1, v.shape[0]):
        same &= v[j] == v[0]
    return same and v[0] == v[0]


@kernel
def lumped_disturbance(x_p1, x_p2, x_v1, x_v2, K11, K12, K21, K22, D11, D12, D21, D22, Omega_z, xi1, xi2):
    """Lumped disturbance (2): ``F = -(D + 2 Omega) x_v - K x_p + xi``.

    ``Omega = [[0, -Omega_z], [Omega_z, 0]]`` (3). Returns ``(F1, F2)``.
    """
    F1 = -(D11 * x_v1 + (D12 - 2.0 * Omega_z) * x_v2) - (K11 * x_p1 + K12 * x_p2) + xi1
    F2 = -((D21 + 2.0 * Omega_z) * x_v1 + D22 * x_v2) - (K21 * x_p1 + K22 * x_p2) + xi2
    return F1, F2


@kernel
def velocity_rate(u_q, F):
    """Velocity equation of (4) on one axis: ``x_v' = Q(u) + F``."""
    return u_q + F
