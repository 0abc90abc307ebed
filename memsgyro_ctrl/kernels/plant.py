"""Gyroscope dynamics (1)-(4) and the external disturbance (60)."""

from __future__ import annotations

import math

from ._jit import kernel


@kernel
def disturbance(t, cos_amp, cos_freq, sin_amp, sin_freq):
    """External disturbance of one axis, (60): ``a cos(w t) + b sin(v t)``."""
    return cos_amp * math.cos(cos_freq * t) + sin_amp * math.sin(sin_freq * t)


@kernel
def disturbance_grid(t0, h, n, cos_amp, cos_freq, sin_amp, sin_freq, Y, col):
    """(60) of one axis on the grid ``t0 + i h``, i < n, into ``Y[i, col]``: both sinusoids by
    rotation recurrences from ``t0``. Within rounding of :func:`disturbance`."""
    sa, ca = math.sin(cos_freq * t0), math.cos(cos_freq * t0)
    sah, cah = math.sin(cos_freq * h), math.cos(cos_freq * h)
    sb, cb = math.sin(sin_freq * t0), math.cos(sin_freq * t0)
    sbh, cbh = math.sin(sin_freq * h), math.cos(sin_freq * h)
    for i in range(n):
        Y[i, col] = cos_amp * ca + sin_amp * sb
        sa, ca = sa * cah + ca * sah, ca * cah - sa * sah
        sb, cb = sb * cbh + cb * sbh, cb * cbh - sb * sbh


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
