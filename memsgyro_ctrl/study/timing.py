"""Measured cost of one estimator update (the paper's Table 3).

One update of an estimator on one axis, at one sample, is what the paper times ("the average
time of updating of each neural weight"): evaluate the Gaussian basis (11) at the axis input
and advance the adapted weights by one explicit step of their law,

- MLP: ``hsq = basis_sq_norm(x)`` then ``W += dt * mlp_rate(W, e_v, hsq, Gamma, kappa)`` (23);
- RBFNN: ``basis(x, h)`` then ``rbf_rate(w, e_v, h, Gamma, kappa, dw)`` and ``w += dt * dw``.

Both call the project's compiled kernels (:mod:`memsgyro_ctrl.kernels.estimators`); no
equation is written here. The updates run inside a small numba-compiled loop over a fixed
table of inputs, so that what is measured is the update itself, not the cost of a Python
call (about 100 ns, more than the MLP update). The loop's own cost is measured with an empty
loop over the same inputs and subtracted. Each measurement is repeated and the smallest
value kept (the usual ``timeit`` rule: a larger value only means the machine was busy).
"""

from __future__ import annotations

import time

import numba
import numpy as np

from ..errors import ValidationError
from ..kernels.estimators import basis, basis_sq_norm, mlp_rate, rbf_rate
from ..params import default_centers

__all__ = ["TIMING_METHOD", "update_time", "update_times"]

TIMING_METHOD = (
    "average time of one estimator update on one axis (the basis (11) plus one explicit step of the "
    "weight law; and the weight step alone, with the basis values precomputed), measured with "
    "time.perf_counter around a numba-compiled loop of max(2000, {n_iter}/n) updates that calls the "
    "project's compiled kernels (MLP: basis_sq_norm + mlp_rate; RBFNN: basis + rbf_rate) on inputs cycled "
    "from a table of 256 states; the time of an empty loop over the same inputs is subtracted; the four "
    "loops run in turn in each of {repeats} rounds and the smallest time of each is kept; one CPU thread."
)


@numba.njit(cache=True, nogil=True)
def _mlp_loop(n_iter, xp, xv, ev, centers, width, Gamma, kappa, dt):
    W = 0.0
    m = xp.shape[0]
    for k in range(n_iter):
        j = k % m
        hsq = basis_sq_norm(xp[j], xv[j], centers, width)
        W += dt * mlp_rate(W, ev[j], hsq, Gamma, kappa)
    return W


@numba.njit(cache=True, nogil=True)
def _rbf_loop(n_iter, xp, xv, ev, centers, width, Gamma, kappa, dt):
    n = centers.shape[0] // 2
    w = np.zeros(n)
    h = np.empty(n)
    dw = np.empty(n)
    m = xp.shape[0]
    for k in range(n_iter):
        j = k % m
        basis(xp[j], xv[j], centers, width, h)
        rbf_rate(w, ev[j], h, Gamma, kappa, dw)
        for i in range(n):
            w[i] += dt * dw[i]
    return w.sum()


@numba.njit(cache=True, nogil=True)
def _mlp_weights_loop(n_iter, hsq, H, ev, Gamma, kappa, dt):
    W = 0.0
    m = hsq.shape[0]
    for k in range(n_iter):
        j = k % m
        W += dt * mlp_rate(W, ev[j], hsq[j], Gamma, kappa)
    return W


@numba.njit(cache=True, nogil=True)
def _rbf_weights_loop(n_iter, hsq, H, ev, Gamma, kappa, dt):
    n = H.shape[1]
    w = np.zeros(n)
    dw = np.empty(n)
    m = H.shape[0]
    for k in range(n_iter):
        j = k % m
        rbf_rate(w, ev[j], H[j], Gamma, kappa, dw)
        for i in range(n):
            w[i] += dt * dw[i]
    return w.sum()


@numba.njit(cache=True, nogil=True)
def _empty_weights_loop(n_iter, hsq, H, ev, Gamma, kappa, dt):
    s = 0.0
    m = hsq.shape[0]
    for k in range(n_iter):
        j = k % m
        s += dt * (hsq[j] + H[j, 0] + ev[j])
    return s


@numba.njit(cache=True, nogil=True)
def _empty_loop(n_iter, xp, xv, ev, centers, width, Gamma, kappa, dt):
    s = 0.0
    m = xp.shape[0]
    for k in range(n_iter):
        j = k % m
        s += dt * (xp[j] + xv[j] + ev[j])
    return s


_LOOPS = {("mlp", "update"): _mlp_loop, ("rbf", "update"): _rbf_loop,
          ("mlp", "weights"): _mlp_weights_loop, ("rbf", "weights"): _rbf_weights_loop}


def _check(n_nodes, n_iter, repeats):
    if isinstance(n_nodes, bool) or not isinstance(n_nodes, (int, np.integer)) or n_nodes < 1:
        raise ValidationError("n_nodes", n_nodes, "a whole number >= 1")
    for name, v in (("n_iter", n_iter), ("repeats", repeats)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValidationError(name, v, "a whole number >= 1")


def update_times(n_nodes: int, width: float = 1.5, Gamma: float = 1800.0, kappa: float = 0.1056,
                 n_iter: int = 200_000, repeats: int = 7, seed: int = 0) -> dict:
    """Average time of one update of both estimators, both parts, measured side by side.

    The four timed loops (MLP and RBFNN, whole update and weight step) and their two empty
    loops run in turn within each repeat, so that a busy machine slows all of them alike;
    the smallest time of each over the repeats is kept.

    Parameters
    ----------
    n_nodes : int
        Number of Gaussian nodes; the centres are the default ones (open choice E4).
    width, Gamma, kappa : float
        Basis width b and adaptation parameters of the axis (Table 1's drive axis by default).
    n_iter : int
        Updates per timed loop.
    repeats : int
        Rounds of timed loops; the smallest time of each loop is kept.
    seed : int
        Seed of the table of inputs (states drawn in the range the loop visits).

    Returns
    -------
    dict
        ``{(estimator, part): seconds per update}`` with estimator ``"mlp"``/``"rbf"`` and
        part ``"update"`` (basis and weight step) or ``"weights"`` (the weight step alone,
        basis values precomputed); never below zero.
    """
    _check(n_nodes, n_iter, repeats)
    rng = np.random.default_rng(seed)
    xp = rng.uniform(-1.0, 1.0, 256)
    xv = rng.uniform(-4.0, 4.0, 256)
    ev = rng.normal(0.0, 0.05, 256)
    C = np.asarray(default_centers(int(n_nodes)), float).ravel()  # flat, as the basis kernels take them
    H = np.empty((256, C.shape[0] // 2))
    for j in range(256):
        basis(xp[j], xv[j], C, float(width), H[j])
    hsq = np.array([basis_sq_norm(xp[j], xv[j], C, float(width)) for j in range(256)])
    args = {"update": (xp, xv, ev, C, float(width), float(Gamma), float(kappa), 1e-4),
            "weights": (hsq, H, ev, float(Gamma), float(kappa), 1e-4)}
    empties = {"update": _empty_loop, "weights": _empty_weights_loop}
    jobs = [(key, _LOOPS[key], args[key[1]]) for key in _LOOPS]
    jobs += [(("empty", part), empties[part], args[part]) for part in ("update", "weights")]
    for _key, fn, a in jobs:
        fn(10, *a)  # compile (or load from the cache) before timing
    best = {key: np.inf for key, _fn, _a in jobs}
    for _ in range(repeats):
        for key, fn, a in jobs:
            t0 = time.perf_counter()
            r = fn(n_iter, *a)
            dt = time.perf_counter() - t0
            if not np.isfinite(r):  # keeps the result alive; an update never diverges on these inputs
                raise RuntimeError("the timed estimator loop returned a non-finite value")
            best[key] = min(best[key], dt)
    return {key: max(best[key] - best[("empty", key[1])], 0.0) / n_iter for key in _LOOPS}


def update_time(estimator: str, n_nodes: int, part: str = "update", width: float = 1.5, Gamma: float = 1800.0,
                kappa: float = 0.1056, n_iter: int = 200_000, repeats: int = 7, seed: int = 0) -> float:
    """Average time of one estimator update, in seconds (see the module's description).

    Parameters
    ----------
    estimator : {"mlp", "rbf"}
    n_nodes : int
        Number of Gaussian nodes; the centres are the default ones (open choice E4).
    part : {"update", "weights"}
        ``"update"``: the whole update (basis and weight step). ``"weights"``: the weight
        step alone, with the basis values precomputed (the part whose size differs: one
        number for the MLP, n for the RBFNN).
    width, Gamma, kappa, n_iter, repeats, seed
        As for :func:`update_times`.

    Returns
    -------
    float
        Seconds per update (never below zero).

    Examples
    --------
    >>> t = update_time("mlp", 10, n_iter=2000, repeats=1)
    >>> t >= 0
    True
    """
    if estimator not in ("mlp", "rbf"):
        raise ValidationError("estimator", estimator, "'mlp' or 'rbf'")
    if part not in ("update", "weights"):
        raise ValidationError("part", part, "'update' or 'weights'")
    return update_times(n_nodes, width, Gamma, kappa, n_iter, repeats, seed)[(estimator, part)]
