"""Quantizers as python-control blocks: logarithmic (5), uniform, and a pass-through."""

from __future__ import annotations

import math

import control as ct
import numpy as np

from ..kernels.quantizers import log_quantize, uniform_quantize
from ..signals import U_Q, U, vec


def quantizer_params(cfg) -> dict:
    q = cfg.quantizer
    return {"u_min": np.asarray(q.u_min), "level_ratio": np.asarray(q.level_ratio),
            "levels": math.inf if q.levels is None else float(q.levels), "uq_step": np.asarray(q.uq_step)}


def log_quantizer(cfg, name: str = "quant") -> ct.NonlinearIOSystem:
    """Logarithmic quantizer (5) on each axis: input ``u``, output ``u_q``.

    Levels ``u_r = d^(1-r) u_min``, r = 1..N; dead zone ``|u| <= u_min/(1+eta)``; above the
    top cell the output saturates at ``u_N`` (open choice E3); ``levels=None`` is unbounded.
    """

    def out(t, x, u, prm):
        return np.array([log_quantize(u[i], prm["u_min"][i], prm["level_ratio"][i], prm["levels"]) for i in range(2)])

    return ct.nlsys(None, out, inputs=vec(U), outputs=vec(U_Q), params=quantizer_params(cfg), name=name)


def uniform_quantizer(cfg, name: str = "quant") -> ct.NonlinearIOSystem:
    """Mid-tread uniform quantizer with step ``uq_step`` (the UQ the paper compares the LQ with)."""

    def out(t, x, u, prm):
        return np.array([uniform_quantize(u[i], prm["uq_step"][i]) for i in range(2)])

    return ct.nlsys(None, out, inputs=vec(U), outputs=vec(U_Q), params=quantizer_params(cfg), name=name)


def no_quantizer(cfg=None, name: str = "quant") -> ct.NonlinearIOSystem:
    """Pass-through ``u_q = u`` (the loop free of the LQ, Table 2's "without LQ")."""
    return ct.nlsys(None, lambda t, x, u, prm: np.asarray(u, float)[:2], inputs=vec(U), outputs=vec(U_Q), name=name)
