"""Quantizers: logarithmic (5)-(8), uniform (the paper's UQ comparison), none."""

from __future__ import annotations

import math

from ._jit import kernel

#: Integer codes of the quantizers in the fast engine.
NONE, LOG, UNIFORM = 0, 1, 2


@kernel
def sector_bound(level_ratio):
    """``eta = (1 - d)/(1 + d)``: the sector bound of the LQ with level ratio ``d`` (E2)."""
    return (1.0 - level_ratio) / (1.0 + level_ratio)


@kernel
def log_level(r, u_min, level_ratio):
    """Level r of (5): ``u_r = d^(1-r) u_min`` (r = 1 is the smallest level ``u_min``)."""
    return u_min * level_ratio ** (1.0 - r)


@kernel
def log_cell_lower(r, u_min, level_ratio):
    """Lower edge of cell ``r`` of (5), ``u_r/(1+eta)`` with ``u_r = d^(1-r) u_min``.

    The upper edge of cell r, ``u_r/(1-eta)``, is the lower edge of cell r+1 (one formula,
    so the cells tile the axis exactly in floating point).
    """
    return log_level(r, u_min, level_ratio) / (1.0 + sector_bound(level_ratio))


@kernel
def log_level_index(u, u_min, level_ratio, levels):
    """Index r in 1..N of the cell of (5) that holds ``|u|``, 0 in the dead zone.

    ``levels`` is N as a float (``inf``: unbounded). Above the top cell the index is N
    (open choice E3: saturation at ``u_N``).
    """
    a = abs(u)
    if not a > log_cell_lower(1.0, u_min, level_ratio):
        return 0.0
    # |u| in (u_r/(1+eta), u_r/(1-eta)]  <=>  r - 1 < ln(|u|(1+eta)/u_min)/ln(1/d) <= r
    eta = sector_bound(level_ratio)
    r = math.ceil(math.log(a * (1.0 + eta) / u_min) / -math.log(level_ratio))
    r = max(r, 1.0)
    # the logarithm may round across an edge: settle r on the exact edges
    while r > 1.0 and not a > log_cell_lower(r, u_min, level_ratio):
        r -= 1.0
    while a > log_cell_lower(r + 1.0, u_min, level_ratio):
        r += 1.0
    r = min(r, levels)
    return r


@kernel
def log_quantize(u, u_min, level_ratio, levels):
    """Logarithmic quantizer (5): ``sign(u) u_r`` on cell r, 0 in the dead zone, ``+-u_N`` above."""
    r = log_level_index(u, u_min, level_ratio, levels)
    if r == 0.0:
        return 0.0
    q = log_level(r, u_min, level_ratio)
    return q if u > 0 else -q


@kernel
def uniform_quantize(u, step):
    """Mid-tread uniform quantizer, odd: ``sign(u) step floor(|u|/step + 1/2)``."""
    q = step * math.floor(abs(u) / step + 0.5)
    return q if u >= 0 else -q


@kernel
def quantize(code, u, u_min, level_ratio, levels, step):
    """Dispatch on the quantizer code (``NONE``, ``LOG``, ``UNIFORM``)."""
    if code == 1:
        return log_quantize(u, u_min, level_ratio, levels)
    if code == 2:
        return uniform_quantize(u, step)
    return u


@kernel
def decomposition(u, q):
    """(6)-(7): ``Q(u) = iota(u) u + T(u)``; returns ``(iota, T)``."""
    if q != 0.0:
        return q / u, 0.0
    return 1.0, -u
