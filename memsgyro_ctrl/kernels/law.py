"""Control laws: the quantized PPC law (43), (45) and the backstepping baseline [7]."""

from __future__ import annotations

import math

from ._jit import kernel


@kernel
def auxiliary_control(e_v, F_hat, abar_dot, k2):
    """(43): ``v = k2 e_v + F_hat - abar'`` (``F_hat = 0.5 W ||h||^2`` for the MLP)."""
    return k2 * e_v + F_hat - abar_dot


@kernel
def quantized_law(e_v, v, u_min, beta1, beta2, g):
    """(45): ``u = -e_v v^2 / (g sqrt(e_v^2 v^2 + beta1^2)) - e_v u_min / (g sqrt(e_v^2 + beta2^2))``.

    ``g`` is ``1 - eta`` (sector bound, default) or ``1 - delta`` as printed (erratum E2).
    """
    ev_v = e_v * v
    return -(e_v * v * v) / (g * math.sqrt(ev_v * ev_v + beta1 * beta1)) - (e_v * u_min) / (
        g * math.sqrt(e_v * e_v + beta2 * beta2)
    )


@kernel
def backstepping_law(e_p, x_v, xpd_dot, xpd_ddot, F_hat, k1, k2):
    """Backstepping baseline [7] on one axis: returns ``(u, alpha, z2, alpha')``.

    ``z1 = e_p``, ``alpha = -k1 z1 + x_pd'``, ``z2 = x_v - alpha``,
    ``u = -z1 - k2 z2 - F_hat + alpha'`` with ``alpha' = -k1 (x_v - x_pd') + x_pd''``.
    """
    alpha = -k1 * e_p + xpd_dot
    z2 = x_v - alpha
    alpha_dot = -k1 * (x_v - xpd_dot) + xpd_ddot
    return -e_p - k2 * z2 - F_hat + alpha_dot, alpha, z2, alpha_dot
