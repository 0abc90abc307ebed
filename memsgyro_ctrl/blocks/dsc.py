"""Dynamic surface filter (27) as a python-control block."""

from __future__ import annotations

import control as ct
import numpy as np

from ..kernels.dsc import dsc_rate
from ..signals import ABAR, ABAR_DOT, ALPHA, vec


def dsc_filter(cfg, name: str = "dsc") -> ct.NonlinearIOSystem:
    """First-order filter (27) ``tau abar' + abar = alpha``: state and output ``abar``, output ``abar_dot``.

    Its initial state must be ``abar(0) = alpha(0)`` (27); :func:`memsgyro_ctrl.initial_state` sets it.
    """

    def upd(t, x, u, prm):
        return np.array([dsc_rate(u[0], x[0], prm["tau"][0]), dsc_rate(u[1], x[1], prm["tau"][1])])

    def out(t, x, u, prm):
        r = upd(t, x, u, prm)
        return np.array([x[0], x[1], r[0], r[1]])

    return ct.nlsys(upd, out, inputs=vec(ALPHA), outputs=vec(ABAR) + vec(ABAR_DOT), states=vec(ABAR),
                    params={"tau": np.asarray(cfg.dsc.tau)}, name=name)
