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


# ----------------------------------------------------------------------------- an even diagonal grid
# The toolbox's default centres are c_j = (c0 + j d, c0 + j d): an even grid on the diagonal with one
# width. Then, with m = (x_p + x_v)/2 and delta = x_p - x_v,
#     ||x - c_j||^2 = delta^2/2 + 2 (c_j - m)^2,
# so exp(-kappa ||x - c_j||^2) is a Gaussian in j: each term is the previous one times a ratio that
# itself changes by the constant factor q = exp(-4 kappa d^2). Two exp per evaluation instead of n.
# The sum starts at the largest term (the centre nearest m) and walks outwards, where every ratio is
# below one: terms underflow to zero gracefully, nothing overflows. The direct sums above are the
# reference (tests/test_kernels.py holds the two against each other).

def diagonal_grid(centers, rtol: float = 1e-12):
    """``(c0, d)`` when the centres are ``(c0 + j d, c0 + j d)`` for j = 0..n-1 (n >= 2), within
    ``rtol`` of their magnitude (``numpy.linspace`` grids are), else None. Plain Python, for packers."""
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    n = c.shape[0]
    if n < 2 or not np.array_equal(c[:, 0], c[:, 1]):
        return None
    c0 = float(c[0, 0])
    d = float((c[-1, 0] - c[0, 0]) / (n - 1))
    if d == 0.0 or not np.isfinite(d):
        return None
    scale = max(float(np.max(np.abs(c[:, 0]))), abs(d))
    if np.max(np.abs(c[:, 0] - (c0 + d * np.arange(n)))) > rtol * scale:
        return None
    return c0, d


@kernel
def grid_ratio_step(kappa, d):
    """``q = exp(-4 kappa d^2)``: how the ratio of neighbouring terms of the grid sum changes per node."""
    return math.exp(-4.0 * kappa * d * d)


@kernel
def _grid_start(x_p, x_v, n, c0, d, kappa):
    """The node nearest the peak, its term, and the ratio to its upper neighbour."""
    m = 0.5 * (x_p + x_v)
    delta = x_p - x_v
    js = math.floor((m - c0) / d + 0.5)
    if not js >= 0.0:  # also NaN: the sum's terms are then NaN, as the direct sum's
        js = 0.0
    if js > n - 1:
        js = n - 1.0
    us = c0 + js * d - m
    base = math.exp(-kappa * (0.5 * delta * delta + 2.0 * us * us))
    r_up = math.exp(-2.0 * kappa * (2.0 * us * d + d * d)) if js < n - 1 else 0.0
    return int(js), base, r_up, us


@kernel
def _grid_down(r_up, q, kappa, us, d):
    """The ratio to the lower neighbour: ``q / r_up``, or its own exp when ``r_up`` underflowed."""
    if r_up > 1e-290:
        return q / r_up
    return math.exp(-2.0 * kappa * (-2.0 * us * d + d * d))


#: ``-ln(1e-30)``: the single walk of the grid sum starts at a term no smaller than ``1e-30`` of
#: the largest (:func:`grid_walk_ok`).
WALK_RANGE = 69.07755278982137


@kernel
def grid_walk_ok(n, kappa, d):
    """Whether the grid sum may take its single walk (:func:`grid_gauss_sum`): the walk's first term,
    at the end node nearer the peak, is at least ``1e-30`` of the largest wherever the peak is.

    The peak is at most ``s = n // 2`` nodes from the nearer end, where the first term is at least
    ``exp(-2 kappa d^2 (s^2 + s))`` of the peak's: the walk holds where ``2 kappa d^2 (s^2 + s) <=
    -ln(1e-30)``. For the toolbox's 10 nodes, ``kappa d^2 <= 1.15``: with ``kappa = 2/b^2``, a width
    ``b >= 1.32 d``. Narrower Gaussians, which hardly overlap their neighbours, take the two walks
    from the peak. Also a plain Python function of its arguments (``n`` an integer)."""
    s = n // 2
    return 2.0 * kappa * d * d * (s * s + s) <= WALK_RANGE


@kernel
def walk_exponents(x_p, x_v, n, c0, d, kappa):
    """The logarithms of the single walk's first term and first ratio (:func:`grid_gauss_sum`):
    from the end node nearer the peak, the one whose offset ``u`` from the peak has the larger
    ``u d`` (``d < 0``: a descending grid)."""
    m = 0.5 * (x_p + x_v)
    delta = x_p - x_v
    lo = c0 - m
    hi = m - (c0 + (n - 1.0) * d)  # c_top as _grid_start's c0 + js d: u as accurate as its us
    u = lo if lo * d > hi * d else hi  # a select, not max (a call that keeps a loop over lanes from vectorising)
    return -kappa * (0.5 * delta * delta + 2.0 * u * u), -2.0 * kappa * (2.0 * u * d + d * d)


@kernel
def _walk_start(x_p, x_v, n, c0, d, kappa):
    """The single walk's first term and first ratio: the ``exp`` of :func:`walk_exponents`."""
    a, b = walk_exponents(x_p, x_v, n, c0, d, kappa)
    return math.exp(a), math.exp(b)


@kernel
def grid_gauss_sum(x_p, x_v, n, c0, d, kappa, q):
    """``sum_j exp(-kappa ||x - c_j||^2)`` over the grid ``c_j = (c0 + j d, c0 + j d)``, j < n,
    with ``q = grid_ratio_step(kappa, d)``. With ``kappa = 2/b^2`` it is ``||h||^2`` of (11).

    Each term is the last times a ratio that is itself multiplied by ``q`` at every node. Where
    :func:`grid_walk_ok` holds (the paper's grid and any whose Gaussians overlap), one walk of
    ``n - 1`` steps from the end node nearer the peak to the other end: with ``u`` the offset of that
    node from the peak (``c0 - m`` or ``m - c_top``, whichever has the larger ``u d``; the grid is
    symmetric, so the walk from the far end back is the walk from node 0 of the mirrored grid), the terms are
    ``exp(-kappa (delta^2/2 + 2 (u + k d)^2))``, two ``exp`` and no division, within about
    ``1e-14`` relative of the direct sum, or ``1e-290`` absolute where the sum is below about
    ``1e-277`` and the first term is subnormal; ``u d >= -(n - 1) d^2 / 2``, so no ratio overflows.
    Otherwise two walks from the node nearest the peak, up and down (the terms decrease both
    ways, so none is lost to underflow)."""
    if grid_walk_ok(n, kappa, d):
        s, r = _walk_start(x_p, x_v, n, c0, d, kappa)
        g = s
        for _ in range(1, n):
            g *= r
            r *= q
            s += g
        return s
    js, base, r_up, us = _grid_start(x_p, x_v, n, c0, d, kappa)
    s = base
    g = base
    r = r_up
    for _ in range(js + 1, n):
        g *= r
        s += g
        r *= q
    if js > 0:
        r = _grid_down(r_up, q, kappa, us, d)
        g = base
        for _ in range(js):
            g *= r
            s += g
            r *= q
    return s


#: The lane form's walk (:func:`grid_gauss_sum_lanes`) is this long at most: grids of up to
#: GRID_LANES nodes.
GRID_LANES = 10


@kernel(inline=True)
def grid_gauss_sum_lanes(x_p, x_v, n, c0, d, kappa, w):
    """:func:`grid_gauss_sum`'s single walk with a fixed number of steps, for a loop over scenarios
    to vectorise: ``GRID_LANES - 1`` steps, no branch, no division, no loop of varying length.
    ``w = walk_factors(n, q)``: the ratio is multiplied by ``q`` while the next term is in the grid,
    then by 0, so that every term past the grid's end is 0 exactly (no test of the step against
    ``n``: a comparison and a mask a step less, on the pipes the multiplies use). The same terms in
    the same order as the single walk, and the same sum bit for bit (a zero added changes nothing).
    ``n`` is the node count as a float (an int conversion keeps LLVM from vectorising). For the
    grids :func:`grid_lanes_ok` accepts."""
    s, r = _walk_start(x_p, x_v, n, c0, d, kappa)
    return walk_lanes(s, r, w)


@kernel(inline=True)
def walk_lanes(s, r, w):
    """The walk of :func:`grid_gauss_sum_lanes` from its first term ``s`` and first ratio ``r``:
    ``GRID_LANES - 1`` steps, the ratio multiplied by ``w[k - 1]`` after step k."""
    g = s
    for k in range(1, GRID_LANES):
        g *= r
        r *= w[k - 1]
        s += g
    return s


def walk_factors(n: int, q: float) -> np.ndarray:
    """The ``GRID_LANES - 1`` factors of :func:`grid_gauss_sum_lanes`'s walk for a grid of ``n``
    nodes (``2 <= n <= GRID_LANES``) and the step ``q`` of its ratios: ``q`` at the first ``n - 2``
    steps, then 0 (the ratio to the term past the last node). Plain Python, for packers."""
    w = np.zeros(GRID_LANES - 1)
    w[:max(int(n) - 2, 0)] = q
    return w


def grid_lanes_ok(n, kappa, d) -> bool:
    """Whether :func:`grid_gauss_sum_lanes` holds for a grid of ``n`` nodes (plain Python): at most
    ``GRID_LANES`` nodes, and the single walk's condition :func:`grid_walk_ok`. Other grids run in
    the scalar engine."""
    return bool(n <= GRID_LANES and grid_walk_ok.py_func(int(n), kappa, d))


@kernel
def grid_basis(x_p, x_v, n, c0, d, kappa, q, h):
    """The basis (11) ``h_j = exp(-kappa ||x - c_j||^2)`` (``kappa = 1/b^2``) on the grid, into ``h``."""
    js, base, r_up, us = _grid_start(x_p, x_v, n, c0, d, kappa)
    h[js] = base
    g = base
    r = r_up
    for j in range(js + 1, n):
        g *= r
        h[j] = g
        r *= q
    if js > 0:
        r = _grid_down(r_up, q, kappa, us, d)
        g = base
        for j in range(js - 1, -1, -1):
            g *= r
            h[j] = g
            r *= q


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
