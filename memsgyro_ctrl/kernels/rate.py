"""The angular rate as a function of time and the force-rebalance readout (``docs/rate.md``).

Beyond the paper: the paper holds ``Omega_z`` constant in (3) and never reads it back. Here the
rate may vary in time (the Coriolis term of (2) uses ``Omega_z(t)``), and the readout estimates it
from the applied sense force ``Q(u_2)`` by least squares on the regressors ``x_v1, x_p1, 1``
(R1 of the design notes; derivation in ``docs/rate.md``).
"""

from __future__ import annotations

import math

from ._jit import kernel

#: Codes of the rate-profile kinds in the kernels' parameter vector (``params.RATE_PROFILES`` order).
CONSTANT, STEP, RAMP, SINE = 0.0, 1.0, 2.0, 3.0


@kernel
def rate_profile(t, base, kind, amp, t0, slope, freq):
    """``Omega_z(t) = base + r(t)``: ``r = 0`` (constant), ``amp H(t - t0)`` (step),
    ``slope max(t - t0, 0)`` (ramp) or ``amp sin(freq (t - t0)) H(t - t0)`` (sine); ``H(0) = 1``."""
    if kind == CONSTANT or t < t0:
        return base
    if kind == STEP:
        return base + amp
    if kind == RAMP:
        return base + slope * (t - t0)
    return base + amp * math.sin(freq * (t - t0))


@kernel
def solve_normal3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """The solution of the symmetric 3x3 normal equations ``A theta = b`` (Cramer's rule).

    ``(0, 0, 0)`` while ``A`` is not yet positive definite to working precision (``det A <=
    1e-12 (trace A)^3``: the filtered regressors have not yet seen enough of the drive), so the
    readout's outputs are finite from the first sample.
    """
    tr = a00 + a11 + a22
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    if not (tr > 0.0 and det > 1e-12 * tr * tr * tr):
        return 0.0, 0.0, 0.0
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    th0 = (c00 * b0 + c01 * b1 + c02 * b2) / det
    th1 = (c01 * b0 + c11 * b1 + c12 * b2) / det
    th2 = (c02 * b0 + c12 * b1 + c22 * b2) / det
    return th0, th1, th2
