"""Dynamic surface filter (27)."""

from __future__ import annotations

from ._jit import kernel


@kernel
def dsc_rate(alpha, abar, tau):
    """(27): ``tau abar' + abar = alpha``, so ``abar' = (alpha - abar)/tau``."""
    return (alpha - abar) / tau
