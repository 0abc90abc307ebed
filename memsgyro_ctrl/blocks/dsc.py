"""Dynamic surface filter (27) as a block."""

from __future__ import annotations

import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.dsc import dsc_rate
from ..signals import ABAR, ABAR_DOT, ALPHA, vec
from ._common import toolbox_block

NAMES = ("tau",)
LAYOUT = ParamLayout(("tau", 2))
_TAU = LAYOUT.tau


def pack(cfg) -> np.ndarray:
    return LAYOUT.pack({"tau": cfg.dsc.tau})


@kernel
def out(t, x, u, p, y):
    """Outputs ``abar`` (the state) and ``abar' = (alpha - abar)/tau`` (27)."""
    for i in range(2):
        y[i] = x[i]
        y[2 + i] = dsc_rate(u[i], x[i], p[_TAU + i])


@kernel
def rhs(t, x, u, p, y, dx):
    """(27): ``abar' `` as the block's output computed it."""
    dx[0] = y[2]
    dx[1] = y[3]


@kernel
def init(t, u, p, x):
    """(27): ``abar(0) = alpha(0)``."""
    x[0] = u[0]
    x[1] = u[1]


def dsc_filter(cfg, name: str = "dsc"):
    """First-order filter (27) ``tau abar' + abar = alpha``: state and output ``abar``, output ``abar_dot``.

    Its initial state is ``abar(0) = alpha(0)`` (27), set from its input at the initial time.
    """
    return toolbox_block(cfg, kind="dsc", names=NAMES, packer=pack, out=out, rhs=rhs, init=init, inputs=vec(ALPHA),
                         outputs=vec(ABAR) + vec(ABAR_DOT), states=vec(ABAR), name=name)
