"""Neural estimators as python-control blocks: MLP (21)-(23) and RBFNN (10), (19).

Both have inputs ``x_p, x_v, e_v`` and output ``F_hat``: they are interchangeable.
"""

from __future__ import annotations

import control as ct
import numpy as np

from ..kernels.estimators import basis, basis_sq_norm, mlp_output, mlp_rate, rbf_output, rbf_rate
from ..signals import E_V, F_HAT, X_P, X_V, vec


def estimator_params(cfg) -> dict:
    e = cfg.estimator
    return {"centers": np.asarray(e.centers, float), "width": float(e.width),
            "Gamma": np.asarray(e.Gamma), "kappa": np.asarray(e.kappa)}


def mlp_estimator(cfg, name: str = "est") -> ct.NonlinearIOSystem:
    """MLP estimator: ``F_hat_i = 0.5 W_i ||h(x_i)||^2`` (22), ``W_i' = Gamma_i (e_v ||h||^2 - kappa_i W_i)`` (23).

    Two states ``W[0], W[1]`` (one adapted number per axis), ``W(0) = 0``.
    """

    def hsq(u, prm, i):
        return basis_sq_norm(u[i], u[2 + i], prm["centers"], prm["width"])

    def upd(t, x, u, prm):
        return np.array([mlp_rate(x[i], u[4 + i], hsq(u, prm, i), prm["Gamma"][i], prm["kappa"][i]) for i in range(2)])

    def out(t, x, u, prm):
        return np.array([mlp_output(x[i], hsq(u, prm, i)) for i in range(2)])

    return ct.nlsys(upd, out, inputs=vec(X_P) + vec(X_V) + vec(E_V), outputs=vec(F_HAT), states=vec("W"),
                    params=estimator_params(cfg), name=name)


def rbf_estimator(cfg, name: str = "est") -> ct.NonlinearIOSystem:
    """RBFNN estimator: ``F_hat_i = w_i^T h(x_i)``, ``w_i' = Gamma_i (e_v h - kappa_i w_i)``.

    ``2 n`` states ``w1[j], w2[j]`` (every weight adapted), ``w(0) = 0``.
    """
    n = cfg.estimator.n_nodes

    def upd(t, x, u, prm):
        dx = np.empty(2 * n)
        h = np.empty(n)
        for i in range(2):
            basis(u[i], u[2 + i], prm["centers"], prm["width"], h)
            rbf_rate(x[i * n:(i + 1) * n], u[4 + i], h, prm["Gamma"][i], prm["kappa"][i], dx[i * n:(i + 1) * n])
        return dx

    def out(t, x, u, prm):
        h = np.empty(n)
        y = np.empty(2)
        for i in range(2):
            basis(u[i], u[2 + i], prm["centers"], prm["width"], h)
            y[i] = rbf_output(x[i * n:(i + 1) * n], h)
        return y

    states = [f"w1[{j}]" for j in range(n)] + [f"w2[{j}]" for j in range(n)]
    return ct.nlsys(upd, out, inputs=vec(X_P) + vec(X_V) + vec(E_V), outputs=vec(F_HAT), states=states,
                    params=estimator_params(cfg), name=name)
