"""Control laws as blocks: the quantized PPC law (43), (45) and backstepping [7]."""

from __future__ import annotations

import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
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
from ._common import toolbox_block

#: The law reads the quantizer's ``u_min`` and derives its divisor g from ``level_ratio`` and
#: ``gain_mode`` (erratum E2), so an override of any of them changes g with it.
NAMES = ("k2", "beta1", "beta2", "u_min", "level_ratio", "gain_mode")
LAYOUT = ParamLayout(("k2", 2), ("beta1", 2), ("beta2", 2), ("u_min", 2), ("g", 2))
_K2, _B1, _B2, _UMIN, _G = LAYOUT.k2, LAYOUT.beta1, LAYOUT.beta2, LAYOUT.u_min, LAYOUT.g


def pack(cfg) -> np.ndarray:
    law = cfg.law
    return LAYOUT.pack({"k2": law.k2, "beta1": law.beta1, "beta2": law.beta2, "u_min": cfg.quantizer.u_min,
                        "g": cfg.gain_denominator})


@kernel
def ppc_out(t, x, u, p, y):
    """(43), (45) on both axes: ``u, e_v, v`` with ``e_v = x_v - abar``."""
    for i in range(2):
        e_v = u[i] - u[2 + i]
        v = auxiliary_control(e_v, u[6 + i], u[4 + i], p[_K2 + i])
        y[i] = quantized_law(e_v, v, p[_UMIN + i], p[_B1 + i], p[_B2 + i], p[_G + i])
        y[2 + i] = e_v
        y[4 + i] = v


@kernel
def ppc_error(t, x, u, p, y):
    """The law's ``e_v = x_v - abar`` alone (its outputs 2, 3): what the estimator's adaptation reads."""
    for i in range(2):
        y[2 + i] = u[i] - u[2 + i]


def ppc_law(cfg, name: str = "law"):
    """The quantized law (45) with the auxiliary control (43).

    Inputs ``x_v, abar, abar_dot, F_hat``; outputs ``u, e_v, v`` with ``e_v = x_v - abar``.
    The divisor ``g`` is ``1 - eta`` or ``1 - delta`` by ``cfg.law.gain_mode`` (erratum E2),
    derived from the block's parameters whenever they change.

    ``e_v`` alone has a kernel of its own (``partial``): in the sampled mode the control is held
    over the step, and the inner RK4 stages compute only the ``e_v`` that the adaptation (23) reads.
    """
    return toolbox_block(cfg, kind="ppc_law", names=NAMES, packer=pack, out=ppc_out,
                         inputs=vec(X_V) + vec(ABAR) + vec(ABAR_DOT) + vec(F_HAT),
                         outputs=vec(U) + vec(E_V) + vec(V), name=name,
                         partial=(vec(E_V), ppc_error, vec(X_V) + vec(ABAR)))


BS_NAMES = ("k1", "k2")
BS_LAYOUT = ParamLayout(("k1", 2), ("k2", 2))
_BK1, _BK2 = BS_LAYOUT.k1, BS_LAYOUT.k2


def pack_backstepping(cfg) -> np.ndarray:
    return BS_LAYOUT.pack({"k1": cfg.law.k1, "k2": cfg.law.k2})


@kernel
def backstepping_out(t, x, u, p, y):
    """Backstepping [7] on both axes: ``u, e_v (= z2), alpha, e_p (= z1), alpha_dot``."""
    for i in range(2):
        e_p = u[i] - u[4 + i]
        uu, alpha, z2, alpha_dot = backstepping_law(e_p, u[2 + i], u[6 + i], u[8 + i], u[10 + i],
                                                    p[_BK1 + i], p[_BK2 + i])
        y[i], y[2 + i], y[4 + i], y[6 + i], y[8 + i] = uu, z2, alpha, e_p, alpha_dot


def backstepping(cfg, name: str = "law"):
    """Backstepping baseline [7] with the same gains k1, k2 and the same estimator block.

    Inputs ``x_p, x_v, x_pd, x_pd_dot, x_pd_ddot, F_hat``; outputs ``u, e_v`` (= z2),
    ``alpha``, ``e_p`` (= z1) and ``alpha_dot``. No funnel, no filter: alpha' is analytic.
    """
    return toolbox_block(cfg, kind="backstepping", names=BS_NAMES, packer=pack_backstepping, out=backstepping_out,
                         inputs=vec(X_P) + vec(X_V) + vec(X_PD) + vec(X_PD_DOT) + vec(X_PD_DDOT) + vec(F_HAT),
                         outputs=vec(U) + vec(E_V) + vec(ALPHA) + vec(E_P) + vec(ALPHA_DOT), name=name)
