"""The gyroscope (1)-(4) as a python-control block."""

from __future__ import annotations

import control as ct
import numpy as np

from ..kernels.plant import disturbance, lumped_disturbance, velocity_rate
from ..signals import U_Q, X_P, X_V, XI, F, vec
from ._common import check_choice


def plant_params(cfg) -> dict:
    p, d = cfg.plant, cfg.disturbance
    return {
        "K": np.asarray(p.K, float), "D": np.asarray(p.D, float), "Omega_z": float(p.Omega_z),
        "dist_cos_amp": np.asarray(d.cos_amp), "dist_cos_freq": np.asarray(d.cos_freq),
        "dist_sin_amp": np.asarray(d.sin_amp), "dist_sin_freq": np.asarray(d.sin_freq),
    }


def _xi(t, prm):
    return (
        disturbance(t, prm["dist_cos_amp"][0], prm["dist_cos_freq"][0], prm["dist_sin_amp"][0], prm["dist_sin_freq"][0]),
        disturbance(t, prm["dist_cos_amp"][1], prm["dist_cos_freq"][1], prm["dist_sin_amp"][1], prm["dist_sin_freq"][1]),
    )


def _F(x, xi, prm):
    K, D = prm["K"], prm["D"]
    return lumped_disturbance(x[0], x[1], x[2], x[3], K[0, 0], K[0, 1], K[1, 0], K[1, 1],
                              D[0, 0], D[0, 1], D[1, 0], D[1, 1], prm["Omega_z"], xi[0], xi[1])


def gyroscope(cfg, disturbance: str = "internal", name: str = "gyro") -> ct.NonlinearIOSystem:
    """The MEMS gyroscope (4): ``x_p' = x_v``, ``x_v' = Q(u) + F`` with F of (2).

    Parameters
    ----------
    cfg : Config
    disturbance : {"internal", "input", "none"}
        ``"internal"``: xi(t) of (60) inside the block (the paper's setting); ``"input"``: xi
        is an input signal ``xi[0], xi[1]`` (for linearisation and custom disturbances);
        ``"none"``: xi = 0.
    name : str

    Returns
    -------
    control.NonlinearIOSystem
        States ``x_p[0..1], x_v[0..1]``; inputs ``u_q[0..1]`` (and ``xi[0..1]``);
        outputs ``x_p, x_v`` and the lumped disturbance ``F`` (2).
    """
    check_choice("disturbance", disturbance, ("internal", "input", "none"))
    nu = 4 if disturbance == "input" else 2

    def xi_of(t, u, prm):
        if disturbance == "internal":
            return _xi(t, prm)
        if disturbance == "input":
            return u[2], u[3]
        return 0.0, 0.0

    def upd(t, x, u, prm):
        F1, F2 = _F(x, xi_of(t, u, prm), prm)
        return np.array([x[2], x[3], velocity_rate(u[0], F1), velocity_rate(u[1], F2)])

    def out(t, x, u, prm):
        F1, F2 = _F(x, xi_of(t, u, prm), prm)
        return np.array([x[0], x[1], x[2], x[3], F1, F2])

    inputs = vec(U_Q) + (vec(XI) if nu == 4 else [])
    return ct.nlsys(
        upd, out, inputs=inputs, outputs=vec(X_P) + vec(X_V) + vec(F),
        states=vec(X_P) + vec(X_V), params=plant_params(cfg), name=name,
    )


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
