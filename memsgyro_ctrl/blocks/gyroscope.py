"""The gyroscope (1)-(4) as a block."""

from __future__ import annotations

import control as ct
import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.plant import disturbance as _xi
from ..kernels.plant import disturbance_grid, disturbance_grid_lanes, lumped_disturbance, velocity_rate
from ..kernels.vmath import grid_lane_form
from ..signals import OMEGA_Z, U_Q, X_P, X_V, XI, F, vec
from ._common import check_choice, toolbox_block

#: Flat names the gyroscope reads (plant (2)-(3) and disturbance (60)).
NAMES = ("K", "D", "Omega_z", "dist_cos_amp", "dist_cos_freq", "dist_sin_amp", "dist_sin_freq")
LAYOUT = ParamLayout(("K", 4), ("D", 4), ("Omega_z", 1), ("dist_cos_amp", 2), ("dist_cos_freq", 2),
                     ("dist_sin_amp", 2), ("dist_sin_freq", 2))
_K, _D, _OM = LAYOUT.K, LAYOUT.D, LAYOUT.Omega_z
_DCA, _DCF, _DSA, _DSF = LAYOUT.dist_cos_amp, LAYOUT.dist_cos_freq, LAYOUT.dist_sin_amp, LAYOUT.dist_sin_freq


def pack(cfg) -> np.ndarray:
    p, d = cfg.plant, cfg.disturbance
    return LAYOUT.pack({"K": p.K, "D": p.D, "Omega_z": p.Omega_z, "dist_cos_amp": d.cos_amp,
                        "dist_cos_freq": d.cos_freq, "dist_sin_amp": d.sin_amp, "dist_sin_freq": d.sin_freq})


def x0_of(cfg) -> np.ndarray:
    return np.array([*cfg.plant.x_p0, *cfg.plant.x_v0], dtype=float)


@kernel
def _lumped(x, p, xi0, xi1):
    return lumped_disturbance(x[0], x[1], x[2], x[3], p[_K], p[_K + 1], p[_K + 2], p[_K + 3], p[_D], p[_D + 1],
                              p[_D + 2], p[_D + 3], p[_OM], xi0, xi1)  # (2)


@kernel
def _xi_internal(t, p):
    return (_xi(t, p[_DCA], p[_DCF], p[_DSA], p[_DSF]),  # (60)
            _xi(t, p[_DCA + 1], p[_DCF + 1], p[_DSA + 1], p[_DSF + 1]))


@kernel
def out_internal(t, x, u, p, y):
    """Outputs ``x_p, x_v, F, xi`` with the disturbance (60) inside."""
    xi0, xi1 = _xi_internal(t, p)
    F1, F2 = _lumped(x, p, xi0, xi1)
    y[0], y[1], y[2], y[3] = x[0], x[1], x[2], x[3]
    y[4], y[5], y[6], y[7] = F1, F2, xi0, xi1


@kernel
def plant_rhs(t, x, u, p, y, dx):
    """(4): ``x_p' = x_v``, ``x_v' = Q(u) + F``, with F the output of the same evaluation."""
    dx[0] = x[2]
    dx[1] = x[3]
    dx[2] = velocity_rate(u[0], y[4])
    dx[3] = velocity_rate(u[1], y[5])


@kernel
def out_input(t, x, u, p, y):
    """Outputs ``x_p, x_v, F`` with the disturbance an input ``xi`` (u[2], u[3])."""
    F1, F2 = _lumped(x, p, u[2], u[3])
    y[0], y[1], y[2], y[3] = x[0], x[1], x[2], x[3]
    y[4], y[5] = F1, F2


@kernel
def out_none(t, x, u, p, y):
    """Outputs ``x_p, x_v, F`` with no external disturbance."""
    F1, F2 = _lumped(x, p, 0.0, 0.0)
    y[0], y[1], y[2], y[3] = x[0], x[1], x[2], x[3]
    y[4], y[5] = F1, F2


# ----------------------------------------------------------------------------- Omega_z(t) as an input
@kernel
def _lumped_rate(x, p, om, xi0, xi1):
    return lumped_disturbance(x[0], x[1], x[2], x[3], p[_K], p[_K + 1], p[_K + 2], p[_K + 3], p[_D], p[_D + 1],
                              p[_D + 2], p[_D + 3], om, xi0, xi1)  # (2) with the rate of this instant


@kernel
def out_internal_rate(t, x, u, p, y):
    """``out_internal`` with the rate an input ``Omega_z`` (u[2])."""
    xi0, xi1 = _xi_internal(t, p)
    F1, F2 = _lumped_rate(x, p, u[2], xi0, xi1)
    y[0], y[1], y[2], y[3] = x[0], x[1], x[2], x[3]
    y[4], y[5], y[6], y[7] = F1, F2, xi0, xi1


@kernel
def out_input_rate(t, x, u, p, y):
    """``out_input`` with the rate an input ``Omega_z`` (u[4])."""
    F1, F2 = _lumped_rate(x, p, u[4], u[2], u[3])
    y[0], y[1], y[2], y[3] = x[0], x[1], x[2], x[3]
    y[4], y[5] = F1, F2


@kernel
def out_none_rate(t, x, u, p, y):
    """``out_none`` with the rate an input ``Omega_z`` (u[2])."""
    F1, F2 = _lumped_rate(x, p, u[2], 0.0, 0.0)
    y[0], y[1], y[2], y[3] = x[0], x[1], x[2], x[3]
    y[4], y[5] = F1, F2


_RATE_INPUT = {"internal": out_internal_rate, "input": out_input_rate, "none": out_none_rate}


def gyroscope(cfg, disturbance: str = "internal", name: str = "gyro", rate: str = "internal"):
    """The MEMS gyroscope (4): ``x_p' = x_v``, ``x_v' = Q(u) + F`` with F of (2).

    Parameters
    ----------
    cfg : Config
    disturbance : {"internal", "input", "none"}
        ``"internal"``: xi(t) of (60) inside the block (the paper's setting), also an output;
        ``"input"``: xi is an input signal ``xi[0], xi[1]`` (for linearisation and custom
        disturbances); ``"none"``: xi = 0.
    name : str
    rate : {"internal", "input"}
        ``"internal"``: the constant ``Omega_z`` of the configuration (the paper's setting);
        ``"input"``: the rate is an input signal ``Omega_z`` (after ``u_q`` and ``xi``), which the
        Coriolis term of (2) uses at every instant: wire a ``blocks.rate_profile`` or a block of your
        own with an output ``Omega_z`` to it.

    Returns
    -------
    KernelBlock
        States ``x_p[0..1], x_v[0..1]`` (initial value ``x_p0, x_v0``); inputs ``u_q`` (and ``xi``,
        and ``Omega_z``); outputs ``x_p, x_v``, the lumped disturbance ``F`` (2) and, with the internal
        disturbance, ``xi`` (60). The output depends on the state only (and on ``xi`` and ``Omega_z``
        when they are inputs).
    """
    check_choice("disturbance", disturbance, ("internal", "input", "none"))
    check_choice("rate", rate, ("internal", "input"))
    if disturbance == "internal":
        out, rhs, inputs, outputs, ft = out_internal, plant_rhs, vec(U_Q), vec(X_P) + vec(X_V) + vec(F) + vec(XI), ()
    elif disturbance == "input":
        out, rhs, inputs, outputs, ft = out_input, plant_rhs, vec(U_Q) + vec(XI), vec(X_P) + vec(X_V) + vec(F), vec(XI)
    else:
        out, rhs, inputs, outputs, ft = out_none, plant_rhs, vec(U_Q), vec(X_P) + vec(X_V) + vec(F), ()
    kind = f"gyroscope/{disturbance}"
    if rate == "input":
        out, inputs, ft, kind = _RATE_INPUT[disturbance], inputs + [OMEGA_Z], list(ft) + [OMEGA_Z], kind + "/rate_input"
    return toolbox_block(cfg, kind=kind, names=NAMES, packer=pack, out=out, rhs=rhs,
                         inputs=inputs, outputs=outputs, states=vec(X_P) + vec(X_V), name=name, feedthrough=ft,
                         x0_of=x0_of)


DIST_NAMES = ("dist_cos_amp", "dist_cos_freq", "dist_sin_amp", "dist_sin_freq")
DIST_LAYOUT = ParamLayout(("dist_cos_amp", 2), ("dist_cos_freq", 2), ("dist_sin_amp", 2), ("dist_sin_freq", 2))
_XCA, _XCF, _XSA, _XSF = (DIST_LAYOUT.dist_cos_amp, DIST_LAYOUT.dist_cos_freq, DIST_LAYOUT.dist_sin_amp,
                          DIST_LAYOUT.dist_sin_freq)


def pack_disturbance(cfg) -> np.ndarray:
    d = cfg.disturbance
    return DIST_LAYOUT.pack({"dist_cos_amp": d.cos_amp, "dist_cos_freq": d.cos_freq, "dist_sin_amp": d.sin_amp,
                             "dist_sin_freq": d.sin_freq})


@kernel
def disturbance_out(t, x, u, p, y):
    """(60) on both axes: ``xi``."""
    for i in range(2):
        y[i] = _xi(t, p[_XCA + i], p[_XCF + i], p[_XSA + i], p[_XSF + i])


@kernel
def disturbance_grid_out(t0, h, n, p, Y):
    """``disturbance_out`` on the grid ``t0 + i h`` (i < n), by rotation recurrences."""
    for i in range(2):
        disturbance_grid(t0, h, n, p[_XCA + i], p[_XCF + i], p[_XSA + i], p[_XSF + i], Y, i)


@grid_lane_form(disturbance_grid_out)
@kernel
def disturbance_grid_lanes_out(t0, h, n, P, Y):
    """:func:`disturbance_grid_out` for every scenario of a lane group at once (``P[j, l]``,
    ``Y[i, k, l]``: :func:`~memsgyro_ctrl.kernels.vmath.grid_lane_form`), bit for bit."""
    for i in range(2):
        disturbance_grid_lanes(t0, h, n, P[_XCA + i], P[_XCF + i], P[_XSA + i], P[_XSF + i], Y, i)


def disturbance(cfg, name: str = "dist"):
    """The external disturbance (60) as a block of time alone: output ``xi``; no inputs.

    What :func:`gyroscope` with ``disturbance="input"`` reads, as
    :func:`~memsgyro_ctrl.build_closed_loop` wires it; the compiled engine evaluates it on the grid
    of stage times by the rotation recurrences of :func:`disturbance_grid_out`.
    """
    return toolbox_block(cfg, kind="disturbance/sine", names=DIST_NAMES, packer=pack_disturbance,
                         out=disturbance_out, grid=disturbance_grid_out, inputs=[], outputs=vec(XI), name=name)


def gyroscope_linear(cfg, name: str = "gyro_lin") -> ct.StateSpace:
    """The plant (4) as a StateSpace from ``[u_q, xi]`` to ``[x_p, x_v]`` (it is linear).

    ``A = [[0, I], [-K, -(D + 2 Omega)]]``, ``B = [[0, 0], [I, I]]``, ``C = I``.
    """
    K = np.asarray(cfg.plant.K, float)
    D = np.asarray(cfg.plant.D, float)
    Om = np.array([[0.0, -cfg.plant.Omega_z], [cfg.plant.Omega_z, 0.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -(D + 2 * Om)]])
    B = np.block([[np.zeros((2, 2)), np.zeros((2, 2))], [np.eye(2), np.eye(2)]])
    return ct.ss(A, B, np.eye(4), np.zeros((4, 4)), inputs=vec(U_Q) + vec(XI),
                 outputs=vec(X_P) + vec(X_V), states=vec(X_P) + vec(X_V), name=name)
