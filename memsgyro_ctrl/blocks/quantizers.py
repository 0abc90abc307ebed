"""Quantizers as blocks: logarithmic (5), uniform, and a pass-through."""

from __future__ import annotations

import math

import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.quantizers import TABLE_SIZE, log_quantize_table, log_table, uniform_quantize
from ..signals import U_Q, U, vec
from ._common import toolbox_block

LOG_NAMES = ("u_min", "level_ratio", "levels")
#: ``table``: per axis, the cells' edges and levels (:func:`~memsgyro_ctrl.kernels.quantizers.log_table`),
#: derived from ``u_min`` and ``level_ratio`` when the block is packed.
LOG_LAYOUT = ParamLayout(("u_min", 2), ("level_ratio", 2), ("levels", 1), ("table", 2 * TABLE_SIZE))
_UMIN, _LR, _LEVELS, _TAB = LOG_LAYOUT.u_min, LOG_LAYOUT.level_ratio, LOG_LAYOUT.levels, LOG_LAYOUT.table


def pack_log(cfg) -> np.ndarray:
    q = cfg.quantizer
    return LOG_LAYOUT.pack({"u_min": q.u_min, "level_ratio": q.level_ratio,
                            "levels": math.inf if q.levels is None else float(q.levels),
                            "table": np.concatenate([log_table(q.u_min[i], q.level_ratio[i]) for i in range(2)])})


@kernel
def log_out(t, x, u, p, y):
    """(5) on both axes (``levels = inf``: unbounded), by the table of its cells (the same levels)."""
    for i in range(2):
        y[i] = log_quantize_table(u[i], p[_UMIN + i], p[_LR + i], p[_LEVELS],
                                  p[_TAB + i * TABLE_SIZE:_TAB + (i + 1) * TABLE_SIZE])


def log_quantizer(cfg, name: str = "quant"):
    """Logarithmic quantizer (5) on each axis: input ``u``, output ``u_q``.

    Levels ``u_r = d^(1-r) u_min``, r = 1..N; dead zone ``|u| <= u_min/(1+eta)``; above the
    top cell the output saturates at ``u_N`` (open choice E3); ``levels=None`` is unbounded.
    """
    return toolbox_block(cfg, kind="log_quantizer", names=LOG_NAMES, packer=pack_log, out=log_out, inputs=vec(U),
                         outputs=vec(U_Q), name=name)


UQ_NAMES = ("uq_step",)
UQ_LAYOUT = ParamLayout(("uq_step", 2))
_STEP = UQ_LAYOUT.uq_step


def pack_uniform(cfg) -> np.ndarray:
    return UQ_LAYOUT.pack({"uq_step": cfg.quantizer.uq_step})


@kernel
def uniform_out(t, x, u, p, y):
    """Mid-tread uniform quantizer on both axes."""
    for i in range(2):
        y[i] = uniform_quantize(u[i], p[_STEP + i])


def uniform_quantizer(cfg, name: str = "quant"):
    """Mid-tread uniform quantizer with step ``uq_step`` (the UQ the paper compares the LQ with)."""
    return toolbox_block(cfg, kind="uniform_quantizer", names=UQ_NAMES, packer=pack_uniform, out=uniform_out,
                         inputs=vec(U), outputs=vec(U_Q), name=name)


@kernel
def pass_out(t, x, u, p, y):
    """``u_q = u``."""
    y[0] = u[0]
    y[1] = u[1]


def _pack_none(cfg) -> np.ndarray:
    return np.zeros(0)


def no_quantizer(cfg=None, name: str = "quant"):
    """Pass-through ``u_q = u`` (the loop free of the LQ, Table 2's "without LQ")."""
    if cfg is None:
        from ..presets import paper

        cfg = paper()
    return toolbox_block(cfg, kind="no_quantizer", names=(), packer=_pack_none, out=pass_out, inputs=vec(U),
                         outputs=vec(U_Q), name=name)
