"""Prescribed performance block: funnel (14), transform (18), virtual control (26)."""

from __future__ import annotations

import control as ct
import numpy as np

from ..kernels.funnel import ppc as _ppc
from ..signals import ALPHA, E_P, RHO, X_P, X_PD, X_PD_DOT, ZETA, Z, vec


def ppc_params(cfg) -> dict:
    f = cfg.funnel
    return {k: np.asarray(getattr(f, k)) for k in ("l", "rho_0", "rho_inf", "eps_up", "eps_lo")} | {
        "k1": np.asarray(cfg.law.k1)
    }


def ppc(cfg, name: str = "ppc") -> ct.NonlinearIOSystem:
    """Funnel, error transform and virtual control, (12)-(18), (26).

    Inputs ``x_p, x_pd, x_pd_dot``; outputs ``e_p, rho, zeta, z, alpha``. Outside the funnel
    the transform is held at its guard (``kernels.funnel.ZETA_GUARD``) so that a solver's
    trial stage stays finite; the simulation reports an accepted state outside the funnel
    as :class:`~memsgyro_ctrl.FunnelViolation`.
    """

    def out(t, x, u, prm):
        r = [_ppc(t, u[i], u[2 + i], u[4 + i], prm["rho_0"][i], prm["rho_inf"][i], prm["l"][i],
                  prm["eps_lo"][i], prm["eps_up"][i], prm["k1"][i]) for i in range(2)]
        return np.array([r[0][0], r[1][0], r[0][1], r[1][1], r[0][2], r[1][2], r[0][3], r[1][3], r[0][4], r[1][4]])

    return ct.nlsys(None, out, inputs=vec(X_P) + vec(X_PD) + vec(X_PD_DOT),
                    outputs=vec(E_P) + vec(RHO) + vec(ZETA) + vec(Z) + vec(ALPHA),
                    params=ppc_params(cfg), name=name)
