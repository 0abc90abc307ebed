"""The reference trajectory (59) as a block."""

from __future__ import annotations

import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.reference import reference as _reference
from ..kernels.reference import reference_grid
from ..signals import X_PD, X_PD_DDOT, X_PD_DOT, vec
from ._common import toolbox_block

NAMES = ("ref_amp", "ref_freq")
LAYOUT = ParamLayout(("ref_amp", 2), ("ref_freq", 2))
_AMP, _FREQ = LAYOUT.ref_amp, LAYOUT.ref_freq


def pack(cfg) -> np.ndarray:
    return LAYOUT.pack({"ref_amp": cfg.reference.amp, "ref_freq": cfg.reference.freq})


@kernel
def out(t, x, u, p, y):
    """(59): ``x_pd, x_pd', x_pd''`` of both axes."""
    for i in range(2):
        a, b, c = _reference(t, p[_AMP + i], p[_FREQ + i])
        y[i], y[2 + i], y[4 + i] = a, b, c


@kernel
def grid(t0, h, n, p, Y):
    """``out`` on the grid ``t0 + i h`` (i < n), by the rotation recurrence of each axis."""
    for i in range(2):
        reference_grid(t0, h, n, p[_AMP + i], p[_FREQ + i], Y, i)


def reference(cfg, name: str = "ref"):
    """Reference (59) ``x_pd = amp sin(freq t)``: outputs ``x_pd``, ``x_pd_dot``, ``x_pd_ddot``; no inputs."""
    return toolbox_block(cfg, kind="reference/sine", names=NAMES, packer=pack, out=out, grid=grid, inputs=[],
                         outputs=vec(X_PD) + vec(X_PD_DOT) + vec(X_PD_DDOT), name=name)
