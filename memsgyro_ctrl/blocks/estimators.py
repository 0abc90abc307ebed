"""Neural estimators as blocks: MLP (21)-(23) and RBFNN (10), (19).

Both have inputs ``x_p, x_v, e_v`` and output ``F_hat``: they are interchangeable. Their output
reads ``x_p, x_v`` only (``e_v`` drives the adaptation), so a law that uses ``F_hat`` and gives
``e_v`` forms no algebraic loop with them.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.estimators import (
    GRID_LANES,
    basis,
    basis_sq_norm,
    diagonal_grid,
    grid_basis,
    grid_gauss_sum,
    grid_gauss_sum_lanes,
    grid_lanes_ok,
    grid_ratio_step,
    mlp_output,
    mlp_rate,
    rbf_output,
    rbf_rate,
    walk_exponents,
    walk_factors,
    walk_lanes,
)
from ..kernels.vmath import lane_form, lane_passes
from ..signals import E_V, F_HAT, H_SQ, X_P, X_V, vec
from ._common import toolbox_block

NAMES = ("centers", "width", "Gamma", "kappa")


def layout(n: int) -> ParamLayout:
    """``p`` of an estimator of ``n`` nodes: ``[n, width, Gamma(2), kappa(2), grid(7), walk(GRID_LANES - 1),
    centers(2n)]``.

    ``grid`` is derived from the centres and the width by :func:`pack`: ``[1, c0, d, q(1/b^2),
    q(2/b^2), 1/b^2, 2/b^2]`` when the centres are the even diagonal grid ``(c0 + j d, c0 + j d)``
    (the toolbox's default; the basis then follows a recurrence in j, two ``exp`` per evaluation
    instead of n, :func:`~memsgyro_ctrl.kernels.estimators.grid_gauss_sum`), else zeros (the
    direct sum over any centres). ``1/b^2`` and ``2/b^2`` are the very numbers the kernels would
    compute from ``width`` (the same division in double precision), computed once. ``walk`` is the
    lane-wise engine's form of the node count: the factors of the grid sum's walk of a fixed length,
    :func:`~memsgyro_ctrl.kernels.estimators.walk_factors` (zeros off the grid, or beyond
    ``GRID_LANES`` nodes, where the lane form is not used).
    """
    return ParamLayout(("n", 1), ("width", 1), ("Gamma", 2), ("kappa", 2), ("grid", 7), ("walk", GRID_LANES - 1),
                       ("centers", 2 * n))


_L1 = layout(1)
_N, _WIDTH, _GAMMA, _KAPPA, _GRID, _WALK, _CENTERS = (_L1.n, _L1.width, _L1.Gamma, _L1.kappa, _L1.grid, _L1.walk,
                                                      _L1.centers)


def grid_of(centers, width) -> np.ndarray:
    """The ``grid`` field of :func:`layout` for these centres and width."""
    g = diagonal_grid(centers)
    if g is None:
        return np.zeros(7)
    c0, d = g
    b2 = float(width) * float(width)
    return np.array([1.0, c0, d, grid_ratio_step(1.0 / b2, d), grid_ratio_step(2.0 / b2, d), 1.0 / b2, 2.0 / b2])


def walk_of(n: int, grid: np.ndarray) -> np.ndarray:
    """The ``walk`` field of :func:`layout` for ``n`` nodes and the ``grid`` field :func:`grid_of` gave."""
    if grid[0] == 0.0 or not 2 <= n <= GRID_LANES:
        return np.zeros(GRID_LANES - 1)
    return walk_factors(n, grid[4])


def pack(cfg) -> np.ndarray:
    e = cfg.estimator
    grid = grid_of(e.centers, e.width)
    return layout(e.n_nodes).pack({"n": e.n_nodes, "width": e.width, "Gamma": e.Gamma, "kappa": e.kappa,
                                   "grid": grid, "walk": walk_of(e.n_nodes, grid), "centers": e.centers})


@kernel
def _centers(p):
    """The centres, flat (``[c_0x, c_0y, ...]``), a view of ``p``."""
    return p[_CENTERS:_CENTERS + 2 * int(p[_N])]


@kernel(inline=True)
def _hsq(x_p, x_v, p):
    """``||h(x)||^2`` of (11): by the grid recurrence when the centres are an even diagonal grid."""
    if p[_GRID] != 0.0:
        return grid_gauss_sum(x_p, x_v, int(p[_N]), p[_GRID + 1], p[_GRID + 2], p[_GRID + 6], p[_GRID + 4])
    return basis_sq_norm(x_p, x_v, _centers(p), p[_WIDTH])


# interleave=2: the walk is a chain of dependent products after two exp; two vectors of scenarios
# side by side take the estimator's lane loop from 22 to 16 ns a lane (docs/performance.md, section 3)
@lane_form(_hsq, interleave=2)
@kernel(inline=True)
def _hsq_lanes(x_p, x_v, p):
    """:func:`_hsq` in the lane-wise engine: the grid sum with a fixed number of terms
    (:func:`~memsgyro_ctrl.kernels.estimators.grid_gauss_sum_lanes`). Only for the even diagonal
    grid of at most ``GRID_LANES`` nodes: :func:`hsq_lanes_ok` says which ``p``."""
    # the node count as the float it is in p: an int conversion keeps LLVM from vectorising the loop
    return grid_gauss_sum_lanes(x_p, x_v, p[_N], p[_GRID + 1], p[_GRID + 2], p[_GRID + 6],
                                p[_WALK:_WALK + GRID_LANES - 1])


def hsq_lanes_ok(p) -> bool:
    """Whether :func:`_hsq_lanes` holds for this ``p``: the centres are the even diagonal grid that
    :func:`~memsgyro_ctrl.kernels.estimators.grid_lanes_ok` accepts (at most ``GRID_LANES`` nodes;
    other centres run in the scalar engine)."""
    return bool(p[_GRID] != 0.0 and grid_lanes_ok(p[_N], p[_GRID + 6], p[_GRID + 2]))


@kernel
def _basis(x_p, x_v, p, h):
    """The basis (11) into ``h``: by the grid recurrence when the centres are an even diagonal grid."""
    if p[_GRID] != 0.0:
        grid_basis(x_p, x_v, int(p[_N]), p[_GRID + 1], p[_GRID + 2], p[_GRID + 5], p[_GRID + 3], h)
    else:
        basis(x_p, x_v, _centers(p), p[_WIDTH], h)


@kernel
def mlp_out(t, x, u, p, y):
    """(22): ``F_hat_i = 0.5 W_i ||h(x_i)||^2``; also ``h_sq_i = ||h(x_i)||^2`` (11)."""
    for i in range(2):
        hsq = _hsq(u[i], u[2 + i], p)
        y[i] = mlp_output(x[i], hsq)
        y[2 + i] = hsq


# mlp_out in the lane-wise engine, in three passes over the scenarios: the exponents of both axes'
# walks, their four exp, the walks and (22). One loop of all three is about 600 instructions an
# iteration (two vectors of scenarios), more than the processor looks ahead; the exp in a loop of
# their own overlap from one iteration to the next (vmath.lane_passes). Only for the grids of
# _hsq_lanes: the block's lanes_ok (hsq_lanes_ok) sends the others to the scalar engine.
@kernel
def _mlp_out_exponents(t, x, u, p, y, s):
    """Pass 0: ``s = [a_0, b_0, a_1, b_1]``, the walk's :func:`walk_exponents` on each axis."""
    for i in range(2):
        s[2 * i], s[2 * i + 1] = walk_exponents(u[i], u[2 + i], p[_N], p[_GRID + 1], p[_GRID + 2], p[_GRID + 6])


@kernel
def _mlp_out_exp(t, x, u, p, y, s):
    """Pass 1: the walks' first terms and ratios, ``s = exp(s)``."""
    for k in range(4):
        s[k] = math.exp(s[k])


@kernel
def _mlp_out_walk(t, x, u, p, y, s):
    """Pass 2: ``||h||^2`` by the walk from ``s`` and (22), the outputs of :func:`mlp_out`."""
    for i in range(2):
        hsq = walk_lanes(s[2 * i], s[2 * i + 1], p[_WALK:_WALK + GRID_LANES - 1])
        y[i] = mlp_output(x[i], hsq)
        y[2 + i] = hsq


# interleave=2: each pass's loop works on two vectors of scenarios side by side, as _hsq_lanes's
lane_passes(mlp_out, (_mlp_out_exponents, _mlp_out_exp, _mlp_out_walk), scratch=4, interleave=2)


@kernel
def mlp_rhs(t, x, u, p, y, dx):
    """(23): ``W_i' = Gamma_i (e_v_i ||h||^2 - kappa_i W_i)``, ``||h||^2`` from the output."""
    for i in range(2):
        dx[i] = mlp_rate(x[i], u[4 + i], y[2 + i], p[_GAMMA + i], p[_KAPPA + i])


def mlp_estimator(cfg, name: str = "est"):
    """MLP estimator: ``F_hat_i = 0.5 W_i ||h(x_i)||^2`` (22), ``W_i' = Gamma_i (e_v ||h||^2 - kappa_i W_i)`` (23).

    Two states ``W[0], W[1]`` (one adapted number per axis), ``W(0) = 0``. Outputs ``F_hat`` and
    ``h_sq`` (``||h||^2``, computed once for both equations).
    """
    blk = toolbox_block(cfg, kind=f"mlp/{cfg.estimator.n_nodes}", names=NAMES, packer=pack, out=mlp_out,
                        rhs=mlp_rhs, inputs=vec(X_P) + vec(X_V) + vec(E_V), outputs=vec(F_HAT) + vec(H_SQ),
                        states=vec("W"), name=name, feedthrough=vec(X_P) + vec(X_V))
    blk.lanes_ok = hsq_lanes_ok
    return blk


@kernel
def rbf_out(t, x, u, p, y):
    """(10), (19): ``F_hat_i = w_i^T h(x_i)``."""
    n = int(p[_N])
    h = np.empty(n)
    for i in range(2):
        _basis(u[i], u[2 + i], p, h)
        y[i] = rbf_output(x[i * n:(i + 1) * n], h)


@kernel
def rbf_rhs(t, x, u, p, dx):
    """RBFNN adaptation: ``w_i' = Gamma_i (e_v_i h(x_i) - kappa_i w_i)``."""
    n = int(p[_N])
    h = np.empty(n)
    for i in range(2):
        _basis(u[i], u[2 + i], p, h)
        rbf_rate(x[i * n:(i + 1) * n], u[4 + i], h, p[_GAMMA + i], p[_KAPPA + i], dx[i * n:(i + 1) * n])


def rbf_estimator(cfg, name: str = "est"):
    """RBFNN estimator: ``F_hat_i = w_i^T h(x_i)``, ``w_i' = Gamma_i (e_v h - kappa_i w_i)``.

    ``2 n`` states ``w1[j], w2[j]`` (every weight adapted), ``w(0) = 0``.
    """
    n = cfg.estimator.n_nodes
    states = [f"w1[{j}]" for j in range(n)] + [f"w2[{j}]" for j in range(n)]
    return toolbox_block(cfg, kind=f"rbf/{n}", names=NAMES, packer=pack, out=rbf_out, rhs=rbf_rhs,
                         inputs=vec(X_P) + vec(X_V) + vec(E_V), outputs=vec(F_HAT), states=states, name=name,
                         feedthrough=vec(X_P) + vec(X_V))
