"""Prescribed performance: the PPC block (12)-(18), (26) and the funnel monitor of the baseline."""

from __future__ import annotations

import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.funnel import (
    normalised_error,
    performance,
    performance_grid,
    ppc_in_funnel,
    transform_of_ratio,
    transform_ratio,
    virtual_control,
)
from ..kernels.funnel import ppc as _ppc
from ..kernels.vmath import lane_passes
from ..signals import ALPHA, E_P, RHO, RHO_DOT, X_P, X_PD, X_PD_DOT, ZETA, Z, vec
from ._common import check_choice, toolbox_block

FUNNEL_NAMES = ("l", "rho_0", "rho_inf", "eps_up", "eps_lo")
NAMES = FUNNEL_NAMES + ("k1",)
LAYOUT = ParamLayout(("l", 2), ("rho_0", 2), ("rho_inf", 2), ("eps_up", 2), ("eps_lo", 2), ("k1", 2))
_L, _RHO0, _RHOINF, _EPSUP, _EPSLO, _K1 = (LAYOUT.l, LAYOUT.rho_0, LAYOUT.rho_inf, LAYOUT.eps_up, LAYOUT.eps_lo,
                                            LAYOUT.k1)


def pack(cfg) -> np.ndarray:
    f = cfg.funnel
    return LAYOUT.pack({"l": f.l, "rho_0": f.rho_0, "rho_inf": f.rho_inf, "eps_up": f.eps_up, "eps_lo": f.eps_lo,
                        "k1": cfg.law.k1})


def funnel_limits(p) -> dict:
    """The funnel (13) on ``zeta = e_p/rho``: ``-eps_lo < zeta < eps_up`` on each axis."""
    return {f"{ZETA}[{i}]": (-p[_EPSLO + i], p[_EPSUP + i]) for i in range(2)}


@kernel
def out(t, x, u, p, y):
    """(12), (14), (18), (26) on both axes: ``e_p, rho, zeta, z, alpha``."""
    for i in range(2):
        e_p, rho, zeta, z, alpha = _ppc(t, u[i], u[2 + i], u[4 + i], p[_RHO0 + i], p[_RHOINF + i], p[_L + i],
                                        p[_EPSLO + i], p[_EPSUP + i], p[_K1 + i])
        y[i], y[2 + i], y[4 + i], y[6 + i], y[8 + i] = e_p, rho, zeta, z, alpha


#: The funnel input is read as at least this (the smallest normal float). The funnel block's rho
#: is at least rho_inf > 0, so this changes no value the loop produces; it keeps the block finite
#: when python-control evaluates the diagram's outputs by its fixed point, whose first pass feeds
#: every block zero inputs (a NaN there would spread to every signal through the connection map).
RHO_FLOOR = 2.2250738585072014e-308


@kernel
def _floored(rho):
    """The funnel input read as at least ``RHO_FLOOR``."""
    return RHO_FLOOR if rho < RHO_FLOOR else rho  # noqa: FURB136 - a NaN passes (and is reported)


@kernel
def out_given_funnel(t, x, u, p, y):
    """(12), (18), (26) on both axes with the funnel an input: ``e_p, zeta, z, alpha``."""
    for i in range(2):
        e_p, zeta, z, alpha = ppc_in_funnel(u[i], u[2 + i], u[4 + i], _floored(u[6 + i]), u[8 + i], p[_EPSLO + i],
                                            p[_EPSUP + i], p[_K1 + i])
        y[i], y[2 + i], y[4 + i], y[6 + i] = e_p, zeta, z, alpha


# out_given_funnel in the lane-wise engine, in three passes over the scenarios: the transform's
# ratios, their logarithms, (26). The log of both axes in a loop of their own overlap from one
# scenario to the next (vmath.lane_passes); the same kernels as ppc_in_funnel, in its order.
@kernel
def _out_ratios(t, x, u, p, y, s):
    """Pass 0: ``e_p, zeta`` into ``y``, and the ratios of (18) into ``s``."""
    for i in range(2):
        e_p, zeta = normalised_error(u[i], u[2 + i], _floored(u[6 + i]))
        y[i], y[2 + i] = e_p, zeta
        s[i] = transform_ratio(zeta, p[_EPSLO + i], p[_EPSUP + i])


@kernel
def _out_transform(t, x, u, p, y, s):
    """Pass 1: (18), ``s = 0.5 ln s``."""
    for i in range(2):
        s[i] = transform_of_ratio(s[i])


@kernel
def _out_alpha(t, x, u, p, y, s):
    """Pass 2: ``z`` and the virtual control (26) into ``y``."""
    for i in range(2):
        y[4 + i] = s[i]
        y[6 + i] = virtual_control(s[i], u[4 + i], u[8 + i], y[2 + i], p[_K1 + i])


lane_passes(out_given_funnel, (_out_ratios, _out_transform, _out_alpha), scratch=2)


def ppc(cfg, name: str = "ppc", funnel: str = "internal"):
    """Funnel, error transform and virtual control, (12)-(18), (26).

    Parameters
    ----------
    cfg : Config
    name : str
    funnel : {"internal", "input"}
        ``"internal"``: the performance function (14) inside the block; inputs ``x_p, x_pd,
        x_pd_dot``, outputs ``e_p, rho, zeta, z, alpha``. ``"input"``: ``rho, rho_dot`` are inputs
        (from :func:`funnel`, as :func:`~memsgyro_ctrl.build_closed_loop` wires it, so that the
        compiled engine tabulates the funnel as a function of time alone); outputs ``e_p, zeta, z,
        alpha``.

    The block's limits are the funnel (13): an accepted sample with ``zeta`` outside
    ``(-eps_lo, eps_up)`` stops the run with :class:`~memsgyro_ctrl.FunnelViolation`. Outside the
    funnel the transform is held at its guard (``kernels.funnel.ZETA_GUARD``) so that a solver's
    trial stage stays finite.
    """
    check_choice("funnel", funnel, ("internal", "input"))
    if funnel == "input":
        return toolbox_block(cfg, kind="ppc/funnel_input", names=NAMES, packer=pack, out=out_given_funnel,
                             inputs=vec(X_P) + vec(X_PD) + vec(X_PD_DOT) + vec(RHO) + vec(RHO_DOT),
                             outputs=vec(E_P) + vec(ZETA) + vec(Z) + vec(ALPHA), name=name, limits=funnel_limits)
    return toolbox_block(cfg, kind="ppc", names=NAMES, packer=pack, out=out,
                         inputs=vec(X_P) + vec(X_PD) + vec(X_PD_DOT),
                         outputs=vec(E_P) + vec(RHO) + vec(ZETA) + vec(Z) + vec(ALPHA), name=name,
                         limits=funnel_limits)


FUNNEL_LAYOUT = ParamLayout(("l", 2), ("rho_0", 2), ("rho_inf", 2))
_FL, _FRHO0, _FRHOINF = FUNNEL_LAYOUT.l, FUNNEL_LAYOUT.rho_0, FUNNEL_LAYOUT.rho_inf


def pack_funnel(cfg) -> np.ndarray:
    f = cfg.funnel
    return FUNNEL_LAYOUT.pack({"l": f.l, "rho_0": f.rho_0, "rho_inf": f.rho_inf})


@kernel
def funnel_out(t, x, u, p, y):
    """(14) on both axes: ``rho, rho'``."""
    for i in range(2):
        y[i], y[2 + i] = performance(t, p[_FRHO0 + i], p[_FRHOINF + i], p[_FL + i])


@kernel
def funnel_grid(t0, h, n, p, Y):
    """``funnel_out`` on the grid ``t0 + i h`` (i < n), by the product recurrence of the exponential."""
    for i in range(2):
        performance_grid(t0, h, n, p[_FRHO0 + i], p[_FRHOINF + i], p[_FL + i], Y, i)


def funnel(cfg, name: str = "funnel"):
    """The performance function (14) as a block of time alone: outputs ``rho, rho_dot``; no inputs.

    What :func:`ppc` with ``funnel="input"`` reads. The compiled engine evaluates it on the grid of
    stage times, by the recurrence of :func:`funnel_grid`.
    """
    return toolbox_block(cfg, kind="funnel", names=("l", "rho_0", "rho_inf"), packer=pack_funnel, out=funnel_out,
                         grid=funnel_grid, inputs=[], outputs=vec(RHO) + vec(RHO_DOT), name=name)


MONITOR_LAYOUT = ParamLayout(("l", 2), ("rho_0", 2), ("rho_inf", 2), ("eps_up", 2), ("eps_lo", 2))
_ML, _MRHO0, _MRHOINF, _MEPSUP, _MEPSLO = (MONITOR_LAYOUT.l, MONITOR_LAYOUT.rho_0, MONITOR_LAYOUT.rho_inf,
                                          MONITOR_LAYOUT.eps_up, MONITOR_LAYOUT.eps_lo)


def pack_monitor(cfg) -> np.ndarray:
    f = cfg.funnel
    return MONITOR_LAYOUT.pack({"l": f.l, "rho_0": f.rho_0, "rho_inf": f.rho_inf, "eps_up": f.eps_up,
                                "eps_lo": f.eps_lo})


def monitor_limits(p) -> dict:
    return {f"{ZETA}[{i}]": (-p[_MEPSLO + i], p[_MEPSUP + i]) for i in range(2)}


@kernel
def monitor_out(t, x, u, p, y):
    """(14) and ``zeta = e_p/rho`` for a loop that does not use the funnel."""
    for i in range(2):
        rho = performance(t, p[_MRHO0 + i], p[_MRHOINF + i], p[_ML + i])[0]
        y[i] = rho
        y[2 + i] = u[i] / rho


def funnel_monitor(cfg, name: str = "funnel"):
    """The funnel (14) beside a loop that does not use it (the backstepping baseline).

    Input ``e_p``; outputs ``rho`` and ``zeta = e_p/rho``. Its limits are measured (the funnel
    margin of the run) but not enforced: leaving the funnel does not stop the run.
    """
    return toolbox_block(cfg, kind="funnel_monitor", names=FUNNEL_NAMES, packer=pack_monitor, out=monitor_out,
                         inputs=vec(E_P), outputs=vec(RHO) + vec(ZETA), name=name, limits=monitor_limits,
                         enforce_limits=False)
