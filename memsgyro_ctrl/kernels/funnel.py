"""Prescribed performance: funnel (14), error transform (15)-(18), (25) and virtual control (26)."""

from __future__ import annotations

import math

from ._jit import kernel

#: Relative guard of the transform: zeta is held this fraction of the funnel width inside
#: the open interval before (18) is evaluated. Inside the guard the transform is exact; the
#: guard only keeps trial evaluations of a solver finite. An accepted state outside the
#: funnel is reported as a FunnelViolation, never hidden by the guard.
ZETA_GUARD = 1e-9


@kernel
def performance(t, rho_0, rho_inf, l):
    """Performance function (14) and its time derivative: ``(rho, rho')``."""
    ex = math.exp(-l * t)
    return (rho_0 - rho_inf) * ex + rho_inf, -l * (rho_0 - rho_inf) * ex


@kernel
def theta(z, eps_lo, eps_up):
    """Error transformation (16): ``Theta(z) = (eps_up e^z - eps_lo e^-z)/(e^z + e^-z)``."""
    # written with tanh for range safety: Theta = ((eps_up - eps_lo) + (eps_up + eps_lo) tanh z)/2
    return 0.5 * ((eps_up - eps_lo) + (eps_up + eps_lo) * math.tanh(z))


@kernel
def inside(zeta, eps_lo, eps_up):
    """True when ``-eps_lo < zeta < eps_up`` (13)."""
    return (zeta > -eps_lo) and (zeta < eps_up)


@kernel
def guarded_zeta(zeta, eps_lo, eps_up):
    """``zeta`` held inside the open funnel by the relative guard ``ZETA_GUARD``."""
    m = ZETA_GUARD * (eps_lo + eps_up)
    lo = -eps_lo + m
    hi = eps_up - m
    if zeta < lo:
        return lo
    if zeta > hi:
        return hi
    return zeta  # NaN falls through both tests and stays NaN: the caller reports it


@kernel
def transform_ratio(zeta, eps_lo, eps_up):
    """The ratio whose logarithm (18) halves: ``(eps_lo + zeta)/(eps_up - zeta)``, ``zeta`` guarded."""
    zg = guarded_zeta(zeta, eps_lo, eps_up)
    return (eps_lo + zg) / (eps_up - zg)


@kernel
def transform_of_ratio(r):
    """(18) given its ratio ``r`` (:func:`transform_ratio`): ``z = 0.5 ln r``."""
    return 0.5 * math.log(r)


@kernel
def transformed_error(zeta, eps_lo, eps_up):
    """Transformed error (18): ``z = 0.5 ln((eps_lo + zeta)/(eps_up - zeta))``."""
    return transform_of_ratio(transform_ratio(zeta, eps_lo, eps_up))


@kernel
def transform_gain(zeta, rho, eps_lo, eps_up):
    """(25): ``lambda = 1/(2 rho) (1/(zeta + eps_lo) - 1/(zeta - eps_up)) = dz/de_p``."""
    zg = guarded_zeta(zeta, eps_lo, eps_up)
    return (1.0 / (zg + eps_lo) - 1.0 / (zg - eps_up)) / (2.0 * rho)


@kernel
def virtual_control(z, xpd_dot, rho_dot, zeta, k1):
    """Virtual control (26): ``alpha = -k1 z + x_pd' + rho' e_p / rho``, written ``rho' zeta`` with
    ``zeta = e_p / rho`` (13): the same term, with the division the transform already made."""
    return -k1 * z + xpd_dot + rho_dot * zeta


@kernel
def normalised_error(x_p, x_pd, rho):
    """``(e_p, zeta)``: the tracking error (12) and ``zeta = e_p / rho``, the error the funnel (13) bounds."""
    e_p = x_p - x_pd  # (12)
    return e_p, e_p / rho


@kernel
def ppc_in_funnel(x_p, x_pd, xpd_dot, rho, rho_dot, eps_lo, eps_up, k1):
    """The PPC block on one axis given the funnel ``rho, rho'``: ``(e_p, zeta, z, alpha)``, (12), (18), (26)."""
    e_p, zeta = normalised_error(x_p, x_pd, rho)
    z = transformed_error(zeta, eps_lo, eps_up)
    alpha = virtual_control(z, xpd_dot, rho_dot, zeta, k1)
    return e_p, zeta, z, alpha


@kernel
def ppc(t, x_p, x_pd, xpd_dot, rho_0, rho_inf, l, eps_lo, eps_up, k1):
    """The PPC block on one axis: ``(e_p, rho, zeta, z, alpha)``, (12), (14), (18), (26)."""
    rho, rho_dot = performance(t, rho_0, rho_inf, l)
    e_p, zeta, z, alpha = ppc_in_funnel(x_p, x_pd, xpd_dot, rho, rho_dot, eps_lo, eps_up, k1)
    return e_p, rho, zeta, z, alpha


@kernel
def performance_grid(t0, h, n, rho_0, rho_inf, l, Y, col):
    """(14) on the grid ``t0 + i h``, i < n: ``Y[i, col] = rho``, ``Y[i, col + 2] = rho'``, by the
    product recurrence ``exp(-l (t + h)) = exp(-l t) exp(-l h)`` from ``exp(-l t0)``. Within rounding
    of :func:`performance` (the error grows by about one rounding per step; the engine restarts every
    chunk)."""
    ex = math.exp(-l * t0)
    step = math.exp(-l * h)
    a = rho_0 - rho_inf
    for i in range(n):
        Y[i, col] = a * ex + rho_inf
        Y[i, col + 2] = -l * a * ex
        ex *= step
