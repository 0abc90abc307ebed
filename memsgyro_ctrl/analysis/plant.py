"""The gyroscope (4) as a linear plant: transfer matrix from ``u`` to ``x_p``, resonances, coupling.

The plant is linear (the nonlinearity of the loop is in the controller and the quantizer), so
its model is exact: ``P(s) = (s^2 I + s (D + 2 Omega) + K)^-1`` from ``u_q`` (= Q(u)) to
``x_p``. It is taken from :func:`memsgyro_ctrl.blocks.gyroscope_linear`, whose matrices are
the ones of the nonlinear block; nothing is retyped here.

Time is the model's nondimensional time (MODEL.md: omega_0 = 1 kHz), so frequencies are in
rad/s of that time, the unit the simulations use.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .. import blocks
from ..errors import ValidationError
from ..params import Config
from ..signals import U_Q, X_P, vec

__all__ = ["Resonances", "coriolis_coupling", "plant_ss", "plant_tf", "resonances"]


def _check_cfg(cfg) -> None:
    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")


def plant_ss(cfg: Config, outputs: str = "x_p", name: str = "plant") -> ct.StateSpace:
    """The gyroscope from the control input ``u_q[0..1]`` to the displacement ``x_p[0..1]``.

    Parameters
    ----------
    cfg : Config
    outputs : {"x_p", "x_p,x_v"}
        Displacement only (the transfer matrix of the issue) or displacement and velocity.
    name : str

    Returns
    -------
    control.StateSpace
        States ``x_p[0..1], x_v[0..1]``, inputs ``u_q[0], u_q[1]``, named outputs.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> P = mg.analysis.plant_ss(mg.presets.paper())
    >>> P.input_labels, P.output_labels
    (['u_q[0]', 'u_q[1]'], ['x_p[0]', 'x_p[1]'])
    """
    _check_cfg(cfg)
    if outputs not in ("x_p", "x_p,x_v"):
        raise ValidationError("outputs", outputs, "'x_p' or 'x_p,x_v'")
    full = blocks.gyroscope_linear(cfg)
    outs = vec(X_P) if outputs == "x_p" else full.output_labels
    sub = full[outs, vec(U_Q)]
    return ct.ss(sub.A, sub.B, sub.C, sub.D, inputs=vec(U_Q), outputs=outs, states=full.state_labels, name=name)


def plant_tf(cfg: Config, name: str = "plant_tf") -> ct.TransferFunction:
    """The 2x2 transfer matrix ``P(s)`` from ``u_q`` to ``x_p`` (named signals).

    Each entry has the characteristic polynomial ``det(s^2 I + s (D + 2 Omega) + K)`` as its
    denominator; the off-diagonal entries carry the coupling ``-(s (d_xy - 2 Omega_z) + k_xy)``
    and ``-(s (d_xy + 2 Omega_z) + k_xy)``: the rotation makes them differ (P is not symmetric).
    """
    P = plant_ss(cfg)
    return ct.tf(P, inputs=P.input_labels, outputs=P.output_labels,
                 name=name)


@dataclass(frozen=True)
class Resonances:
    """Resonances of the gyroscope.

    Attributes
    ----------
    undamped : ndarray (2,)
        ``sqrt(eig(K))`` in rad/s, ascending: the natural frequencies of the stiffness alone
        (with ``k_xy != 0`` they are not ``sqrt(k_xx)``, ``sqrt(k_yy)``).
    uncoupled : ndarray (2,)
        ``sqrt(k_xx)``, ``sqrt(k_yy)``: drive and sense axes each on its own.
    poles : ndarray (4,)
        Eigenvalues of the plant's A (damping and Coriolis term included).
    damped : ndarray (2,)
        ``|Im|`` of the poles of positive imaginary part, ascending (rad/s).
    damping_ratio : ndarray (2,)
        ``-Re(p)/|p|`` of those poles.
    peaks : ndarray (2,)
        Frequencies of the two largest maxima of ``sigma_max(P(jw))`` on a fine grid (rad/s).
    peak_gain_db : ndarray (2,)
        ``sigma_max`` at those peaks, dB.
    """

    undamped: np.ndarray
    uncoupled: np.ndarray
    poles: np.ndarray
    damped: np.ndarray
    damping_ratio: np.ndarray
    peaks: np.ndarray
    peak_gain_db: np.ndarray


def _sigma_max(sys, omega):
    resp = sys(1j * omega)  # (ny, nu, nw)
    return np.array([np.linalg.svd(resp[:, :, k], compute_uv=False)[0] for k in range(omega.size)])


def resonances(cfg: Config, n_grid: int = 20001) -> Resonances:
    """Resonance frequencies of the plant, three ways (see :class:`Resonances`).

    The peaks of the frequency response are searched on a grid around the poles and refined
    by a golden-section search, so they are located to well below 1e-6 rad/s.
    """
    _check_cfg(cfg)
    if not (isinstance(n_grid, (int, np.integer)) and n_grid >= 101):
        raise ValidationError("n_grid", n_grid, "a whole number >= 101")
    from scipy.optimize import minimize_scalar

    P = plant_ss(cfg)
    K = np.asarray(cfg.plant.K, float)
    und = np.sqrt(np.sort(np.linalg.eigvalsh(K)))
    poles = np.linalg.eigvals(P.A)
    up = poles[poles.imag > 0]
    up = up[np.argsort(up.imag)]
    lo, hi = 0.5 * und[0], 1.5 * und[-1]
    w = np.linspace(lo, hi, n_grid)
    s = _sigma_max(P, w)
    idx = [k for k in range(1, n_grid - 1) if s[k] >= s[k - 1] and s[k] >= s[k + 1]]
    idx = sorted(sorted(idx, key=lambda k: -s[k])[:2])
    peaks, gains = [], []
    for k in idx:
        r = minimize_scalar(lambda x: -_sigma_max(P, np.array([x]))[0], bracket=(w[k - 1], w[k], w[k + 1]),
                            method="golden", tol=1e-12)
        peaks.append(r.x)
        gains.append(20 * np.log10(-r.fun))
    return Resonances(undamped=und, uncoupled=np.sqrt(np.diag(K)), poles=poles, damped=np.abs(up.imag),
                      damping_ratio=-up.real / np.abs(up), peaks=np.array(peaks), peak_gain_db=np.array(gains))


def coriolis_coupling(cfg: Config, omega) -> dict:
    """How the rotation ``Omega_z`` shows in the transfer matrix.

    Without rotation ``P`` is symmetric (``K``, ``D`` are). The Coriolis term ``2 Omega`` is
    skew, so ``P_21 - P_12`` is the rotation's signature: to first order in ``Omega_z`` it is
    ``-2 Omega_z j w P_11 P_22``-like, zero at ``w = 0``.

    Parameters
    ----------
    cfg : Config
    omega : array_like
        Frequencies, rad/s.

    Returns
    -------
    dict
        ``omega``; ``P12``, ``P21`` (complex responses, ``P[i, j]`` from ``u_q[j]`` to
        ``x_p[i]``); ``asym = |P21 - P12|``; ``P12_norot``, ``P21_norot`` the same with
        ``Omega_z = 0``; ``rel_asym = |P21 - P12| / max(|P12|, |P21|)``.
    """
    _check_cfg(cfg)
    w = np.atleast_1d(np.asarray(omega, float))
    if not (w.ndim == 1 and np.all(np.isfinite(w)) and np.all(w >= 0)):
        raise ValidationError("omega", omega, "finite frequencies >= 0 (rad/s), a 1-D array")
    R = plant_ss(cfg)(1j * w)
    R0 = plant_ss(cfg.replace(Omega_z=0.0))(1j * w)
    P12, P21 = R[0, 1], R[1, 0]
    asym = np.abs(P21 - P12)
    return {"omega": w, "P12": P12, "P21": P21, "asym": asym, "P12_norot": R0[0, 1], "P21_norot": R0[1, 0],
            "rel_asym": asym / np.maximum(np.abs(P12), np.abs(P21))}
