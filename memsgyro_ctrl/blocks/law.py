"""Control laws as python-control blocks: the quantized PPC law (43), (45) and backstepping [7]."""

from __future__ import annotations

import control as ct
import numpy as np

from ..kernels.law import auxiliary_control, backstepping_law, quantized_law
from ..signals import (
    ABAR,
    ABAR_DOT,
    ALPHA,
    ALPHA_DOT,
    E_P,
    E_V,
    F_HAT,
    X_P,
    X_PD,
    X_PD_DDOT,
    X_PD_DOT,
    X_V,
    U,
    V,
    vec,
)


def law_params(cfg) -> dict:
    return {"k1": np.asarray(cfg.law.k1), "k2": np.asarray(cfg.law.k2), "beta1": np.asarray(cfg.law.beta1),
            "beta2": np.asarray(cfg.law.beta2), "u_min": np.asarray(cfg.quantizer.u_min),
            "g": np.asarray(cfg.gain_denominator)}


def ppc_law(cfg, name: str = "law") -> ct.NonlinearIOSystem:
    """The quantized law (45) with the auxiliary control (43).

    Inputs ``x_v, abar, abar_dot, F_hat``; outputs ``u, e_v, v`` with ``e_v = x_v - abar``.
    The divisor ``g`` is ``1 - eta`` or ``1 - delta`` by ``cfg.law.gain_mode`` (erratum E2).
    """

    def out(t, x, u, prm):
        y = np.empty(6)
        for i in range(2):
            e_v = u[i] - u[2 + i]
            v = auxiliary_control(e_v, u[6 + i], u[4 + i], prm["k2"][i])
            y[i] = quantized_law(e_v, v, prm["u_min"][i], prm["beta1"][i], prm["beta2"][i], prm["g"][i])
            y[2 + i] = e_v
            y[4 + i] = v
        return y

    return ct.nlsys(None, out, inputs=vec(X_V) + vec(ABAR) + vec(ABAR_DOT) + vec(F_HAT),
                    outputs=vec(U) + vec(E_V) + vec(V), params=law_params(cfg), name=name)


def backstepping(cfg, name: str = "law") -> ct.NonlinearIOSystem:
    """Backstepping baseline [7] with the same gains k1, k2 and the same estimator block.

    Inputs ``x_p, x_v, x_pd, x_pd_dot, x_pd_ddot, F_hat``; outputs ``u, e_v`` (= z2),
    ``alpha``, ``e_p`` (= z1) and ``alpha_dot``. No funnel, no filter: alpha' is analytic.
    """

    def out(t, x, u, prm):
        y = np.empty(10)
        for i in range(2):
            e_p = u[i] - u[4 + i]
            uu, alpha, z2, alpha_dot = backstepping_law(e_p, u[2 + i], u[6 + i], u[8 + i], u[10 + i],
                                                        prm["k1"][i], prm["k2"][i])
            y[i], y[2 + i], y[4 + i], y[6 + i], y[8 + i] = uu, z2, alpha, e_p, alpha_dot
        return y

    return ct.nlsys(None, out, inputs=vec(X_P) + vec(X_V) + vec(X_PD) + vec(X_PD_DOT) + vec(X_PD_DDOT) + vec(F_HAT),
                    outputs=vec(U) + vec(E_V) + vec(ALPHA) + vec(E_P) + vec(ALPHA_DOT), params=law_params(cfg), name=name)
