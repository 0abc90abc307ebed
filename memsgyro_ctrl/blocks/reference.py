"""The reference trajectory (59) as a python-control block."""

from __future__ import annotations

import control as ct
import numpy as np

from ..kernels.reference import reference as _reference
from ..signals import X_PD, X_PD_DDOT, X_PD_DOT, vec


def reference(cfg, name: str = "ref") -> ct.NonlinearIOSystem:
    """Reference (59) ``x_pd = amp sin(freq t)``: outputs ``x_pd``, ``x_pd_dot``, ``x_pd_ddot``."""

    def out(t, x, u, prm):
        a = [_reference(t, prm["ref_amp"][i], prm["ref_freq"][i]) for i in range(2)]
        return np.array([a[0][0], a[1][0], a[0][1], a[1][1], a[0][2], a[1][2]])

    return ct.nlsys(None, out, inputs=0, outputs=vec(X_PD) + vec(X_PD_DOT) + vec(X_PD_DDOT),
                    params={"ref_amp": np.asarray(cfg.reference.amp), "ref_freq": np.asarray(cfg.reference.freq)},
                    name=name)
