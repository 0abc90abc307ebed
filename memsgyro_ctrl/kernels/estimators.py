"""Neural estimators of the lumped disturbance: MLP (21)-(23) and RBFNN (10), (19).

Both take the axis input ``x_i = [x_p_i, x_v_i]`` and the velocity error ``e_v_i``, and both
give ``F_hat_i``: they are interchangeable in the closed loop.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel


@kernel
def basis(x_p, x_v, centers, width, h):
    """Gaussian basis (11) into ``h`` (length n): ``h_j = exp(-||x - c_j||^2 / b^2)``.

    ``centers`` is flat, ``[c_0x, c_0y, c_1x, c_1y, ...]`` (an (n, 2) array in C order, raveled),
    so that it can be a slice of a block's parameter vector.
    """
    inv_b2 = 1.0 / (width * width)
    for j in range(centers.shape[0] // 2):
        d0 = x_p - centers[2 * j]
        d1 = x_v - centers[2 * j + 1]
        h[j] = math.exp(-(d0 * d0 + d1 * d1) * inv_b2)


@kernel
def basis_sq_norm(x_p, x_v, centers, width):
    """``||h(x)||^2 = sum_j h_j^2`` of the basis (11), without forming h (flat ``centers`` as in :func:`basis`)."""
    inv_b2 = 2.0 / (width * width)
    s = 0.0
    for j in range(centers.shape[0] // 2):
        d0 = x_p - centers[2 * j]
        d1 = x_v - centers[2 * j + 1]
        s += math.exp(-(d0 * d0 + d1 * d1) * inv_b2)
    return s


@kernel
def mlp_output(W, hsq):
    """(22): ``F_hat = 0.5 W ||h||^2``."""
    return 0.5 * W * hsq


@kernel
def mlp_rate(W, e_v, hsq, Gamma, kappa):
    """(23): ``W' = Gamma (e_v ||h||^2 - kappa W)``."""
    return Gamma * (e_v * hsq - kappa * W)


@kernel
def rbf_output(w, h):
    """(10), (19): ``F_hat = w^T h``."""
    s = 0.0
    for j in range(h.shape[0]):
        s += w[j] * h[j]
    return s


@kernel
def rbf_rate(w, e_v, h, Gamma, kappa, out):
    """RBFNN update (the paper's comparison [34]) into ``out``: ``w' = Gamma (e_v h - kappa w)``."""
    for j in range(h.shape[0]):
        out[j] = Gamma * (e_v * h[j] - kappa * w[j])


def basis_np(x_p, x_v, centers, width):
    """Vectorised basis (11) for analysis code: ``h`` of shape ``x_p.shape + (n,)``."""
    c = np.asarray(centers, dtype=float)
    d2 = (np.asarray(x_p)[..., None] - c[:, 0]) ** 2 + (np.asarray(x_v)[..., None] - c[:, 1]) ** 2
    return np.exp(-d2 / width**2)
